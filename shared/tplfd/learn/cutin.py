"""B-spline cut-in (section 3.8): join a new start point to a reproduced path without a sharp turn.

1. Build the coordinate system of the new start a, the path's start O_s and end O_e (the plane
   through the three points); project the path points on that plane; the cut-in point O_c is the
   point whose projection is nearest to a (among points 0..latest). Points before O_c are dropped.
   If a, O_s and O_e are collinear the plane is undefined and plain 3-D distances are used.
2. A cubic spline (a cubic B-spline in interpolating form) through the knots a, O_c and the next
   path point O_n after O_c (the next one that differs from O_c), parametrised by chord length,
   natural at a and leaving O_n along the path's own tangent there, joins a to O_c. Its piece from a
   to O_c is sampled and put before the kept path O_c, ...: the path is tangent-continuous at the
   joint and ends where it ended.
3. Timing: the new segment starts at the path's first time and lasts its arc length divided by the
   path's moving speed (:func:`moving_speed`: its mean speed where it moves, never below
   ``CutInConfig.min_speed``), sampled at the path's local time step; the kept points keep their
   durations between each other. (The paper leaves the timing open; why not the local speed at
   O_c: docs/learning.md.)
Columns after x, y, z (the gripper, ...) take their values at O_c along the new segment; callers
pass ``latest`` (the first gripper event, the first approach to a relevant frame) so that the
cut-in cannot skip the part of the task that matters.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from tplfd.errors import InputError
from tplfd.learn import checks
from tplfd.learn.config import CutInConfig

_TINY = 1e-9


def cut_in_index(points: np.ndarray, start: np.ndarray, latest: int) -> int:
    """Step 1: index of the cut-in point.  points : (T, 3), start : (3,); search 0..latest."""
    rel = points - start
    normal = np.cross(points[0] - start, points[-1] - start)
    scale = max(np.abs(rel).max(), _TINY)
    dist2 = (rel**2).sum(1)
    if np.linalg.norm(normal) > _TINY * scale**2:
        n = normal / np.linalg.norm(normal)
        dist2 = dist2 - (rel @ n) ** 2                # distance to a within the plane
    return int(np.argmin(dist2[:latest + 1]))


def moving_speed(t: np.ndarray, points: np.ndarray, resting_fraction: float = 0.1) -> float:
    """The path's pace: its mean speed over the steps where it moves (faster than
    ``resting_fraction`` of its fastest step), m/s; 0 for a path that never moves.

    t : (T,) times;  points : (T, 3) positions
    """
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    dt = np.diff(t)
    speed = step / dt
    moving = speed > resting_fraction * speed.max() if speed.size and speed.max() > 0 else np.zeros(0, bool)
    return float(step[moving].sum() / dt[moving].sum()) if moving.any() else 0.0


def _next_distinct(points: np.ndarray, c: int) -> int | None:
    moved = np.nonzero(np.linalg.norm(points[c + 1:] - points[c], axis=1) > _TINY)[0]
    return None if moved.size == 0 else c + 1 + int(moved[0])


def _tangent(points: np.ndarray, n: int) -> np.ndarray:
    """Unit tangent of the path at point n (central difference where possible)."""
    lo, hi = max(n - 1, 0), min(n + 1, len(points) - 1)
    d = points[hi] - points[lo]
    return d / max(np.linalg.norm(d), _TINY)


def _join(points: np.ndarray, start: np.ndarray, c: int, n: int | None) -> tuple[CubicSpline, float, float]:
    """Step 2: the joining spline, its chord parameter at O_c and its arc length from a to O_c.

    n : index of the next point after O_c that differs from it, or None (a straight segment).
    """
    natural = (2, np.zeros(points.shape[1]))
    if n is None:
        knots = np.stack([start, points[c]])
        bc = (natural, natural)
    else:
        knots = np.stack([start, points[c], points[n]])
        bc = (natural, (1, _tangent(points, n)))
    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))]
    spline = CubicSpline(chord, knots, bc_type=bc)
    fine = spline(np.linspace(0.0, chord[1], 200))
    return spline, chord[1], float(np.linalg.norm(np.diff(fine, axis=0), axis=1).sum())


def cut_in(path, start, latest: int | None = None, config: CutInConfig | None = None) -> np.ndarray:
    """Join the new start point to the path (section 3.8).

    Parameters
    ----------
    path : ndarray, shape (T, 1+D)
        Columns t (s, strictly increasing), x, y, z (m), other columns...; T >= 2.
    start : ndarray, shape (3,)
        The new start point a (x, y, z), m.
    latest : int or None
        Index of the last point the cut-in may take; None: any.
    config : CutInConfig or None
        None: ``CutInConfig()``.

    Returns
    -------
    ndarray, shape (T', 1+D)
        The joined path, from a at the path's first time to the path's end.

    Raises
    ------
    InputError
        If the path or start is malformed, its times do not increase or ``latest`` is out of range.
    """
    config = config if config is not None else CutInConfig()
    path = checks.finite_array("path", path, ndim=2)
    start = checks.finite_array("start", start, ndim=1)
    n_sp = config.n_spatial
    if path.shape[0] < 2 or path.shape[1] < 1 + n_sp:
        raise InputError(f"path must have shape (T>=2, >={1 + n_sp}), got {path.shape}")
    if start.shape != (n_sp,):
        raise InputError(f"start must have shape ({n_sp},), got {start.shape}")
    if np.any(np.diff(path[:, 0]) <= 0):
        raise InputError("path times (column 0) must increase strictly")
    last = path.shape[0] - 1
    if latest is None:
        latest = last
    if not isinstance(latest, (int, np.integer)) or not 0 <= latest <= last:
        raise InputError(f"latest must be None or an index in [0, {last}], got {latest!r}")

    t, points = path[:, 0], path[:, 1:1 + n_sp]
    c = cut_in_index(points, start, int(latest))
    kept = path[c:].copy()
    if np.linalg.norm(points[c] - start) <= _TINY:      # a is the cut-in point
        kept[:, 0] += t[0] - t[c]
        return kept
    n = _next_distinct(points, c)
    spline, chord, arc = _join(points, start, c, n)
    seg = slice(c, n + 1) if n is not None else slice(max(c - 1, 0), c + 1)
    dt_local = (t[seg][-1] - t[seg][0]) / max(len(t[seg]) - 1, 1)
    duration = arc / max(moving_speed(t, points), config.min_speed)
    n_new = max(int(np.ceil(duration / dt_local)), 1)
    u = np.arange(n_new) / n_new                         # O_c itself (u = 1) is the kept path's first
    new = np.empty((n_new, path.shape[1]))
    new[:, 0] = t[0] + duration * u
    new[:, 1:1 + n_sp] = spline(chord * u)
    new[:, 1 + n_sp:] = path[c, 1 + n_sp:]
    kept[:, 0] += t[0] + duration - t[c]
    return np.concatenate([new, kept])
