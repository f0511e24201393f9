"""Relevant frames (Algorithm 2) on a case built like the paper's; RL against the exact search."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn import (TPGMM, RelevanceConfig, d_all, frames_from_poses, group_redundant,
                         select_relevant, select_relevant_exact)
from tplfd.learn.relevance import reproduction_cost
from tplfd.learn.synthetic import demonstrate, feature_poses, make_task, random_poses


@pytest.fixture(scope="module")
def trained():
    """Pick-and-place: 2 objects x 3 features + 6 irrelevant features -> 8 lead frames."""
    task = make_task(n_features=3, n_irrelevant=6, noise=0.0002, seed=5)
    _, leads = group_redundant(task.pos, task.ang, task.conf)
    A, b = task.frames(leads)
    model = TPGMM(8).fit(task.data, A, b)
    truth = sorted(int(np.nonzero(leads == r)[0][0]) for r in task.relevant)
    return task, leads, A, b, model, truth


def test_exact_search_finds_the_object_frames(trained):
    task, leads, A, b, model, truth = trained
    assert select_relevant_exact(model, task.data, A, b).tolist() == truth


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rl_finds_the_exact_best_set(trained, seed):
    task, leads, A, b, model, truth = trained
    best = select_relevant_exact(model, task.data, A, b)
    found = select_relevant(model, task.data, A, b, seed=seed)
    assert sorted(found.tolist()) == best.tolist()


def test_rl_is_reproducible_with_a_seed(trained):
    task, leads, A, b, model, truth = trained
    config = RelevanceConfig(seed=7, iter_tot=40)
    first = select_relevant(model, task.data, A, b, config=config)
    np.testing.assert_array_equal(first, select_relevant(model, task.data, A, b, config=config))


def test_the_default_config_explores_the_same_way_every_run(trained):
    """Same demonstrations, same frames (the standards): the default seed is fixed, not drawn from
    the OS (it was None, and sort_boards seed 1 chose [0, 2] or [2, 8] from run to run)."""
    task, leads, A, b, model, truth = trained

    def trace(config):
        steps = []
        frames = select_relevant(model, task.data, A, b, config=config,
                                 progress=lambda i, n, message: steps.append(message))
        return frames.tolist(), steps

    default = dataclasses.replace(RelevanceConfig(), iter_tot=40)
    first = trace(default)
    assert trace(default) == first
    assert trace(dataclasses.replace(default, seed=default.seed + 1)) != first   # the trace shows the seed


def test_selected_frames_generalise_and_beat_all_frames(trained):
    """New object and box poses, new irrelevant clutter: the selected frames reproduce the path."""
    task, leads, A, b, model, truth = trained
    rng = np.random.default_rng(11)
    selected = np.sort(select_relevant(model, task.data, A, b, seed=0))
    obj, box = random_poses(rng, 3)
    pos, ang = feature_poses(obj, box, 3, seed=5)                   # same rigid layout as training
    errors_sel, errors_all = [], []
    for n in range(3):
        truth_path = demonstrate(obj[n], box[n])
        new_pos = np.concatenate([pos[n], rng.uniform([0.1, -0.5], [0.8, 0.5], (6, 2))])
        new_ang = np.concatenate([ang[n], rng.uniform(-np.pi, np.pi, 6)])
        A_new, b_new = frames_from_poses(new_pos[leads], new_ang[leads])
        t = truth_path[:, 0]
        mu_sel, _ = model.reproduce(A_new[selected], b_new[selected], t, frames=selected)
        mu_all, _ = model.reproduce(A_new, b_new, t)
        errors_sel.append(d_all(mu_sel[:, :3], truth_path[:, 1:4]))
        errors_all.append(d_all(mu_all[:, :3], truth_path[:, 1:4]))
    assert max(errors_sel) < 0.02
    assert np.mean(errors_sel) < 0.6 * np.mean(errors_all)


def test_bad_input(trained):
    task, leads, A, b, model, truth = trained
    with pytest.raises(InputError, match="n_relevant=9 is larger than the number of frames P=8"):
        select_relevant(model, task.data, A, b, n_relevant=9)
    with pytest.raises(InputError, match="A must have shape"):
        select_relevant(model, task.data, A[:, :3], b)


def test_exact_search_refuses_too_many_combinations():
    task = make_task(n_features=1, n_irrelevant=38, n_points=20, seed=1)   # P = 40: C(40, 4) = 91390
    A, b = task.frames()
    model = TPGMM(2).fit(task.data, A, b)
    with pytest.raises(InputError, match="too many"):
        select_relevant_exact(model, task.data, A, b, n_relevant=4)


def test_progress_is_reported_once_per_period(trained):
    task, leads, A, b, model, truth = trained
    calls = []
    select_relevant(model, task.data, A, b, config=RelevanceConfig(seed=1, iter_period=5, iter_tot=20),
                    progress=lambda step, total, message: calls.append((step, total)))
    assert calls == [(5, 20), (10, 20), (15, 20), (20, 20)]


def test_the_cost_can_be_restricted_to_where_the_path_matters():
    task = make_task(n_demos=4, n_features=1, n_irrelevant=1, seed=5)
    A, b = frames_from_poses(task.pos, task.ang)
    model = TPGMM(n_components=5).fit(task.data, A, b)
    frames = [0, 1]
    everywhere = reproduction_cost(model, task.data, A, b, 0, frames)
    mask = np.zeros(task.data.shape[:2], dtype=bool)
    assert reproduction_cost(model, task.data, A, b, 0, frames, mask) == pytest.approx(everywhere)  # empty: all
    mask[0, :50] = True
    mu, _ = model.reproduce(A[0, frames], b[0, frames], task.data[0, :, 0], frames=frames)
    distance = np.linalg.norm(mu[:, :2] - task.data[0, :, 1:3], axis=1)
    expected = 0.5 * (distance.mean() + distance[:50].mean())
    assert reproduction_cost(model, task.data, A, b, 0, frames, mask) == pytest.approx(expected)


def test_auto_takes_the_exact_search_where_it_is_affordable(trained):
    """C(8, 2) * M reproductions are beyond an iterTot of 2 but within EXACT_REPRODUCTIONS: "auto"
    is the exact search, not Algorithm 2 cut to two iterations (sort_boards seed 1 with P = 10 was
    refused every run when auto compared with iterTot alone)."""
    from tplfd.learn.selection import EXACT_REPRODUCTIONS, select_frames
    task, leads, A, b, _, truth = trained
    A, b = A[:, ::-1], b[:, ::-1]                              # the relevant frames last, not first
    truth = sorted(A.shape[1] - 1 - i for i in truth)
    model = TPGMM(8).fit(task.data, A, b)
    starved = RelevanceConfig(iter_tot=1, iter_period=1)       # one draw: the policy stays uniform
    assert 28 * task.data.shape[0] <= EXACT_REPRODUCTIONS
    assert select_frames(model, task.data, A, b, None, 2, starved, method="rl").tolist() != truth
    found = select_frames(model, task.data, A, b, None, 2, starved, method="auto")
    assert found.tolist() == select_relevant_exact(model, task.data, A, b).tolist() == truth
