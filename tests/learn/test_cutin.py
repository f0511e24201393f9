"""B-spline cut-in geometry and timing; metrics; planar frames; configs."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn import (CutInConfig, GMMConfig, GroupingConfig, RelevanceConfig, cut_in, d_all,
                         d_end, d_start, frames_from_poses)
from tplfd.learn.cutin import cut_in_index, moving_speed


def arc_path(n=101, duration=5.0):
    """A planar arc at z = 0.2 with a gripper column, speed varying along it."""
    s = np.linspace(0, 1, n)
    t = duration * s**1.2
    return np.column_stack([t, s, 0.3 * np.sin(np.pi * s), np.full(n, 0.2), (s > 0.7).astype(float)])


def cut_arc_from_above():
    """The arc cut in from a point above it: (path, start, joined path, cut-in index, index of the join)."""
    path, a = arc_path(), np.array([0.35, -0.15, 0.25])
    out = cut_in(path, a)
    c = cut_in_index(path[:, 1:4], a, len(path) - 1)
    return path, a, out, c, len(out) - (len(path) - c)


def turning_angles(xyz):
    d = np.diff(xyz, axis=0)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip((d[1:] * d[:-1]).sum(1), -1, 1)))


def test_cut_in_point_is_nearest_in_the_plane_of_a_start_and_end():
    path = arc_path()
    a = np.array([0.45, 0.0, 0.2])
    c = cut_in_index(path[:, 1:4], a, len(path) - 1)
    # the plane of a, O_s and O_e is z = 0.2 (all three there): nearest in x-y
    want = np.argmin(np.linalg.norm(path[:, 1:3] - a[:2], axis=1))
    assert c == want


def test_cut_in_distance_is_measured_after_projection_on_the_plane():
    """A path rising out of the plane of a, O_s, O_e (z = 0): in 3-D a point near the start is nearest, in the
    plane the point below a is."""
    s = np.linspace(0, 1, 101)
    points = np.column_stack([s, np.zeros_like(s), np.sin(np.pi * s)])
    a = np.array([0.3, 0.5, 0.0])
    assert np.argmin(np.linalg.norm(points - a, axis=1)) < 5
    assert cut_in_index(points, a, 100) == 30


def test_joined_path_is_smooth_keeps_timing_and_ends_at_the_end():
    path, a, out, c, joint = cut_arc_from_above()
    np.testing.assert_allclose(out[0, 1:4], a)
    assert out[0, 0] == path[0, 0]
    np.testing.assert_allclose(out[-1, 1:], path[-1, 1:])
    kept = out[-(len(path) - c):]
    np.testing.assert_allclose(kept[:, 1:], path[c:, 1:])
    np.testing.assert_allclose(np.diff(kept[:, 0]), np.diff(path[c:, 0]))      # durations unchanged
    assert np.all(np.diff(out[:, 0]) > 0)
    angles = turning_angles(out[:, 1:4])
    assert angles[joint - 1] < 10.0                                              # tangent-continuous
    assert angles.max() < 15.0                                                   # no sharp turn
    naive = turning_angles(np.vstack([a, path[c:, 1:4]]))
    assert angles.max() < naive[0]


def test_new_segment_moves_at_the_paths_moving_speed():
    path, _, out, c, joint = cut_arc_from_above()
    seg = out[:joint + 1]
    speed_new = np.linalg.norm(np.diff(seg[:, 1:4], axis=0), axis=1).sum() / (seg[-1, 0] - seg[0, 0])
    np.testing.assert_allclose(speed_new, moving_speed(path[:, 0], path[:, 1:4]), rtol=0.05)
    np.testing.assert_allclose(seg[:, 4], path[c, 4])                           # gripper held


def resting_path():
    """A path that rests 2 s at its start, moves 0.5 m in 2 s, rests 1 s: (T, 5)."""
    t = np.linspace(0.0, 5.0, 501)
    s = np.clip((t - 2.0) / 2.0, 0.0, 1.0)
    return np.column_stack([t, 0.3 + 0.5 * s, np.zeros_like(t), np.full_like(t, 0.2), np.zeros_like(t)])


def test_moving_speed_is_the_speed_where_the_path_moves():
    path = resting_path()
    assert moving_speed(path[:, 0], path[:, 1:4]) == pytest.approx(0.25, rel=0.02)
    assert moving_speed(path[:, 0], np.zeros((501, 3))) == 0.0


@pytest.mark.parametrize("start", [(0.3, 0.001, 0.2), (0.3, 0.0, 0.25), (0.5, 0.3, 0.4), (0.2, -0.2, 0.1)])
def test_a_cut_in_where_the_path_rests_keeps_the_paths_pace(start):
    # the local speed at the cut-in point was ~0 there: the joined path crawled
    path = resting_path()
    out = cut_in(path, np.array(start))
    joint = len(out) - (len(path) - cut_in_index(path[:, 1:4], np.array(start), len(path) - 1))
    added = np.linalg.norm(np.diff(out[:joint + 1, 1:4], axis=0), axis=1).sum()
    assert out[joint, 0] - out[0, 0] == pytest.approx(added / 0.25, rel=0.05, abs=1e-6)
    assert 0.7 <= (out[-1, 0] - out[0, 0]) / (path[-1, 0] - path[0, 0]) <= 1.5


def test_latest_bounds_the_cut_in():
    path = arc_path()
    a = np.array([0.9, 0.05, 0.2])                                               # beside the end
    assert cut_in_index(path[:, 1:4], a, len(path) - 1) > 80
    out = cut_in(path, a, latest=20)
    c = cut_in_index(path[:, 1:4], a, 20)
    assert c <= 20
    np.testing.assert_allclose(out[-(len(path) - c):, 1:], path[c:, 1:])


def test_start_on_the_path_returns_the_path_from_there():
    path = arc_path()
    out = cut_in(path, path[0, 1:4])
    np.testing.assert_allclose(out, path)


def test_collinear_start_uses_3d_distance():
    t = np.linspace(0, 1, 11)
    path = np.column_stack([t, t, np.zeros(11), np.zeros(11)])
    out = cut_in(path, np.array([-0.5, 0.0, 0.0]))
    np.testing.assert_allclose(out[-11:, 1:], path[:, 1:])
    np.testing.assert_allclose(out[0, 1:4], [-0.5, 0, 0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(path=np.zeros((1, 4)), start=np.zeros(3)), "path must have shape"),
    (dict(path=arc_path(), start=np.zeros(2)), "start must have shape"),
    (dict(path=arc_path(), start=np.zeros(3), latest=500), "latest must be"),
    (dict(path=arc_path()[::-1], start=np.zeros(3)), "increase strictly"),
    (dict(path=np.full((3, 4), np.nan), start=np.zeros(3)), "path has a NaN"),
])
def test_cut_in_bad_input(kwargs, match):
    with pytest.raises(InputError, match=match):
        cut_in(**kwargs)


def test_metrics():
    demo = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    rep = demo + [[0.0, 3.0], [4.0, 3.0], [0.0, 1.0]]
    assert d_all(rep, demo) == pytest.approx((3 + 5 + 1) / 3)
    assert d_start(rep, demo) == pytest.approx(3.0)
    assert d_end(rep, demo) == pytest.approx(1.0)
    assert d_end(rep[:2], demo) == pytest.approx(np.hypot(3.0, 3.0))
    with pytest.raises(InputError, match="same shape"):
        d_all(rep[:2], demo)


def test_frames_from_poses_map_frame_points_to_the_table():
    A, b = frames_from_poses(np.array([[0.5, -0.2], [0.0, 0.3]]), np.array([np.pi / 2, 0.0]))
    assert A.shape == (2, 5, 5) and b.shape == (2, 5)
    local = np.array([1.0, 0.1, 0.0, 0.4, 1.0])                      # t, x, y, z, g in the frame
    np.testing.assert_allclose(A[0] @ local + b[0], [1.0, 0.5, -0.1, 0.4, 1.0], atol=1e-12)
    np.testing.assert_allclose(A[1] @ local + b[1], [1.0, 0.1, 0.3, 0.4, 1.0])
    with pytest.raises(InputError, match="pos must have shape"):
        frames_from_poses(np.zeros((2, 3)), np.zeros(2))
    with pytest.raises(InputError, match="n_dims"):
        frames_from_poses(np.zeros(2), np.zeros(()), n_dims=1)


def test_configs_have_the_papers_defaults_and_validate():
    assert (GroupingConfig().eps, GroupingConfig().step, GroupingConfig().maxlead) == (0.05, 0.01, 25)
    assert RelevanceConfig().n_relevant == 2
    assert RelevanceConfig().resolved(25) == (25, 500)
    assert GMMConfig().n_components == "auto"
    for make, match in ((lambda: GroupingConfig(eps=0), "eps"), (lambda: RelevanceConfig(n_relevant=0), "n_relevant"),
                        (lambda: GMMConfig(reg=-1), "reg"), (lambda: CutInConfig(min_speed=0), "min_speed"),
                        (lambda: RelevanceConfig(iter_tot=0), "iter_tot"),
                        (lambda: GMMConfig(auto_range=(8, 4)), "auto_range"),
                        (lambda: GMMConfig(auto_range=(4.0, 40)), "auto_range"),
                        (lambda: GMMConfig(auto_range=40), "auto_range")):
        with pytest.raises(InputError, match=match):
            make()
