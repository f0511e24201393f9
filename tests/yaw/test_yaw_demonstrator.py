"""The simulated demonstrator turns the tool to grip each part across its short side and to set
it down aligned with its target, and moves exactly as without the yaw."""

import numpy as np
import pytest

from tplfd.sim import make_task
from tplfd.sim.demonstrator import DemonstratorConfig, demonstrate
from tplfd.sim.grip import symmetry_period
from tplfd.sim.objects import part
from tplfd.learn.yaw import equivalent_error

BOUNDS = np.array([[0.25, 0.75], [-0.3, 0.3]])
WITH_YAW = DemonstratorConfig(yaw=True)


@pytest.mark.parametrize("name, item", [("pick_place", "cube"), ("sort_boards", "board_small"),
                                        ("bolt", "bolt")])
def test_grip_across_the_short_side_and_no_spin(name, item):
    task = make_task(name)
    for seed in range(4):
        rng = np.random.default_rng(seed)
        poses = task.sample_poses(rng, BOUNDS)
        path = demonstrate(task, poses, rng, WITH_YAW)
        assert path.shape[1] == 6
        grasp = np.flatnonzero(np.diff(path[:, 4]) > 0)[0] + 1
        spec = part(task.kinds[item])
        across = poses[item][2] + np.pi / 2                   # the fingers close along the width
        assert equivalent_error(path[grasp, 5], across, symmetry_period(spec)) < np.radians(1.5)
        assert np.abs(np.diff(path[:, 5])).max() < 0.2        # turns smoothly
        assert abs(path[grasp, 5] - path[0, 5]) <= symmetry_period(spec) / 2 + 1e-9   # the nearer grip


def test_positions_are_those_of_the_position_only_demonstrator():
    task = make_task("pick_place")
    poses = task.sample_poses(np.random.default_rng(5), BOUNDS)
    with_yaw = demonstrate(task, poses, np.random.default_rng(9), WITH_YAW)
    plain = demonstrate(task, poses, np.random.default_rng(9), DemonstratorConfig(yaw=False))
    assert plain.shape[1] == 5
    np.testing.assert_array_equal(with_yaw[:, :5], plain)


def test_a_task_without_a_gripper_records_no_yaw():
    task = make_task("glue")
    poses = task.sample_poses(np.random.default_rng(0), BOUNDS)
    assert demonstrate(task, poses, None, WITH_YAW).shape[1] == 5
