"""What every robot checks before it moves (tplfd.hw.safety), on the simulated UR5 and over the
wire: trajectories whose velocities contradict their positions, jumps, bad times, gripper values
outside [0, 1], tool points outside the cell's workspace; a stop brakes from the measured state."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus.keys import Keys
from tplfd.cli import main
from tplfd.demos import write_path_csv
from tplfd.errors import InputError, TrajectoryError
from tplfd.hw import SafetyGuard, Workspace, check_path_in_workspace
from tplfd.hw.cell import load_workspace
from tplfd.motion import MotionConfig, plan_trajectory
from tplfd.sim.robot import Execute, MoveTo, SimulatedUR5, Stop
from tplfd_services.robot import RobotServiceState, handle_command


@pytest.fixture
def robot():
    robot = SimulatedUR5()
    robot.connect()
    yield robot
    robot.disconnect()


@pytest.fixture
def planned(robot, path):
    """The test pick-and-place trajectory, the robot moved to its start."""
    robot.send_command(MoveTo(tuple(robot.kinematics.ik(path[0, 1:4]))))
    robot.wait_until_idle(timeout=10.0)
    return plan_trajectory(path, q_start=robot.get_state().q, kinematics=robot.kinematics)


def standing_still_claiming(robot, qd_joint_1: float, n: int = 501) -> m.RobotCommand:
    """The issue's trajectory: q constant at the robot's configuration, joint 1 claiming a smooth
    bump of velocity up to ``qd_joint_1`` rad/s (from rest to rest), at the control rate."""
    q = np.repeat(robot.get_state().q[None], n, axis=0)
    t = np.arange(n) * robot.dt
    qd = np.zeros((n, 6))
    qd[:, 0] = qd_joint_1 * np.sin(np.pi * t / t[-1]) ** 2
    return m.RobotCommand(command="execute", trajectory=m.Trajectory(t=t, q=q, qd=qd, g=np.zeros(n),
                                                                     duration=float(t[-1])))


def test_a_trajectory_whose_velocities_contradict_its_positions_is_refused(robot):
    state = RobotServiceState(robot, Keys("test"))
    with pytest.raises(TrajectoryError, match=r"joint 1 claims a velocity of 50.0000 rad/s .* above its limit"):
        handle_command(standing_still_claiming(robot, 50.0), state)
    # 0.4 rad/s over 1 s keeps the claimed acceleration (0.4 pi rad/s^2) within the UR5's 1.4
    with pytest.raises(TrajectoryError, match=r"velocities contradict its positions .* joint 1 claims 0.4000 rad/s, "
                                              r"its positions move at 0.0000 rad/s"):
        handle_command(standing_still_claiming(robot, 0.4), state)
    assert robot.get_state().mode == "idle"
    # and a stop then brakes from what the arm does (nothing), not from a claim
    q = robot.get_state().q
    handle_command(m.RobotCommand(command="stop"), state)
    final = robot.wait_until_idle(timeout=1.0)
    np.testing.assert_array_equal(final.q, q)
    assert final.t < 0.01


def test_a_stop_during_a_real_trajectory_ends_at_rest_within_the_limits_near_where_it_was(robot, planned):
    robot.send_command(Execute(planned))
    fastest = int(np.argmax(np.abs(planned.qd).max(axis=1)))
    positions = [robot.get_state().q]
    for _ in range(fastest):
        robot.step()
        positions.append(robot.q.copy())
    at_stop, measured_acceleration = robot.get_state(), robot.qdd.copy()
    assert np.abs(at_stop.qd).max() > 0.5
    # the measured velocity is the arm's: within 1e-5 rad/s of the planned one there (backward
    # differences of the last four positions; TOPP-RA's timing is not piecewise cubic)
    np.testing.assert_allclose(at_stop.qd, planned.qd[fastest], atol=1e-5)
    robot.send_command(Stop())
    while robot.busy:
        robot.step()
        positions.append(robot.q.copy())
    final = robot.get_state()
    assert final.mode == "idle" and not final.qd.any()
    q, limits = np.array(positions), robot.limits
    for k, name in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
        derivative = np.abs(np.diff(q, n=k, axis=0)) / robot.dt**k
        assert np.all(derivative.max(axis=0) <= limits[name] * (1 + 1e-6)), name
    # as soon as the fastest joint can brake (jerk-limited, from its measured velocity and
    # acceleration; the joints brake in phase, along the line they were on), and never further
    # than each joint's measured speed for that long
    v, a = np.abs(at_stop.qd), np.abs(measured_acceleration)
    A, J = limits["acceleration"], limits["jerk"]
    braking = final.t - at_stop.t
    assert braking <= np.max(v / A + A / J + 2 * a / J) + 4 * robot.dt
    assert np.all(np.abs(final.q - at_stop.q) <= (v + a**2 / (2 * J)) * braking + 1e-6)
    assert np.abs(final.q - planned.q[-1]).max() > 0.05          # short of the trajectory's end


@pytest.mark.parametrize("change, problem", [
    (lambda tr: {"t": np.r_[tr.t[:10], tr.t[9], tr.t[11:]]}, r"time of sample 10 .* does not increase"),
    (lambda tr: {"t": np.r_[tr.t[:-1], np.nan]}, r"t of sample \d+ is not finite"),
    (lambda tr: {"g": np.where(tr.g > 0.5, 7.5, 0.0)}, r"gripper value 7.5 of sample \d+ is outside \[0, 1\]"),
    (lambda tr: {"q": tr.q + 0.01}, r"starts 0.0100 rad away from the robot"),
    (lambda tr: {"q": np.r_[tr.q[:200], tr.q[200:] + [0, 0, 0.05, 0, 0, 0]]},
     r"joint 3 moves \(finite differences\) at a velocity of 25.* at sample 199"),
    (lambda tr: {"qd": tr.qd * 1.1}, r"velocities contradict its positions"),
    (lambda tr: {"jerk": tr.jerk * 2}, r"claims a jerk of .* above its limit"),
    (lambda tr: {"qd": np.r_[tr.qd[:-1], [[0.5, 0, 0, 0, 0, 0]]]}, r"does not end at rest"),
])
def test_inconsistent_or_unsafe_trajectories_are_refused_with_the_reason(robot, planned, change, problem):
    with pytest.raises(TrajectoryError, match=problem):
        robot.send_command(Execute(dataclasses.replace(planned, **change(planned))))
    assert robot.get_state().mode == "idle"


def test_a_gripper_value_outside_0_1_inside_a_wire_trajectory_is_refused_like_set_gripper(robot, planned):
    from tplfd_services.convert import trajectory_message
    state = RobotServiceState(robot, Keys("test"))
    message = trajectory_message(planned)
    message.g = [7.5 if g > 0.5 else 0.0 for g in message.g]
    with pytest.raises(TrajectoryError, match=r"gripper value 7.5 .* outside \[0, 1\]"):
        handle_command(m.RobotCommand(command="execute", trajectory=message), state)
    with pytest.raises(InputError, match=r"gripper must lie in \[0, 1\]"):
        handle_command(m.RobotCommand(command="set_gripper", gripper=5.0), state)
    assert not robot.get_state().gripper_closed


def test_a_trajectory_through_the_table_is_refused_with_the_sample(robot):
    start = robot.get_state().tool_position
    below = np.array([[0.0, *start, 0.0], [1.0, start[0], start[1], -0.05, 0.0]])
    trajectory = plan_trajectory(below, q_start=robot.get_state().q, kinematics=robot.kinematics)
    with pytest.raises(TrajectoryError, match=r"at sample \d+ \(t=.* s\) the tool point .* below the table plane"):
        robot.send_command(Execute(trajectory))
    with pytest.raises(TrajectoryError, match=r"beyond the reach|outside the workspace"):
        robot.send_command(MoveTo((0.0, 0.0, 0.0, -np.pi / 2, 0.0, 0.0)))   # the arm stretched out
    assert robot.get_state().mode == "idle"


def test_every_simulated_task_path_fits_the_default_workspace_and_the_guard(path):
    from tplfd.sim import TASKS, simulate_scene
    guard = SafetyGuard(MotionConfig(), Workspace())
    for task in TASKS:
        _, truth, _ = simulate_scene(task, seed=0, index=0)
        check_path_in_workspace(truth[:, 1:4], guard.workspace, what=task)
    trajectory = plan_trajectory(path)
    guard.check_trajectory(trajectory, trajectory.q[0], np.zeros(6))


def test_plan_refuses_a_path_through_the_table_with_the_row(path, tmp_path, capsys):
    through = path.copy()
    through[17, 3] = -0.3
    write_path_csv(tmp_path / "PATH.csv", through)
    code = main(["plan", str(tmp_path / "PATH.csv"), "--out", str(tmp_path / "TRAJ.csv")])
    assert code != 0 and not (tmp_path / "TRAJ.csv").exists()
    assert "path row 17: the tool point" in capsys.readouterr().err


def test_the_workspace_comes_from_the_cell_file_and_bad_tables_are_named(tmp_path):
    shipped = pathlib.Path(__file__).resolve().parents[2] / "deploy" / "cell.toml"
    assert load_workspace(shipped) == Workspace()     # the shipped cell states the defaults
    cell = tmp_path / "cell.toml"
    cell.write_text("[workspace]\ntable_z = 0.1\nx_range = [0.2, 0.7]\n")
    workspace = load_workspace(cell)
    assert (workspace.table_z, workspace.x_range, workspace.z_max) == (0.1, (0.2, 0.7), Workspace().z_max)
    assert workspace.first_outside([[0.5, 0.0, 0.3], [0.5, 0.0, 0.05]])[0] == 1
    cell.write_text("[workspace]\ntable_height = 0.1\n")
    with pytest.raises(InputError, match=r"cell.toml: \[workspace\]: unknown key\(s\) \['table_height'\]"):
        load_workspace(cell)
    cell.write_text("[workspace]\nx_range = [0.7, 0.2]\n")
    with pytest.raises(InputError, match="x_range must be finite with low < high"):
        load_workspace(cell)
