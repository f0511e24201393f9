"""A joint-space path q(s) through the IK solutions of a Cartesian path, within a tolerance.

Path points closer than a quarter of the tolerance to the previous knot are merged into it.
s is the arc length of the polyline through the path points in (x, y, z, ROTATION_LENGTH x yaw),
so the tool point at q(s) should be the polyline's point at s, and a turn of the wrist on the spot
(the tool's yaw, issue 11) is a stretch of path that the timing sees like a motion. The spline q(s) is cubic (continuous q''); where the
tool point between two knots strays more than half the tolerance from the polyline, the interval
is split at its Cartesian midpoint (solved by IK) until it does not.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.interpolate import CubicSpline

from tplfd.errors import TrajectoryError, UnreachableError
from tplfd.motion.kinematics import UR5Kinematics

KNOT_SPACING_SHARE = 0.25     # points closer than this share of the tolerance are merged
COINCIDENT = 1e-9             # m; an end point this close to the start makes a standing piece
CHECKS_PER_INTERVAL = 8       # samples per knot interval when measuring the deviation
MAX_REFINEMENTS = 8
ROTATION_LENGTH = 0.1         # m of path parameter per rad of yaw


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length of a polyline ``points`` (n, 3) -> s (n,), s[0] = 0."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def spaced_rows(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of the ``points`` (n, 3) kept as knots: the first, every point at least
    ``spacing`` from the previous kept one, and the last, which replaces the kept points closer
    than ``spacing`` before it (unless it coincides with the first: the path stands still).

    Knots closer than the IK's precision allows would turn its round-off into huge spline
    derivatives; a dropped point lies within ``spacing`` of a kept one.
    """
    keep = [0]
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - points[keep[-1]]) >= spacing:
            keep.append(i)
    last = len(points) - 1
    if keep[-1] != last:
        while len(keep) > 1 and np.linalg.norm(points[last] - points[keep[-1]]) < spacing:
            keep.pop()
        if np.linalg.norm(points[last] - points[keep[-1]]) > COINCIDENT:
            keep.append(last)
    return np.asarray(keep)


@dataclasses.dataclass(frozen=True)
class JointPath:
    """q(s) over s in [0, length]: a cubic spline through the knots (s_k, q_k).

    s : array, shape (n,), knots (arc length of the tool path, m, with ROTATION_LENGTH x yaw).
    q : array, shape (n, 6), the IK solutions at the knots.
    points : array, shape (n, 3), the tool points of the knots.
    yaw : array, shape (n,), the tool's yaw at the knots (rad; zeros for a position-only path).
    """

    s: np.ndarray
    q: np.ndarray
    points: np.ndarray
    yaw: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @functools.cached_property
    def spline(self) -> CubicSpline:
        return CubicSpline(self.s, self.q, axis=0)

    def derivatives(self, s) -> np.ndarray:
        """q, q', q'', q''' at ``s`` : array, shape (N,) -> shape (4, N, 6).

        A path of one knot stands still there.
        """
        if len(self.s) == 1:
            return np.stack([np.broadcast_to(self.q[0], (len(s), 6))]
                            + [np.zeros((len(s), 6))] * 3)
        spline = self.spline
        return np.stack([spline(s, nu) for nu in range(4)])

    def interval_bounds(self) -> np.ndarray:
        """Per knot interval the maxima of |q'|, |q''|, |q'''| per joint, shape (n - 1, 3, 6).

        q''' is constant and q'' linear on an interval (exact from the knots); |q'| is taken on
        CHECKS_PER_INTERVAL + 1 points, with a 1 % margin for the quadratic's peak between them.
        """
        spline = self.spline
        fractions = np.linspace(0, 1, CHECKS_PER_INTERVAL + 1)
        grid = self.s[:-1, None] + np.diff(self.s)[:, None] * fractions     # (n - 1, C + 1)
        first = np.abs(spline(grid, 1)).max(axis=1) * 1.01
        ends = np.abs(spline(self.s, 2))
        second = np.maximum(ends[:-1], ends[1:])
        third = np.abs(6 * spline.c[0])
        return np.stack([first, second, third], axis=1)

    def stretches(self, length: float, interval_speeds: np.ndarray, spread: float) -> np.ndarray:
        """Knot indices (m + 1,) that cut the path into stretches, first and last knot included.

        A stretch ends once it is ``length`` m long, or before the knot interval that would make
        the largest of its intervals' speed limits more than ``spread`` times the smallest: a
        sharp bend (a slow interval) gets a stretch of its own instead of slowing a whole
        ``length`` of path. interval_speeds : array, shape (n - 1,), each knot interval's limit.
        """
        edges, low, high = [0], interval_speeds[0], interval_speeds[0]
        for k in range(1, len(self.s) - 1):
            low, high = min(low, interval_speeds[k]), max(high, interval_speeds[k])
            if self.s[k] - self.s[edges[-1]] >= length or high > spread * low:
                edges.append(k)
                low = high = interval_speeds[k]
        edges.append(len(self.s) - 1)
        return np.asarray(edges)

    def dense_s(self) -> np.ndarray:
        """CHECKS_PER_INTERVAL samples per knot interval, knots included, shape (M,)."""
        fractions = np.linspace(0, 1, CHECKS_PER_INTERVAL + 1)[:-1]
        inner = self.s[:-1, None] + np.diff(self.s)[:, None] * fractions
        return np.concatenate([inner.ravel(), self.s[-1:]])

    def polyline(self, s) -> np.ndarray:
        """The Cartesian path at arc length ``s`` (N,) -> points (N, 3)."""
        return np.stack([np.interp(s, self.s, self.points[:, d]) for d in range(3)], axis=1)

    def yaw_at(self, s) -> np.ndarray:
        """The tool's yaw along the polyline at ``s`` (N,) -> (N,), rad."""
        return np.interp(s, self.s, self.yaw)


def deviation(kinematics: UR5Kinematics, path: JointPath, s: np.ndarray) -> np.ndarray:
    """Distance (N,) of the tool point at q(s) from the path's polyline point at s, m.

    It bounds from above the distance from the polyline itself.
    """
    return np.linalg.norm(kinematics.fk_path(path.spline(s)) - path.polyline(s), axis=1)


def _split(kinematics: UR5Kinematics, path: JointPath, rows: np.ndarray,
           intervals: np.ndarray) -> tuple[JointPath, np.ndarray]:
    """``path`` with a knot inserted at the Cartesian midpoint of each of ``intervals``."""
    middle = (path.s[intervals] + path.s[intervals + 1]) / 2
    new_points, new_yaw = path.polyline(middle), path.yaw_at(middle)
    new_q = np.empty((len(intervals), 6))
    for i, (point, yaw, k) in enumerate(zip(new_points, new_yaw, intervals)):
        try:
            new_q[i] = kinematics.ik(point, path.q[k], yaw)
        except UnreachableError as error:
            raise UnreachableError(f"between path rows {rows[k]} and {rows[k + 1]}: "
                                   f"{error}") from None
    order = np.argsort(np.concatenate([path.s, middle]), kind="stable")
    refined = JointPath(np.concatenate([path.s, middle])[order], np.vstack([path.q, new_q])[order],
                        np.vstack([path.points, new_points])[order],
                        np.concatenate([path.yaw, new_yaw])[order])
    return refined, np.concatenate([rows, rows[intervals]])[order]


def build_joint_path(kinematics: UR5Kinematics, points: np.ndarray, q: np.ndarray,
                     rows: np.ndarray, tolerance: float, yaw: np.ndarray | None = None) -> JointPath:
    """The joint path through ``points`` (n, 3) with IK solutions ``q`` (n, 6), refined until the
    tool stays within ``tolerance / 2`` of the polyline.

    rows : array, shape (n,), the path rows of the points, to name them in errors.
    yaw : array, shape (n,), the tool's yaw at the points (rad), or None (0: position only).

    Raises UnreachableError (from the IK of an inserted point) or TrajectoryError if refining
    does not converge.
    """
    yaw = np.zeros(len(points)) if yaw is None else np.asarray(yaw, dtype=float)
    poses = np.column_stack([points, ROTATION_LENGTH * yaw])
    keep = spaced_rows(poses, KNOT_SPACING_SHARE * tolerance)
    path = JointPath(arc_length(poses[keep]), q[keep], points[keep], yaw[keep])
    rows = rows[keep]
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
