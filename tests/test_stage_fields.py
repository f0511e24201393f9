"""The teach-stage fields whose effect does not show on test_config_fields' small pick_place model
(grouping.eps, step, angle_floor; teach.relevance_cost; vision.min_cluster_size,
ambiguity_fraction; gmm.tol), each shown acting on an input where it matters: the stage the teach
flow calls, given that field of a TeachConfig read from tables as `tplfd teach --config` reads them."""

import numpy as np

from tplfd.learn import TPGMM, frames_from_poses
from tplfd.learn.em import fit_em
from tplfd.learn.grouping import group_redundant
from tplfd.learn.selection import relevant_frames
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import relevance_mask
from tplfd.vision import Features
from tplfd.vision.matching import geometric_check

M = 6


def config(tables: dict) -> TeachConfig:
    return TeachConfig.from_tables(tables)


def around(centres: np.ndarray, distance: float, spread: float, rng) -> np.ndarray:
    """Points (M, 2) at ``distance`` (std/mean = ``spread``) from ``centres`` (M, 2), in random directions."""
    d = distance * (1 + spread * np.resize([1.0, -1.0], len(centres)))
    bearing = rng.uniform(-np.pi, np.pi, len(centres))
    return centres + d[:, None] * np.column_stack([np.cos(bearing), np.sin(bearing)])


def chain_of_frames():
    """Three frames: 0-1 nearly rigid (distance ratio 0.06), 1-2 less so (0.10), 0-2 not at all."""
    rng = np.random.default_rng(0)
    p0 = rng.uniform(0, 1, (M, 2))
    p1 = around(p0, 0.1, 0.06, rng)
    pos = np.stack([p0, p1, around(p1, 0.1, 0.10, rng)], axis=1)
    return pos, np.zeros((M, 3)), np.array([0.9, 0.8, 0.7])


def leads(pos, ang, conf, tables) -> list[int]:
    return group_redundant(pos, ang, conf, config=config(tables).grouping)[1].tolist()


def test_grouping_eps_is_the_redundancy_threshold():
    frames = chain_of_frames()
    assert leads(*frames, {}) == [0, 1, 2]                              # 0.06 and 0.10 >= eps 0.05
    assert leads(*frames, {"grouping": {"eps": 0.08}}) == [0, 2]        # 0-1 grouped, 1-2 not


def test_grouping_step_is_how_far_eps_grows_to_reach_maxlead():
    frames = chain_of_frames()
    assert leads(*frames, {"grouping": {"maxlead": 2}}) == [0, 2]                    # eps 0.07
    assert leads(*frames, {"grouping": {"maxlead": 2, "step": 0.06}}) == [0]          # eps 0.11: all one


def test_grouping_angle_floor_bounds_the_angle_test_near_a_zero_mean():
    rng = np.random.default_rng(1)
    p0 = rng.uniform(0, 1, (M, 2))
    pos = np.stack([p0, p0 + 0.1], axis=1)                               # a constant distance
    ang = np.column_stack([np.zeros(M), rng.normal(0, 0.03, M)])          # relative angle ~0, 0.03 rad spread
    conf = np.array([0.9, 0.8])
    assert leads(pos, ang, conf, {}) == [0]                                  # 0.03 / 1.0 < 0.05
    assert leads(pos, ang, conf, {"grouping": {"angle_floor": 0.2}}) == [0, 1]   # 0.03 / 0.2 > 0.05


def test_relevance_cost_task_weighs_the_points_at_the_parts():
    """The path follows frame 1 for its first 80 % (in the air) and frame 0 for the rest (at the
    table): over the whole path frame 1 is the one relevant frame, at the parts frame 0."""
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 100)
    pos, ang = rng.uniform(-0.2, 0.2, (M, 2, 2)), rng.uniform(-np.pi, np.pi, (M, 2))
    loop = 0.05 * np.column_stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)])
    in_the_air = t < 0.8
    data = np.zeros((M, len(t), 5))
    data[..., 0] = t
    for m in range(M):
        seen = [pos[m, q] + loop @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
                for q, a in enumerate(ang[m])]
        data[m, :, 1:3] = np.where(in_the_air[:, None], seen[1], seen[0])
        data[m, :, 3] = np.where(in_the_air, 0.3, 0.01)
    A, b = frames_from_poses(pos, ang)
    model = TPGMM(config=config({"gmm": {"n_components": 8}}).gmm).fit(data, A, b)

    def relevant(cost: str) -> list[int]:
        c = config({"teach": {"relevance_cost": cost}})
        return relevant_frames(model, data, A, b, relevance_mask(data, 0.0, c), 1, c.relevance,
                               c.relevance_method).tolist()
    assert relevant("task") == [0]
    assert relevant("path") == [1]


def test_gmm_tol_ends_em_once_the_likelihood_gains_less():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 200)
    X = np.column_stack([t, np.sin(6 * t) + 0.01 * rng.standard_normal(len(t)), np.cos(6 * t)])
    steps = {tol: fit_em([X[None]], t, 4, config({"gmm": {"tol": tol, "n_components": 4}}).gmm)[1].n_steps
             for tol in (1e-5, 1.0)}
    assert steps[1.0] < steps[1e-5]
    _, report = fit_em([X[None]], t, 4, config({"gmm": {"tol": 1.0, "min_steps": 0}}).gmm)
    assert report.converged and report.n_steps == 2            # min_steps 0: the first gain decides


def test_vision_min_cluster_size_is_the_fewest_matches_moving_together():
    rng = np.random.default_rng(2)
    n = 12
    uv_a, uv_b = rng.uniform(0, 600, (n, 2)), rng.uniform(0, 600, (n, 2))
    uv_b[:4] = uv_a[:4] + [40.0, -25.0]                                   # four matches move together

    def features(uv, name):
        return Features(uv=uv, angle=np.zeros(n), response=np.ones(n), size=np.full(n, 5.0),
                        descriptors=np.zeros((n, 8), np.float32), detector="sift", source=name)
    kept = {size: geometric_check(features(uv_a, "a"), features(uv_b, "b"), np.arange(n), np.arange(n),
                                  config({"vision": {"min_cluster_size": size}}).vision).tolist()
            for size in (2, 4, 5)}
    assert kept[2] == kept[4] == [True] * 4 + [False] * 8
    assert kept[5] == [False] * n
