"""The simulated cell carries the part from grasp to release and scores where it ends."""

import numpy as np
import pytest

from tplfd.sim import make_task
from tplfd.sim.demonstrator import DemonstratorConfig, demonstrate
from tplfd.errors import InputError
from tplfd.sim.outcome import carry, executed_path, task_outcome

BOUNDS = np.array([[0.25, 0.75], [-0.3, 0.3]])


def _scene(name, seed):
    task = make_task(name)
    poses = task.sample_poses(np.random.default_rng(seed), BOUNDS)
    return task, poses, demonstrate(task, poses, None, DemonstratorConfig(yaw=True))


@pytest.mark.parametrize("name", ["pick_place", "sort_boards", "battery_in_holder", "handover"])
def test_the_ideal_path_places_the_part_on_its_target(name):
    for seed in range(3):
        task, poses, truth = _scene(name, seed)
        outcome = task_outcome(task, poses, truth)
        assert outcome.gripped and outcome.success
        assert outcome.position_error < 1e-6 and outcome.angle_error < 1e-6


def test_the_fixed_orientation_sets_a_turned_part_down_skewed():
    task, poses, truth = _scene("sort_boards", 0)
    fixed = truth[:, :5]
    outcome = task_outcome(task, poses, fixed)
    assert outcome.gripped and outcome.position_error < 1e-6
    skew = abs(np.angle(np.exp(2j * (poses["green_box"][2] - poses["board_small"][2])))) / 2
    assert outcome.angle_error == pytest.approx(skew, abs=1e-6)
    assert outcome.success == (skew <= np.radians(3))


def test_a_gripper_closing_beside_the_part_carries_nothing():
    task, poses, truth = _scene("pick_place", 1)
    missed = truth.copy()
    missed[:, 1] += 0.01
    placed, carried = carry(task, poses, missed)
    assert carried == set()
    np.testing.assert_array_equal(placed["cube"], poses["cube"])
    outcome = task_outcome(task, poses, missed)
    assert not outcome.gripped and not outcome.success


def test_a_release_off_target_is_measured():
    task, poses, truth = _scene("pick_place", 2)
    late = truth.copy()
    release = np.flatnonzero(np.diff(truth[:, 4]) < 0)[0] + 1
    late[release - 3:, 1] += 0.004                       # the last approach 4 mm off in x
    outcome = task_outcome(task, poses, late)
    assert outcome.gripped and not outcome.success
    assert outcome.position_error == pytest.approx(0.004, abs=1e-6)


def test_a_task_without_a_gripper_has_no_outcome():
    task, poses, truth = _scene("glue", 0)
    assert task_outcome(task, poses, truth) is None


def test_the_executed_trajectory_places_the_part_and_a_wrist_that_does_not_turn_does_not():
    """The outcome on the tool poses of a trajectory planned for the UR5 (what evaluate scores)."""
    from tplfd.motion import UR5Kinematics, plan_trajectory

    task, poses, truth = _scene("sort_boards", 0)
    kinematics = UR5Kinematics()
    trajectory = plan_trajectory(truth, kinematics=kinematics)
    executed = executed_path(trajectory.t, trajectory.q, trajectory.g, kinematics)
    assert executed.shape == (len(trajectory.t), 6)
    np.testing.assert_allclose(executed[:, 1:4], trajectory.tool, atol=1e-9)
    outcome = task_outcome(task, poses, executed)
    assert outcome.gripped and outcome.success, outcome
    stuck = trajectory.q.copy()
    stuck[:, 5] = stuck[0, 5]                       # wrist_3 holds still: the tool keeps its yaw
    outcome = task_outcome(task, poses, executed_path(trajectory.t, stuck, trajectory.g, kinematics))
    assert outcome.gripped and not outcome.success and outcome.angle_error > np.radians(3)


def test_executed_path_refuses_a_trajectory_of_mismatched_lengths():
    from tplfd.motion import UR5Kinematics

    with pytest.raises(InputError, match=r"q \(N, 6\)"):
        executed_path(np.arange(3.0), np.zeros((2, 6)), np.zeros(3), UR5Kinematics())
