"""Plane motions' inlier tests (tplfd.vision.geometry): the fast forms against their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.vision.geometry import MatchShapes, Tolerance, inlier_matrix, motion_inliers, wrap_angle


def defined_inliers(a, b, src, dst, rotation, scale, anchor, tol):
    """inlier_matrix by its definition: residual, wrapped angle and log size ratio per element."""
    allowed = tol.distance
    if anchor is not None:
        allowed = allowed + np.abs(a[:, None]) * np.abs(src[None] - anchor[:, None]) * (np.sin(tol.angle) + tol.scale)
    close = np.abs(a[:, None] * src[None] + b[:, None] - dst[None]) <= allowed
    turn = np.abs(wrap_angle(rotation[None] - np.angle(a)[:, None])) <= tol.angle
    stretch = np.abs(np.log(scale[None] / np.abs(a)[:, None])) <= np.log1p(tol.scale)
    return close & turn & stretch


@pytest.mark.parametrize("rigid", [True, False])
@pytest.mark.parametrize("anchored", [True, False])
def test_inliers_are_the_matches_within_the_tolerances(rigid, anchored):
    rng = np.random.default_rng(7 + 2 * rigid + anchored)
    n, h = 400, 300                                    # more hypotheses than one block
    src = rng.normal(size=n) + 1j * rng.normal(size=n)
    scale = np.exp(rng.normal(0.0, 0.3, n))
    rotation = rng.uniform(-np.pi, np.pi, n)
    a = np.exp(1j * rng.uniform(-np.pi, np.pi, h)) * (1.0 if rigid else np.exp(rng.normal(0.0, 0.3, h)))
    b = 0.2 * (rng.normal(size=h) + 1j * rng.normal(size=h))
    # the matches agree with motion 0 up to noise about the size of the tolerances
    dst = a[0] * src + b[0] + 0.05 * (rng.normal(size=n) + 1j * rng.normal(size=n))
    rotation[: n // 2] = np.angle(a[0]) + rng.normal(0.0, 0.3, n // 2)      # half of them turn with it
    tol = Tolerance(distance=0.06, angle=np.radians(20.0), scale=0.25)
    anchor = src[rng.integers(0, n, h)] if anchored else None
    got = inlier_matrix(a, b, src, dst, rotation, scale, anchor, tol)
    expected = defined_inliers(a, b, src, dst, rotation, scale, anchor, tol)
    assert got.shape == (h, n) and got[0].sum() > 20       # the test has inliers to find
    np.testing.assert_array_equal(got, expected)
    if not anchored:       # one refined motion at a time, the matches' shapes computed once
        shapes = MatchShapes.of(rotation, scale)
        for k in range(0, h, 7):
            np.testing.assert_array_equal(motion_inliers(complex(a[k]), complex(b[k]), src, dst, shapes, tol),
                                          expected[k])
