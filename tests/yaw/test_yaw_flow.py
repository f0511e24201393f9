"""Teach and reproduce with the tool's yaw on a simulated task, and the position-only special case."""

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn import GMMConfig
from tplfd.learn.yaw import equivalent_error
from tplfd.model import TaskModel
from tplfd.observation import image_observation
from tplfd.reproduce_flow import cut_in_limit, reproduce, reproduce_from_poses
from tplfd.sim import make_task, simulate_demos, simulate_scene
from tplfd.sim.demonstrator import DemonstratorConfig
from tplfd.sim.outcome import task_outcome
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import teach_from_observations

TASK, SEED = "pick_place", 1
CONFIG = TeachConfig(gmm=GMMConfig(n_components=30), hands="off")     # one EM fit: fast
WITH_YAW = DemonstratorConfig(yaw=True)


@pytest.fixture(scope="module")
def demos():
    camera, images, paths, _ = simulate_demos(TASK, 5, SEED, demonstrator=WITH_YAW)
    observations = [image_observation(im, CONFIG.vision, f"demo {m}", with_hands=False)
                    for m, im in enumerate(images)]
    return camera, observations, paths


@pytest.fixture(scope="module")
def taught(demos):
    camera, observations, paths = demos
    return teach_from_observations(observations, paths, camera, CONFIG, task=TASK)


def _switches(path):
    return np.flatnonzero(np.diff(path[:, 4] > 0.5)) + 1


def test_a_new_scene_gets_the_yaw_at_grasp_and_release_and_the_cube_lands_in_the_box(demos, taught):
    camera, _, _ = demos
    model, _ = taught
    assert model.yaw is not None and model.yaw.order == 4              # the cube: either face pair
    for index in range(2):
        image, truth, poses = simulate_scene(TASK, SEED, index, demonstrator=WITH_YAW)
        path, _ = reproduce(model, image, camera=camera)
        assert path.shape[1] == 6
        error = equivalent_error(path[_switches(path), 5], truth[_switches(truth), 5], np.pi / 2)
        assert np.all(error < np.radians(2))
        outcome = task_outcome(make_task(TASK), poses, path)
        assert outcome.success, outcome
        assert not task_outcome(make_task(TASK), poses, path[:, :5]).success or \
            abs(np.angle(np.exp(4j * (poses["box"][2] - poses["cube"][2])))) < np.radians(12)


def test_the_cut_in_turns_from_the_robots_yaw_and_the_model_file_keeps_the_yaw(demos, taught, tmp_path):
    camera, _, _ = demos
    model, _ = taught
    model.save(tmp_path / "m.json")
    loaded = TaskModel.load(tmp_path / "m.json")
    assert loaded.yaw == model.yaw
    image, _, _ = simulate_scene(TASK, SEED, 0, demonstrator=WITH_YAW)
    path, located = reproduce(model, image, camera=camera)
    joined = reproduce_from_poses(loaded, located, start=(0.42, 0.05, 0.28, 2.5))
    assert joined[0, 5] == pytest.approx(2.5)
    assert np.abs(np.diff(joined[:, 5])).max() < 0.5                     # a smooth turn, no spin
    grasp = _switches(joined)[0]
    turn = joined[grasp, 5] - 2.5                                        # the nearest equivalent grip:
    assert equivalent_error(joined[grasp, 5], path[_switches(path)[0], 5], model.yaw.period) < 1e-6
    assert abs(turn) <= model.yaw.period / 2 + 0.1                      # about half the symmetry's period at most


@pytest.mark.slow
def test_the_cut_in_turns_the_tool_in_one_sweep_over_the_free_motion_before_the_approach(demos, taught):
    camera, _, _ = demos
    model, _ = taught
    image, _, _ = simulate_scene(TASK, SEED, 1, demonstrator=WITH_YAW)
    path, located = reproduce(model, image, camera=camera)
    start = (0.42, 0.05, 0.28, float(path[0, 5]) + 1.0)
    joined = reproduce_from_poses(model, located, start=start)
    approach = len(joined) - len(path) + cut_in_limit(path, located.pos, model.camera.table_z, model.work_height)
    turn = np.diff(joined[:approach + 1, 5])
    assert approach > 3 and np.all(turn * np.sign(turn.sum()) >= 0)      # one way, no wiggle, not squeezed
    assert np.abs(turn).max() < 2 * abs(turn.sum()) / approach            # a smoothstep peaks at 1.5x the mean
    model_yaw = path[len(path) - len(joined) + approach:, 5]              # the model's from the approach on
    assert np.max(equivalent_error(joined[approach:, 5], model_yaw, model.yaw.period)) < 1e-9


def test_without_yaw_the_flow_is_the_position_only_one_and_with_it_the_positions_are_too(demos, taught):
    camera, observations, paths = demos
    plain, _ = teach_from_observations(observations, [p[:, :5] for p in paths], camera, CONFIG, task=TASK)
    off, _ = teach_from_observations(observations, paths, camera,
                                     TeachConfig(gmm=GMMConfig(n_components=30), hands="off", yaw=False), task=TASK)
    assert plain.yaw is None and off.yaw is None
    assert plain.tpgmm.to_dict() == off.tpgmm.to_dict()
    image, _, _ = simulate_scene(TASK, SEED, 0)
    a, _ = reproduce(plain, image, camera=camera)
    b, _ = reproduce(off, image, camera=camera)
    assert a.shape[1] == 5
    np.testing.assert_array_equal(a, b)
    model, _ = taught                                    # with the yaw: the same positions
    assert model.tpgmm.n_components == plain.tpgmm.n_components
    with_yaw, _ = reproduce(model, image, camera=camera)
    np.testing.assert_allclose(with_yaw[:, :5], a, atol=1e-9)


def test_demonstrations_with_and_without_yaw_are_refused(demos):
    camera, observations, paths = demos
    mixed = [paths[0][:, :5], *paths[1:]]
    with pytest.raises(InputError, match=r"demonstrations \[2, 3, 4, 5\] carry the tool's yaw"):
        teach_from_observations(observations, mixed, camera, CONFIG, task=TASK)
