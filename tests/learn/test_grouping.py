"""Grouping redundant frames (Algorithm 1): rigid objects, shared orientations, angles near +-pi."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from tplfd.errors import InputError
from tplfd.learn import group_redundant, redundancy_ratios
from tplfd.learn.synthetic import make_task


def rigid_features(poses, offsets, turns):
    """Features fixed on a rigid object.  poses (M, 3); offsets (F, 2); turns (F,) -> pos (M, F, 2), ang (M, F)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    pos = poses[:, None, :2] + np.einsum("mij,fj->mfi", R, offsets)
    return pos, np.angle(np.exp(1j * (poses[:, 2:3] + turns)))


def test_rigid_objects_sharing_an_orientation_are_grouped():
    task = make_task(n_features=4, n_irrelevant=5, noise=0.0002, seed=2)
    labels, leads = group_redundant(task.pos, task.ang, task.conf)
    # same partition as the true objects
    assert len(leads) == len(np.unique(task.objects))
    for k in np.unique(task.objects):
        assert len(np.unique(labels[task.objects == k])) == 1
    # the lead of each object is its most confident frame
    for g, lead in enumerate(leads):
        members = np.nonzero(labels == g)[0]
        assert lead == members[np.argmax(task.conf[members])]


def test_paper_ratio_fails_on_a_shared_orientation_but_ours_groups():
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(0, 1, (6, 2)), rng.uniform(-3, 3, 6)])
    pos, ang = rigid_features(poses, np.array([[0.0, 0.0], [0.05, 0.02]]), np.zeros(2))
    ang = ang + rng.normal(0, 0.005, ang.shape)
    delta = ang[:, 0] - ang[:, 1]
    assert np.std(delta) / abs(np.mean(delta)) > 0.05        # the paper's literal test rejects them
    labels, _ = group_redundant(pos, ang, np.array([0.9, 0.8]))
    assert labels[0] == labels[1]


def test_relative_angle_near_pi_wraps():
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(0, 1, (6, 2)), rng.uniform(-3, 3, 6)])
    pos, ang = rigid_features(poses, np.array([[0.0, 0.0], [0.05, 0.0]]), np.array([0.0, np.pi]))
    ang = np.angle(np.exp(1j * (ang + rng.normal(0, 0.01, ang.shape))))
    delta = ang[:, 0] - ang[:, 1]
    assert np.any(delta > 3.0) and np.any(delta < -3.0)       # straddles +-pi
    ratio = redundancy_ratios(pos, ang)
    assert ratio[0, 1] < 0.05
    labels, _ = group_redundant(pos, ang, np.array([0.5, 0.6]))
    assert labels[0] == labels[1]


def test_ratio_equals_the_papers_where_it_is_well_defined():
    rng = np.random.default_rng(2)
    pos = rng.uniform(0, 1, (5, 2, 2))
    ang = np.column_stack([rng.uniform(1.4, 1.6, 5), rng.uniform(-0.1, 0.1, 5)])   # mean ~1.5 rad, no wrap
    db = np.linalg.norm(pos[:, 0] - pos[:, 1], axis=1)
    da = ang[:, 0] - ang[:, 1]
    paper = max(np.std(db) / np.mean(db), np.std(da) / abs(np.mean(da)))           # eqs. 3-7
    np.testing.assert_allclose(redundancy_ratios(pos, ang)[0, 1], paper, rtol=1e-9)


def test_eps_grows_until_at_most_maxlead_leads_and_no_further():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 1, (5, 40, 2))
    pos[:, 20:] = pos[:, :20] + rng.normal(0, 0.01, (5, 20, 2))   # weakly coupled pairs
    ang = rng.uniform(-np.pi, np.pi, (5, 40))
    conf = rng.uniform(size=40)
    labels, leads = group_redundant(pos, ang, conf, maxlead=10)
    assert len(leads) <= 10
    # the paper's loop, literally: eps = 0.05 + n 0.01 until at most maxlead objects
    ratio = redundancy_ratios(pos, ang)
    n = 0
    while connected_components(ratio < 0.05 + n * 0.01, directed=False)[0] > 10:
        n += 1
    want = connected_components(ratio < 0.05 + n * 0.01, directed=False)[1]
    assert n > 0
    same = labels[:, None] == labels[None, :]
    np.testing.assert_array_equal(same, want[:, None] == want[None, :])


def test_unrelated_frames_stay_apart():
    rng = np.random.default_rng(4)
    pos = rng.uniform(0, 1, (5, 6, 2))
    ang = rng.uniform(-np.pi, np.pi, (5, 6))
    labels, leads = group_redundant(pos, ang, np.ones(6))
    assert len(leads) == 6 and len(np.unique(labels)) == 6


@pytest.mark.parametrize("args, match", [
    ((np.zeros((1, 3, 2)), np.zeros((1, 3)), np.ones(3)), "at least 2 demonstrations"),
    ((np.zeros((2, 3, 2)), np.zeros((2, 4)), np.ones(3)), "shape"),
    ((np.full((2, 3, 2), np.nan), np.zeros((2, 3)), np.ones(3)), "pos has a NaN"),
])
def test_bad_input(args, match):
    with pytest.raises(InputError, match=match):
        group_redundant(*args)
    with pytest.raises(InputError, match="maxlead"):
        group_redundant(np.zeros((2, 3, 2)), np.zeros((2, 3)), np.ones(3), maxlead=0)
