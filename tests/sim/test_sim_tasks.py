"""The tasks and the scripted demonstrator: paths on the table, in reach, precise at the parts."""

import numpy as np
import pytest

from tplfd.errors import InputError, TplfdError
from tplfd.sim import (TASKS, CellConfig, DemonstratorConfig, demonstrate, make_task, simulate_demos,
                       simulate_scene)
from tplfd.sim.objects import part

BOUNDS = CellConfig().table_bounds
PICKING = ["pick_place", "sort_boards", "handover", "battery_holder", "battery_in_holder", "bolt"]
TRACING = ["glue", "battery_contact"]


def _gripper_events(path):
    """Indices where g changes, and the new states."""
    change = np.nonzero(np.diff(path[:, 4]) != 0)[0] + 1
    return change, path[change, 4]


def test_every_task_is_registered():
    assert sorted(TASKS) == sorted(PICKING + TRACING)
    with pytest.raises(InputError, match="unknown task 'cook'.*pick_place"):
        make_task("cook")


@pytest.mark.parametrize("name", list(TASKS))
def test_demonstrations_stay_on_the_table_and_in_reach(name):
    camera, images, paths, poses = simulate_demos(name, n_demos=2, seed=1)
    assert len(images) == len(paths) == len(poses) == 2
    for image, path in zip(images, paths):
        assert image.shape == (720, 960, 3) and image.dtype == np.uint8
        t, xyz = path[:, 0], path[:, 1:4]
        assert 6.0 < t[-1] < 14.0 and t[0] == 0.0
        assert np.median(np.diff(t)) == pytest.approx(0.05)
        assert np.all((xyz[:, 0] > BOUNDS[0, 0]) & (xyz[:, 0] < BOUNDS[0, 1]))
        assert np.all((xyz[:, 1] > BOUNDS[1, 0]) & (xyz[:, 1] < BOUNDS[1, 1]))
        assert np.all((xyz[:, 2] > 0.0) & (xyz[:, 2] < 0.35))
        shoulder = np.array([0.0, 0.0, 0.089])  # UR5 shoulder; reach 0.85 m
        assert np.linalg.norm(xyz - shoulder, axis=1).max() < 0.85
        speed = np.linalg.norm(np.diff(xyz, axis=0), axis=1) / np.diff(t)
        assert speed.max() < 0.5  # a calm human motion, no jumps


@pytest.mark.parametrize("name", PICKING)
def test_gripper_closes_at_the_grasp_and_opens_at_the_place(name):
    task = make_task(name)
    _, _, paths, poses = simulate_demos(name, n_demos=2, seed=2)
    grasp, place = [w for w in task.waypoints if w.precise]
    for path, scene in zip(paths, poses):
        index, states = _gripper_events(path)
        assert states.tolist() == [1.0, 0.0]
        np.testing.assert_allclose(path[index[0], 1:4], grasp.world(scene)[0], atol=1.5e-3)
        np.testing.assert_allclose(path[index[1], 1:4], place.world(scene)[0], atol=1.5e-3)
        assert [grasp.frame, place.frame] == task.relevant


@pytest.mark.parametrize("name", TRACING)
def test_traces_follow_their_line_within_a_millimetre(name):
    task = make_task(name)
    _, _, paths, poses = simulate_demos(name, n_demos=2, seed=3)
    trace = [w for w in task.waypoints if len(w.points) > 1][0]
    for path, scene in zip(paths, poses):
        assert not path[:, 4].any()  # no gripper events
        line = trace.world(scene)
        on_trace = np.abs(path[:, 3] - line[0, 2]) < 1.5e-3  # the working height
        assert on_trace.sum() > 40  # seconds of work at 20 samples/s
        fractions = np.linspace(0, 1, 200)[None, :, None]
        dense = line[:-1, None, :] + fractions * np.diff(line, axis=0)[:, None]
        dense = dense.reshape(-1, 3)
        gap = np.linalg.norm(path[on_trace, None, 1:4] - dense[None], axis=2).min(axis=1)
        assert gap.max() < 1.5e-3


def test_demonstrations_vary_like_a_human_but_not_at_the_parts():
    task = make_task("pick_place")
    poses = task.sample_poses(np.random.default_rng(0), BOUNDS)
    ideal = demonstrate(task, poses)
    config = DemonstratorConfig()
    grasp = [w for w in task.waypoints if w.precise][0].world(poses)[0]
    for seed in range(4):
        demo = demonstrate(task, poses, np.random.default_rng(seed))
        start_offset = np.linalg.norm(demo[0, 1:3] - ideal[0, 1:3])
        assert 0 < start_offset <= config.start_spread + 1e-12
        assert abs(demo[-1, 0] / ideal[-1, 0] - 1.0) < 0.09  # timing within a few per cent
        # the motion between the parts differs by centimetres: compare at equal progress
        s = np.linspace(0, 1, 200)
        a = np.column_stack([np.interp(s, ideal[:, 0] / ideal[-1, 0], ideal[:, k]) for k in (1, 2, 3)])
        b = np.column_stack([np.interp(s, demo[:, 0] / demo[-1, 0], demo[:, k]) for k in (1, 2, 3)])
        assert 0.005 < np.linalg.norm(a - b, axis=1).max() < 0.06
        closing = _gripper_events(demo)[0][0]
        assert np.linalg.norm(demo[closing, 1:4] - grasp) < 1.5e-3
    np.testing.assert_allclose(ideal[0, 1:4], task.waypoints[0].points[0])  # the mean start


def test_ideal_path_is_the_truth_of_a_scene():
    image, truth, poses = simulate_scene("bolt", seed=4, index=2)
    np.testing.assert_array_equal(truth, demonstrate(make_task("bolt"), poses))
    again = simulate_scene("bolt", seed=4, index=2)
    np.testing.assert_array_equal(image, again[0])
    other = simulate_scene("bolt", seed=4, index=3)
    assert np.linalg.norm(other[2]["bolt"] - poses["bolt"]) > 1e-3


def test_simulation_is_deterministic_for_a_seed():
    a = simulate_demos("sort_boards", n_demos=2, seed=9)
    b = simulate_demos("sort_boards", n_demos=2, seed=9)
    c = simulate_demos("sort_boards", n_demos=2, seed=10)
    for k in range(2):
        np.testing.assert_array_equal(a[1][k], b[1][k])
        np.testing.assert_array_equal(a[2][k], b[2][k])
    assert not np.array_equal(a[2][0], c[2][0])


def _assert_on_the_table_and_apart(task, samples):
    kinds = task.kinds
    for poses in samples:
        names = list(poses)
        for i, a in enumerate(names):
            corners = part(kinds[a]).corners(poses[a])
            assert np.all((corners >= BOUNDS[:, 0]) & (corners <= BOUNDS[:, 1]))
            for b in names[i + 1:]:
                gap = np.linalg.norm(poses[a][:2] - poses[b][:2])
                assert gap >= part(kinds[a]).radius + part(kinds[b]).radius


@pytest.mark.parametrize("name", list(TASKS))
def test_poses_keep_parts_on_the_table_apart_and_stationary_ones_still(name):
    task = make_task(name)
    rng = np.random.default_rng(7)
    samples = [task.sample_poses(rng, BOUNDS) for _ in range(25)]
    _assert_on_the_table_and_apart(task, samples)
    for placement in task.parts:
        spread = np.ptp([p[placement.name] for p in samples], axis=0)
        if placement.stationary:
            assert not spread.any()
        else:
            assert spread[:2].min() > 0.02  # it moves
    clutter = [n for n in task.kinds if n.startswith("clutter_")]
    assert clutter and all(np.ptp([p[n][:2] for p in samples], axis=0).min() > 0.05 for n in clutter)


def _strata(task, scenes) -> dict[str, np.ndarray]:
    """Per task part, the stratum of x, y, theta of each scene in its range: array (n, 3) of int
    (0 for a stationary coordinate)."""
    n = len(scenes)
    strata = {}
    for p in task.parts:
        lo, hi = np.array([p.x, p.y, p.theta]).T
        width = np.where(hi > lo, hi - lo, 1.0)
        poses = np.array([scene[p.name] for scene in scenes])
        strata[p.name] = np.clip(np.floor((poses - lo) / width * n), 0, n - 1).astype(int)
    return strata


@pytest.mark.parametrize("name", list(TASKS))
@pytest.mark.parametrize("n", [3, 5])
def test_demonstrated_poses_fill_every_stratum_of_every_moving_coordinate(name, n):
    task = make_task(name)
    for seed in range(3):
        scenes = task.sample_spread_poses(np.random.default_rng([seed, 0]), BOUNDS, n)
        assert len(scenes) == n
        _assert_on_the_table_and_apart(task, scenes)
        for p in task.parts:
            strata = _strata(task, scenes)[p.name]
            for axis, bounds in enumerate((p.x, p.y, p.theta)):
                if bounds[0] == bounds[1]:  # a stationary coordinate stays put
                    assert np.all(strata[:, axis] == 0)
                    assert all(scene[p.name][axis] == bounds[0] for scene in scenes)
                else:  # each n-th of the range holds exactly one demonstration
                    assert sorted(strata[:, axis]) == list(range(n))


def test_uniform_scenes_can_leave_strata_empty_which_spread_ones_never_do():
    """Why the demonstrations are spread: five uniform draws often miss a fifth of theta."""
    task = make_task("pick_place")
    rng = np.random.default_rng(0)
    uniform = [[task.sample_poses(rng, BOUNDS) for _ in range(5)] for _ in range(20)]
    missed = [len(set(_strata(task, scenes)["cube"][:, 2])) < 5 for scenes in uniform]
    assert sum(missed) > 10  # 1 - 5!/5^5 = 96 % of the draws leave a fifth empty


def test_spread_demonstrations_are_deterministic_and_differ_between_seeds():
    task = make_task("sort_boards")
    a, b, c = (task.sample_spread_poses(np.random.default_rng([seed, 0]), BOUNDS, 5)
               for seed in (4, 4, 5))
    for name in task.kinds:
        np.testing.assert_array_equal([s[name] for s in a], [s[name] for s in b])
    assert not np.array_equal([s["board_small"] for s in a], [s["board_small"] for s in c])
    _, _, _, poses = simulate_demos("glue", n_demos=3, seed=2)
    np.testing.assert_array_equal([p["book"] for p in poses], [
        s["book"] for s in make_task("glue").sample_spread_poses(np.random.default_rng([2, 0]),
                                                                 BOUNDS, 3)])


def test_spread_poses_need_a_scene_and_room():
    task = make_task("pick_place")
    with pytest.raises(InputError, match="n must be at least 1, got 0"):
        task.sample_spread_poses(np.random.default_rng(0), BOUNDS, 0)
    with pytest.raises(TplfdError, match="could not spread 5 scenes"):
        task.sample_spread_poses(np.random.default_rng(0), BOUNDS * 0.2, 5, attempts=3)


def test_relevant_parts_are_those_the_path_uses():
    assert make_task("sort_boards").relevant == ["board_small", "green_box"]
    assert make_task("handover").relevant == ["package", "hand"]
    assert make_task("battery_holder").relevant == ["holder", "plate"]
    assert make_task("glue").relevant == ["book"]


def test_demonstrator_config_is_validated():
    with pytest.raises(InputError, match="speed"):
        DemonstratorConfig(speed=0)
    with pytest.raises(InputError, match="transfer_bump"):
        DemonstratorConfig(transfer_bump=(0.03, 0.01))
    with pytest.raises(InputError, match="n_demos"):
        simulate_demos("glue", n_demos=0)
