"""The smoothest path within TP-GMR's Gaussians (tplfd.learn.smoothing)."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn.smoothing import second_derivative, smoothest_path


def _line_with_zigzag(n: int = 201):
    """A 1 m straight line over 10 s with a 1 cm zig-zag on it; the gripper column g."""
    t = np.linspace(0.0, 10.0, n)
    line = np.column_stack([t / 10.0, np.zeros(n), np.full(n, 0.2)])
    zigzag = 0.01 * np.sign(np.sin(2 * np.pi * t / 0.3))
    mu = np.column_stack([line[:, 0], zigzag, line[:, 2], (t > 5).astype(float)])
    return t, line, mu


def _covariances(std: np.ndarray) -> np.ndarray:
    """Isotropic covariances (T, 4, 4) with the given standard deviations (T,)."""
    return (std[:, None, None] ** 2) * np.eye(4)


def test_second_derivative_is_exact_on_a_parabola_with_uneven_spacing():
    t = np.cumsum(np.r_[0.0, np.random.default_rng(0).uniform(0.05, 0.2, 30)])
    np.testing.assert_allclose(second_derivative(t) @ (3.0 * t**2 - t), 6.0, rtol=1e-9)


def test_a_zigzag_within_wide_gaussians_is_smoothed_out():
    t, line, mu = _line_with_zigzag()
    smooth = smoothest_path(mu, _covariances(np.full(t.size, 0.02)), t, accel_scale=0.5)
    before = np.abs(mu[:, 1]).mean()
    assert np.abs(smooth[:, 1]).mean() < 0.2 * before
    length = np.linalg.norm(np.diff(smooth[:, :3], axis=0), axis=1).sum()
    assert length < 1.02                                                      # the 1 m line, not 1 m + zig-zags
    np.testing.assert_array_equal(smooth[:, 3], mu[:, 3])                     # the gripper is not smoothed


def test_where_the_gaussians_are_tight_the_path_stays_on_the_mean():
    t, _, mu = _line_with_zigzag()
    at_part = (t > 4) & (t < 6)
    mu[at_part, 1] = 0.0                                                      # the demonstrations agree there
    std = np.where(at_part, 0.0005, 0.02)                                     # 0.5 mm at the part
    smooth = smoothest_path(mu, _covariances(std), t, accel_scale=0.5)
    assert np.abs(smooth[at_part, :3] - mu[at_part, :3]).max() < 0.0015       # within 3 standard deviations
    assert np.abs(smooth[~at_part, 1]).mean() < 0.5 * np.abs(mu[~at_part, 1]).mean()


def test_a_larger_acceleration_scale_keeps_closer_to_the_mean():
    t, _, mu = _line_with_zigzag()
    sigma = _covariances(np.full(t.size, 0.02))
    gaps = [np.abs(smoothest_path(mu, sigma, t, a)[:, 1] - mu[:, 1]).mean() for a in (0.1, 1.0, 10.0)]
    assert gaps[0] > gaps[1] > gaps[2]


@pytest.mark.parametrize("change, match", [
    (lambda mu, s, t: (mu, s, t, 0.0), "accel_scale"),
    (lambda mu, s, t: (mu, s, t, np.nan), "accel_scale"),
    (lambda mu, s, t: (mu, s[:-1], t, 0.5), "must be"),
    (lambda mu, s, t: (mu, s, t[::-1], 0.5), "increasing"),
    (lambda mu, s, t: (np.where(np.arange(mu.size).reshape(mu.shape) == 7, np.nan, mu), s, t, 0.5), "mu"),
])
def test_bad_input_is_named(change, match):
    t, _, mu = _line_with_zigzag(21)
    with pytest.raises(InputError, match=match):
        smoothest_path(*change(mu, _covariances(np.full(t.size, 0.02)), t))
