"""The not-a-knot cubic spline through knots, built and evaluated for the planner's use.

The same spline as ``scipy.interpolate.CubicSpline(x, y, axis=0)`` (its default not-a-knot end
conditions: the third derivative continuous at the second and the second-to-last knot; two knots
give the straight line, three the parabola), built by the same tridiagonal system of the knots'
slopes (a banded solve) but without SciPy's checks and wrappers, which cost more than the solve
for the planner's few dozen knots (it builds one per refinement of a joint path): half the time.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PPoly
from scipy.linalg import solve_banded


def not_a_knot_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The spline's first derivatives (n, d) at the knots ``x`` (n,) of values ``y`` (n, d)."""
    dx = np.diff(x)[:, None]
    slope = np.diff(y, axis=0) / dx
    n = len(x)
    if n == 2:
        return np.vstack([slope, slope])
    if n == 3:                                               # the parabola through the three
        A = np.array([[1.0, 1.0, 0.0], [dx[1, 0], 2 * (dx[0, 0] + dx[1, 0]), dx[0, 0]],
                      [0.0, 1.0, 1.0]])
        b = np.vstack([2 * slope[0], 3 * (dx[0] * slope[1] + dx[1] * slope[0]), 2 * slope[1]])
        return np.linalg.solve(A, b)
    bands = np.zeros((3, n))
    bands[1, 1:-1] = 2 * (dx[:-1, 0] + dx[1:, 0])
    bands[0, 2:] = dx[:-1, 0]
    bands[2, :-2] = dx[1:, 0]
    b = np.empty_like(y, dtype=float)
    b[1:-1] = 3 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    first, last = x[2] - x[0], x[-1] - x[-3]
    bands[1, 0], bands[0, 1] = dx[1, 0], first
    b[0] = ((dx[0] + 2 * first) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / first
    bands[1, -1], bands[2, -2] = dx[-2, 0], last
    b[-1] = (dx[-1] ** 2 * slope[-2] + (2 * last + dx[-1]) * dx[-2] * slope[-1]) / last
    return solve_banded((1, 1), bands, b, overwrite_ab=True, overwrite_b=True, check_finite=False)


def not_a_knot_spline(x, y) -> PPoly:
    """The not-a-knot spline through ``y`` (n, d) at ``x`` (n,), n >= 2, as SciPy's piecewise
    polynomial (coefficients (4, n - 1, d), the Hermite form of :func:`not_a_knot_slopes`, as
    SciPy's CubicSpline builds it; its evaluation is SciPy's compiled one)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    slopes = not_a_knot_slopes(x, y)
    dx = np.diff(x)[:, None]
    slope = np.diff(y, axis=0) / dx
    t = (slopes[:-1] + slopes[1:] - 2 * slope) / dx
    return PPoly.construct_fast(np.stack([t / dx, (slope - slopes[:-1]) / dx - t, slopes[:-1], y[:-1]]), x)


def derivatives(spline: PPoly, s, orders) -> np.ndarray:
    """The derivatives of ``orders`` (each 0 to 3) of the cubic ``spline`` (a PPoly of coefficients
    (4, n - 1, d)) at ``s`` (N,) -> (len(orders), N, d), from one search of the intervals (SciPy's
    evaluation searches and walks the coefficients once per order: three times the cost for the
    three orders of a limit check); beyond the ends the end pieces continue, as in SciPy's."""
    x, c = spline.x, spline.c
    s = np.asarray(s, dtype=float)
    k = np.clip(np.searchsorted(x, s, side="right") - 1, 0, len(x) - 2)
    t = (s - x[k])[:, None]
    c0, c1, c2, c3 = (np.take(c[i], k, axis=0) for i in range(4))       # each (N, d)
    out = np.empty((len(orders), len(s), c.shape[2]))
    slope = (3 * t) * c0 if {1, 2} & set(orders) else None            # 3 c0 t
    for i, order in enumerate(orders):
        if order == 0:
            np.add(((c0 * t + c1) * t + c2) * t, c3, out=out[i])
        elif order == 1:
            np.add((slope + 2 * c1) * t, c2, out=out[i])
        elif order == 2:
            np.multiply(slope + c1, 2.0, out=out[i])
        else:
            np.multiply(c0, 6.0, out=out[i])
    return out
