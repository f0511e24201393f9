"""Teach mode: jog the simulated arm, save waypoints, get the demonstrated path."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.errors import InputError, TrajectoryError
from tplfd.motion import plan_trajectory
from tplfd.sim.robot import SimulatedUR5
from tplfd.sim.teach import Teacher

WAYPOINTS = np.array([[0.5, 0.0, 0.15], [0.5, 0.0, 0.02], [0.4, -0.2, 0.2]])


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
