"""Choosing K by held-out demonstrations (tplfd.learn.held_out)."""

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn import TPGMM, GMMConfig, frames_from_poses
from tplfd.learn.held_out import held_out_components, held_out_error
from tplfd.learn.synthetic import make_task


@pytest.fixture(scope="module")
def task():
    task = make_task(n_demos=5, n_features=1, n_irrelevant=0, seed=3)
    A, b = frames_from_poses(task.pos[:, task.relevant], task.ang[:, task.relevant])
    mask = np.ones(task.data.shape[:2], dtype=bool)
    return task.data, A, b, np.ones(2, dtype=bool), mask


def test_more_gaussians_follow_the_held_out_path_better_than_one(task):
    data, A, b, oriented, mask = task
    one = held_out_error(data, A, b, oriented, mask, GMMConfig(n_components=1))
    eight = held_out_error(data, A, b, oriented, mask, GMMConfig(n_components=8))
    assert eight < 0.5 * one


def test_the_chosen_k_has_the_smallest_held_out_error_of_those_tried(task):
    data, A, b, oriented, mask = task
    k, scores = held_out_components(data, A, b, oriented, mask, GMMConfig(auto_range=(2, 12)))
    assert 2 <= k <= 12 and scores[k] == min(scores.values())
    assert len(scores) < 11          # a search, not every K
    for neighbour in (k - 1, k + 1):
        if neighbour in scores:
            assert scores[neighbour] >= scores[k]


def test_a_frame_windowed_out_of_the_path_is_held_out_as_if_absent_from_the_reproduction(task):
    data, A, b, oriented, mask = task
    config = GMMConfig(n_components=6)
    both = held_out_error(data, A, b, oriented, mask, config)
    without_box = held_out_error(data, A, b, oriented, mask, config, windows={1: (100.0, 200.0)})
    assert without_box > 2 * both                  # the box's frame carries the release: the folds lost it
    with pytest.raises(InputError, match="window of frame 5"):
        held_out_error(data, A, b, oriented, mask, config, windows={5: (0.0, 1.0)})


def test_the_mask_selects_the_points_scored(task):
    data, A, b, oriented, mask = task
    config = GMMConfig(n_components=4)
    start_only = np.zeros_like(mask)
    start_only[:, :20] = True
    assert held_out_error(data, A, b, oriented, start_only, config) != pytest.approx(
        held_out_error(data, A, b, oriented, mask, config))


def test_the_folds_fitted_in_threads_add_up_as_if_fitted_one_by_one(task):
    """The folds run in threads: their errors are combined by index, bit for bit the sequential mean."""
    data, A, b, oriented, mask = task
    config = GMMConfig(n_components=4)
    folds = []
    for m in range(len(data)):
        rest = np.arange(len(data)) != m
        mu, _ = TPGMM(config=config).fit(data[rest], A[rest], b[rest], oriented).reproduce(A[m], b[m], data[m, :, 0])
        folds.append(float(np.linalg.norm(mu[:, :3] - data[m, :, 1:4], axis=1)[mask[m]].mean()))
    assert held_out_error(data, A, b, oriented, mask, config) == float(np.mean(folds))


def test_bad_input_is_refused(task):
    data, A, b, oriented, mask = task
    with pytest.raises(InputError, match="at least 3 demonstrations"):
        held_out_components(data[:2], A[:2], b[:2], oriented, mask[:2], GMMConfig())
    with pytest.raises(InputError, match="mask must have shape"):
        held_out_components(data, A, b, oriented, mask[:, :5], GMMConfig())
