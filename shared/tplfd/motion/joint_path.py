"""A joint-space path q(s) through the IK solutions of a Cartesian path, within a tolerance.

s is the arc length of the polyline through the path points in (x, y, z, ROTATION_LENGTH x yaw),
so the tool point at q(s) should be the polyline's point at s, and a turn of the wrist on the spot
(the tool's yaw, issue 11) is a stretch of path that the timing sees like a motion. The knots are
the fewest path points whose chords pass within half the tolerance of every path point
(Douglas-Peucker, in the same coordinates): a path sampled densely,
or with a little noise, gives a smooth joint path (small q''', which the jerk limit multiplies by
the speed cubed) instead of a spline that wiggles through every sample. The spline q(s) is cubic
(continuous q''); where the tool point between two knots strays more than half the tolerance from
the polyline, the interval is split at its Cartesian midpoint (solved by IK) until it does not.
Only the knots are solved by IK (:func:`knot_rows` chooses them before any IK); the tool at q(s)
between them is what the deviation check measures.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.interpolate import PPoly

from tplfd.errors import TrajectoryError, UnreachableError
from tplfd.motion.cubic import derivatives, not_a_knot_spline
from tplfd.motion.kinematics import UR5Kinematics

KNOT_DEVIATION_SHARE = 0.5    # every path point within this share of the tolerance of a chord
COINCIDENT = 1e-9             # m; an end point this close to the start makes a standing piece
CHECKS_PER_INTERVAL = 8       # samples per knot interval when measuring the deviation
MAX_REFINEMENTS = 8
ROTATION_LENGTH = 0.1         # m of path parameter per rad of yaw


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length of a polyline ``points`` (n, 3) -> s (n,), s[0] = 0."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def simplified_rows(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of the ``points`` (n, d) kept as knots: the first, the last and the fewest others
    such that every point lies within ``tolerance`` of the chord between the kept points around
    it (Douglas-Peucker). Only the first is kept if all points coincide (a standing path).
    """
    last = len(points) - 1
    if np.abs(points - points[0]).max() <= COINCIDENT:
        return np.zeros(1, dtype=int)
    keep, stack = {0, last}, [(0, last)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        inner, chord = points[a + 1:b] - points[a], points[b] - points[a]
        length = np.linalg.norm(chord)
        along = inner @ (chord / length) if length > COINCIDENT else np.zeros(len(inner))
        distance = np.linalg.norm(inner - along[:, None] * (chord / max(length, COINCIDENT)), axis=1)
        k = a + 1 + int(np.argmax(distance))
        if distance[k - a - 1] > tolerance:
            keep.add(k)
            stack += [(a, k), (k, b)]
    return np.asarray(sorted(keep))


@dataclasses.dataclass(frozen=True)
class JointPath:
    """q(s) over s in [0, length]: a cubic spline through the knots (s_k, q_k).

    s : array, shape (n,), knots (arc length of the tool path, m, with ROTATION_LENGTH x yaw).
    q : array, shape (n, 6), the IK solutions at the knots.
    path_s : array, shape (m,), arc length at every point of the tool path (knots among them).
    path_points : array, shape (m, 3), the tool path's points: the polyline to stay near.
    path_yaw : array, shape (m,), the tool's yaw at those points (rad; zeros for a position-only path).
    """

    s: np.ndarray
    q: np.ndarray
    path_s: np.ndarray
    path_points: np.ndarray
    path_yaw: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @functools.cached_property
    def spline(self) -> PPoly:
        """The not-a-knot cubic spline through the knots (SciPy's CubicSpline's, tplfd.motion.cubic)."""
        return not_a_knot_spline(self.s, self.q)

    def derivatives(self, s, orders=range(4)) -> np.ndarray:
        """The derivatives of q of ``orders`` (0: q, .., 3: q''') at ``s`` : array, shape (N,)
        -> shape (len(orders), N, 6); q, q', q'', q''' by default.

        A path of one knot stands still there.
        """
        if len(self.s) == 1:
            return np.stack([np.broadcast_to(self.q[0], (len(s), 6)) if nu == 0
                             else np.zeros((len(s), 6)) for nu in orders])
        return derivatives(self.spline, s, tuple(orders))

    def configurations(self, s) -> np.ndarray:
        """q at ``s`` : array, shape (N,) -> shape (N, 6)."""
        if len(self.s) == 1:
            return np.repeat(self.q[:1], len(s), axis=0)
        return self.spline(s)

    def dense_s(self) -> np.ndarray:
        """CHECKS_PER_INTERVAL samples per knot interval, knots included, shape (M,)."""
        fractions = np.linspace(0, 1, CHECKS_PER_INTERVAL + 1)[:-1]
        inner = self.s[:-1, None] + np.diff(self.s)[:, None] * fractions
        return np.concatenate([inner.ravel(), self.s[-1:]])

    def polyline(self, s) -> np.ndarray:
        """The Cartesian path at arc length ``s`` (N,) -> points (N, 3)."""
        return np.stack([np.interp(s, self.path_s, self.path_points[:, d]) for d in range(3)],
                        axis=1)

    def yaw_at(self, s) -> np.ndarray:
        """The tool's yaw along the polyline at ``s`` (N,) -> (N,), rad."""
        return np.interp(s, self.path_s, self.path_yaw)


def deviation(kinematics: UR5Kinematics, path: JointPath, s: np.ndarray) -> np.ndarray:
    """Distance (N,) of the tool point at q(s) from the path's polyline point at s, m.

    It bounds from above the distance from the polyline itself.
    """
    return np.linalg.norm(kinematics.fk_path(path.configurations(s)) - path.polyline(s), axis=1)


def _split(kinematics: UR5Kinematics, path: JointPath, rows: np.ndarray,
           intervals: np.ndarray) -> tuple[JointPath, np.ndarray]:
    """``path`` with a knot inserted at the Cartesian midpoint of each of ``intervals``."""
    middle = (path.s[intervals] + path.s[intervals + 1]) / 2
    new_points, new_yaw = path.polyline(middle), path.yaw_at(middle)
    # The branch nearest q(s) at the midpoint, which puts the tool within millimetres of the
    # point (the split is for a few mm at most), all in closed form at once where it passes the
    # IK's checks; by the IK (which says why not) where it does not.
    seeds = path.configurations(middle)
    new_q = kinematics.closed_form(new_points, new_yaw, seeds)
    for i in np.flatnonzero(np.isnan(new_q[:, 0])):
        point, yaw, k = new_points[i], new_yaw[i], intervals[i]
        try:
            new_q[i] = kinematics.ik(point, seeds[i], yaw)
        except UnreachableError as error:
            raise UnreachableError(f"between path rows {rows[k]} and {rows[k + 1]}: "
                                   f"{error}") from None
    order = np.argsort(np.concatenate([path.s, middle]), kind="stable")
    refined = JointPath(np.concatenate([path.s, middle])[order], np.vstack([path.q, new_q])[order],
                        path.path_s, path.path_points, path.path_yaw)
    return refined, np.concatenate([rows, rows[intervals]])[order]


def path_poses(points: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """The coordinates s is the arc length in: (x, y, z, ROTATION_LENGTH x yaw), shape (n, 4)."""
    return np.column_stack([points, ROTATION_LENGTH * np.asarray(yaw, dtype=float)])


def knot_rows(points: np.ndarray, yaw: np.ndarray, tolerance: float) -> np.ndarray:
    """The rows (k,) of ``points`` (n, 3) with ``yaw`` (n,) that a joint path within
    ``tolerance`` starts from: the Douglas-Peucker selection at KNOT_DEVIATION_SHARE of it."""
    return simplified_rows(path_poses(points, yaw), KNOT_DEVIATION_SHARE * tolerance)


def build_joint_path(kinematics: UR5Kinematics, points: np.ndarray, q: np.ndarray,
                     keep: np.ndarray, rows: np.ndarray, tolerance: float,
                     yaw: np.ndarray | None = None) -> JointPath:
    """The joint path through ``points`` (n, 3) with IK solutions ``q`` (k, 6) at the knots
    ``points[keep]`` (``keep`` (k,) from :func:`knot_rows`), refined until the tool stays within
    ``tolerance / 2`` of the polyline.

    rows : array, shape (n,), the path rows of the points, to name them in errors.
    yaw : array, shape (n,), the tool's yaw at the points (rad), or None (0: position only).

    Raises UnreachableError (from the IK of an inserted point) or TrajectoryError if refining
    does not converge.
    """
    yaw = np.zeros(len(points)) if yaw is None else np.asarray(yaw, dtype=float)
    arc = arc_length(path_poses(points, yaw))
    path, rows = JointPath(arc[keep], q, arc, points, yaw), rows[keep]
    if len(keep) == 1:
        return path
    for refinement in range(MAX_REFINEMENTS + 1):
        checks = path.dense_s()
        error = deviation(kinematics, path, checks)
        interval = np.clip(np.searchsorted(path.s, checks, side="right") - 1, 0, len(path.s) - 2)
        bad = np.unique(interval[error > tolerance / 2])
        if len(bad) == 0:
            return path
        if refinement < MAX_REFINEMENTS:
            path, rows = _split(kinematics, path, rows, bad)
    raise TrajectoryError(f"the joint path strays {error.max() * 1e3:.2f} mm from the tool path "
                          f"after {MAX_REFINEMENTS} refinements "
                          f"(tolerance {tolerance * 1e3:.1f} mm)")
