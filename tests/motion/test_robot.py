"""The simulated UR5 behind the Robot interface: execute, reject, stop, home, gripper."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tplfd.errors import InputError, TplfdError, TrajectoryError
from tplfd.motion import plan_trajectory
from tplfd.hw.robots import SimUR5Config, robot_config
from tplfd.sim.robot import Execute, Home, MoveTo, Robot, SetGripper, SimulatedUR5


@pytest.fixture
def robot():
    robot = SimulatedUR5(SimUR5Config())
    robot.connect()
    try:
        yield robot
    finally:
        robot.disconnect()


@pytest.fixture
def start_path(robot, path) -> np.ndarray:
    """The test pick-and-place path, with the robot moved (MoveTo) to its first point."""
    robot.send_command(MoveTo(tuple(robot.kinematics.ik(path[0, 1:4]))))
    robot.wait_until_idle(timeout=10.0)
    return path


@pytest.fixture
def start_trajectory(robot, start_path):
    """The trajectory of ``start_path`` planned from the robot's configuration."""
    return plan_trajectory(start_path, q_start=robot.get_state().q, kinematics=robot.kinematics)


def test_the_simulator_is_a_robot():
    assert isinstance(SimulatedUR5(), Robot)


def test_executes_a_trajectory_to_the_path_end(robot, start_path, start_trajectory):
    trajectory = start_trajectory
    started = robot.get_state().t
    robot.send_command(Execute(trajectory))
    assert robot.get_state().mode == "executing"
    state = robot.wait_until_idle(timeout=trajectory.duration + 2.0)
    assert state.mode == "idle"
    assert np.linalg.norm(state.tool_position - start_path[-1, 1:4]) < 1e-3
    np.testing.assert_allclose(state.qd, 0, atol=1e-12)
    assert state.gripper_closed and state.gripper == 1.0
    # the last set-point, then at most the 3 cycles that measure the arm at rest
    assert 0 <= state.t - started - (len(trajectory.t) - 1) * robot.dt <= 3 * robot.dt + 1e-9


def test_the_gripper_follows_the_trajectory_command(robot, start_trajectory):
    trajectory = start_trajectory
    robot.send_command(Execute(trajectory))
    closed_at = int(np.flatnonzero(trajectory.g)[0])
    for _ in range(closed_at - 1):
        robot.step()
    assert robot.get_state().gripper == 0.0
    for _ in range(int(robot.config.motion.gripper_time * robot.config.motion.rate) + 1):
        robot.step()
    assert robot.get_state().gripper == pytest.approx(1.0)


def test_rejects_a_trajectory_that_starts_elsewhere(robot, start_path):
    elsewhere = start_path + [0, 0.05, 0, 0, 0]
    trajectory = plan_trajectory(elsewhere, kinematics=robot.kinematics)
    with pytest.raises(TrajectoryError, match="starts .* rad away from the robot"):
        robot.send_command(Execute(trajectory))
    assert robot.get_state().mode == "idle"


def test_rejects_a_trajectory_too_fast_for_the_joints(robot, start_trajectory):
    trajectory = start_trajectory
    # Every fifth sample at the control rate: the same motion five times faster.
    q = trajectory.q[::5]
    fast = dataclasses.replace(trajectory, q=q, t=trajectory.t[:len(q)], qd=trajectory.qd[::5] * 5,
                               qdd=trajectory.qdd[::5] * 25, jerk=trajectory.jerk[::5] * 125,
                               g=trajectory.g[::5])
    peak = np.abs(np.diff(fast.q, axis=0)).max() / robot.dt
    assert peak > robot.limits["velocity"].max()
    with pytest.raises(TrajectoryError, match=r"joint \d moves \(finite differences\) at a velocity of .* rad/s .* above its limit"):
        robot.send_command(Execute(fast))


def test_rejects_another_rate_and_joint_ranges(robot, start_trajectory):
    trajectory = start_trajectory
    with pytest.raises(TrajectoryError, match="robot runs at 500 Hz"):
        robot.send_command(Execute(dataclasses.replace(trajectory, t=trajectory.t * 2)))
    beyond = trajectory.q.copy()
    beyond[-1, 2] = 3.5
    with pytest.raises(TrajectoryError, match=r"joint 3 at 3.5000 rad .* outside"):
        robot.send_command(Execute(dataclasses.replace(trajectory, q=beyond)))
    with pytest.raises(TrajectoryError, match="outside"):
        robot.send_command(MoveTo((0.0, 0.0, 4.0, 0.0, 0.0, 0.0)))


def test_rejects_a_motion_while_busy(robot, start_trajectory):
    trajectory = start_trajectory
    robot.send_command(Execute(trajectory))
    robot.step()
    with pytest.raises(TrajectoryError, match="the robot is executing"):
        robot.send_command(Home())


def test_home_and_move_to(robot):
    target = np.array(robot.config.home) + np.array([0.3, -0.2, 0.1, 0.0, 0.2, -0.4])
    robot.send_command(MoveTo(tuple(target)))
    state = robot.wait_until_idle(timeout=10.0)
    np.testing.assert_allclose(state.q, target, atol=1e-9)
    robot.send_command(Home())
    state = robot.wait_until_idle(timeout=10.0)
    np.testing.assert_allclose(state.q, robot.config.home, atol=1e-9)
    assert state.mode == "idle"


def test_set_gripper_takes_the_actuation_time(robot):
    robot.send_command(SetGripper(True))
    state = robot.wait_until_idle(timeout=5.0)
    assert state.gripper == 1.0 and state.gripper_closed
    assert state.t == pytest.approx(robot.config.motion.gripper_time, abs=2 * robot.dt)


def test_a_disconnected_robot_refuses_commands():
    robot = SimulatedUR5()
    with pytest.raises(TplfdError, match="not connected"):
        robot.send_command(Home())


def test_unknown_commands_and_types_are_input_errors(robot):
    with pytest.raises(InputError, match="unknown robot command"):
        robot.send_command("go")
    with pytest.raises(InputError, match=r"\[robot\]: robot type 'rtde' is unknown; known: \['sim_ur5'\]"):
        robot_config({"type": "rtde"})
