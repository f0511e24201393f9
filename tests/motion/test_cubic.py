"""The planner's not-a-knot spline is SciPy's CubicSpline, value and derivatives."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from tplfd.motion.cubic import derivatives, not_a_knot_spline


@pytest.mark.parametrize("n", [2, 3, 4, 5, 12, 60])
def test_the_spline_is_scipys_cubic_spline(n):
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.uniform(0.001, 0.1, n))
    y = rng.normal(size=(n, 6))
    ours, scipys = not_a_knot_spline(x, y), CubicSpline(x, y, axis=0)
    s = np.linspace(x[0] - 0.01, x[-1] + 0.01, 400)          # beyond the ends too
    for order in range(4):
        np.testing.assert_allclose(ours(s, order), scipys(s, order), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ours(x), y, atol=1e-12)            # through the knots


def test_several_orders_at_once_are_scipys_one_by_one():
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.uniform(0.001, 0.1, 30))
    spline = not_a_knot_spline(x, rng.normal(size=(30, 6)))
    s = rng.uniform(x[0] - 0.02, x[-1] + 0.02, 500)              # unsorted, beyond the ends too
    for orders in [(0, 1, 2, 3), (1, 2, 3), (3, 1), (2,), (0,)]:
        np.testing.assert_allclose(derivatives(spline, s, orders),
                                   np.stack([spline(s, nu) for nu in orders]), rtol=1e-12, atol=1e-12)
