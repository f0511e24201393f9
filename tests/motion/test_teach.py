"""Teach mode: jog the simulated arm, save waypoints, get the demonstrated path."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.bus import messages
from tplfd.errors import InputError, TrajectoryError
from tplfd.motion import plan_trajectory
from tplfd.sim.robot import SimulatedUR5
from tplfd.sim.teach import Teacher

WAYPOINTS = np.array([[0.5, 0.0, 0.15], [0.5, 0.0, 0.02], [0.4, -0.2, 0.2]])
TURNED = np.column_stack([WAYPOINTS, [0.4, 0.9, 3.0]])      # and the tool's yaw, rad


@pytest.fixture
def teacher():
    robot = SimulatedUR5()
    robot.connect()
    try:
        yield Teacher(robot, robot.kinematics)
    finally:
        robot.disconnect()


def test_taught_path_passes_through_the_waypoints(teacher):
    teacher.move_tool_to(WAYPOINTS[0])
    teacher.save()
    teacher.move_tool_to(WAYPOINTS[1])
    teacher.set_gripper(True)
    teacher.save()
    teacher.move_tool_to(WAYPOINTS[2])
    teacher.save()
    path = teacher.path(speed=0.1, rate=50.0)
    assert path.shape[1] == 5 and np.all(np.diff(path[:, 0]) > 0)
    for point in WAYPOINTS:
        assert np.linalg.norm(path[:, 1:4] - point, axis=1).min() < 1e-8
    # Shape-preserving: never below the lowest waypoint (the table side).
    assert path[:, 3].min() >= WAYPOINTS[:, 2].min() - 1e-8
    closes = np.flatnonzero(np.diff(path[:, 4])) + 1
    assert len(closes) == 1 and np.allclose(path[closes[0], 1:4], WAYPOINTS[1])
    # About 0.1 m/s: the first leg of 0.13 m takes 1.3 s.
    assert path[closes[0], 0] == pytest.approx(0.13 / 0.1)
    trajectory = plan_trajectory(path, kinematics=teacher.kinematics)
    assert trajectory.max_deviation <= 0.002


def test_jog_moves_the_joints(teacher):
    before = teacher.robot.get_state().q
    after = teacher.jog([0.1, 0, 0, 0, 0, -0.1])
    np.testing.assert_allclose(after - before, [0.1, 0, 0, 0, 0, -0.1], atol=1e-9)


def test_errors(teacher):
    with pytest.raises(InputError, match="at least 2 saved waypoints"):
        teacher.path()
    with pytest.raises(TrajectoryError, match=r"move_to \[1.5, 0.0, 0.2\]: the point has x outside the workspace"):
        teacher.move_tool_to((1.5, 0.0, 0.2))
    with pytest.raises(TrajectoryError, match=r"move_to \[0.45, 0.0, -0.3\]: the point is 302.0 mm below the table"):
        teacher.move_tool_to((0.45, 0.0, -0.3))
    teacher.save()
    teacher.save()
    with pytest.raises(InputError, match="speed"):
        teacher.path(speed=0)


# -- the tool's yaw (issue 11) --------------------------------------------------------------------
def test_taught_path_carries_the_arms_yaw_at_every_waypoint(teacher):
    for point in TURNED:
        teacher.move_tool_to(point[:3], point[3])
        teacher.save()
    path = teacher.path(speed=0.1, rate=50.0)
    assert path.shape[1] == 6
    at = [int(np.argmin(np.linalg.norm(path[:, 1:4] - p[:3], axis=1))) for p in TURNED]
    np.testing.assert_allclose(path[at, 5], TURNED[:, 3], atol=1e-6)
    assert np.abs(np.diff(path[:, 5])).max() < np.pi                      # unwrapped


def test_a_teacher_who_never_turns_the_tool_gets_the_position_only_path(teacher):
    for point in TURNED:
        teacher.move_tool_to(point[:3])
        teacher.save()
    assert teacher.path().shape[1] == 5


def test_teach_command_takes_a_yaw_with_move_to_only():
    messages.TeachCommand(command="move_to", point=[0.5, 0, 0.1], yaw=0.3)
    with pytest.raises(InputError, match="TeachCommand.yaw"):
        messages.TeachCommand(command="save", yaw=0.3)
    with pytest.raises(InputError, match="TeachCommand.yaw"):
        messages.TeachCommand(command="move_to", point=[0.5, 0, 0.1], yaw=float("nan"))
