"""From a Cartesian path (t, x, y, z, g[, yaw]) to a jerk-limited UR5 trajectory at the control rate.

    path --IK--> joint knots --split at gripper events--> segments
    segment --cubic spline q(s) through the fewest knots, refined to the tolerance--> joint path
    joint path --TOPP-RA s*(t), averaged over a window, checked at every sample--> s(t)
    --> q(t) = q(s(t))

The robot comes to rest at every gripper event and stands still for the gripper's actuation time
while the gripper acts. The path's own time column only orders the points: the timing is the
fastest the limits allow along the path, not the demonstration's.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from tplfd.errors import InputError, TrajectoryError
from tplfd.motion.config import LimitsConfig, MotionConfig
from tplfd.motion.joint_path import JointPath, build_joint_path, knot_rows
from tplfd.motion.kinematics import UR5Kinematics, as_configuration
from tplfd.motion.lower_bound import segment_lower_bound
from tplfd.motion.path_timing import CHECK_STEP, JointLimits, SmoothedProfile, time_path

PATH_COLUMNS = ("t", "x", "y", "z", "g")
START_TOLERANCE_Q = 1e-3  # rad: how far q_start may be from the IK solution at the path start


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A joint trajectory sampled at the control rate.

    Parameters
    ----------
    t : ndarray, shape (N,)
        s from 0 in steps of 1 / rate.
    q, qd, qdd, jerk : ndarray, shape (N, 6)
        Joint positions (rad) and their derivatives (rad/s, rad/s^2, rad/s^3).
    tool : ndarray, shape (N, 3)
        The tool point by forward kinematics, m.
    g : ndarray, shape (N,)
        The gripper command (0 open, 1 closed).
    limits : LimitsConfig
        The joint limits the trajectory was planned within.
    duration : float
        s, the exact duration (the last sample is at rest at or after it).
    lower_bound : float
        s, a lower bound on the duration of any trajectory within the limits.
    max_deviation : float
        m, the largest distance of a sampled tool point from the path.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    jerk: np.ndarray
    tool: np.ndarray
    g: np.ndarray
    limits: LimitsConfig
    duration: float
    lower_bound: float
    max_deviation: float

    @property
    def rate(self) -> float:
        """Samples per second."""
        return 1.0 / float(self.t[1] - self.t[0]) if len(self.t) > 1 else math.inf


def as_path(path) -> np.ndarray:
    """``path`` as a finite float array (T, 5), columns t, x, y, z, g, or (T, 6) with the tool's
    yaw last (rad, continuous), with increasing t."""
    array = np.asarray(path, dtype=float)
    if array.ndim != 2 or array.shape[1] not in (5, 6) or len(array) < 2:
        raise InputError(f"a path must have shape (T, 5) or (T, 6) with T >= 2 (columns t, x, y, "
                         f"z, g[, yaw]), got {array.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
    if len(bad):
        raise InputError(f"path row {bad[0]} is not finite: {array[bad[0]].tolist()}")
    steps = np.flatnonzero(np.diff(array[:, 0]) <= 0)
    if len(steps):
        raise InputError(f"path row {steps[0] + 1}: time {array[steps[0] + 1, 0]} does not "
                         f"increase after {array[steps[0], 0]}")
    return array


def _segment_bounds(closed: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) rows of the pieces between gripper events; an event at row i (the first row
    with the new gripper value) ends one piece at i and starts the next there."""
    events = np.flatnonzero(np.diff(closed.astype(int))) + 1
    edges = [0, *events.tolist(), len(closed) - 1]
    return list(zip(edges[:-1], edges[1:]))


def timing_grid(joint_path: JointPath, spacing: float) -> np.ndarray:
    """TOPP-RA's grid (N + 1,): the knots of ``joint_path``, long intervals cut into pieces of at
    most ``spacing`` m, and at least two intervals (a profile from rest to rest needs a middle)."""
    counts = np.maximum(np.ceil(np.diff(joint_path.s) / spacing).astype(int),
                        2 if len(joint_path.s) == 2 else 1)
    inner = [np.linspace(a, b, n, endpoint=False)
             for a, b, n in zip(joint_path.s[:-1], joint_path.s[1:], counts)]
    return np.concatenate(inner + [joint_path.s[-1:]])


def _time_piece(joint_path: JointPath, config: MotionConfig) -> SmoothedProfile:
    """The jerk-limited profile of s along ``joint_path``, rest to rest, within the limits."""
    if joint_path.length == 0:
        return SmoothedProfile.at_rest()
    limits = config.limits.arrays()
    return time_path(joint_path, timing_grid(joint_path, config.timing_grid_spacing),
                     JointLimits(limits["velocity"], limits["acceleration"], limits["jerk"],
                                 config.limits.tool_speed))


def plan_trajectory(path, config: MotionConfig | None = None, q_start=None,
                    kinematics: UR5Kinematics | None = None) -> Trajectory:
    """The jerk-limited trajectory that follows ``path`` with the tool pointing down, turned by
    the path's yaw about the vertical if it has one.

    Parameters
    ----------
    path : array_like, shape (T, 5) or (T, 6)
        Columns t (s, increasing), x, y, z (base frame, m), g (>= 0.5 means closed), and the
        tool's yaw (rad) last if there are 6.
    config : MotionConfig or None
        The limits, tool, rate, tolerance and gripper time; None: ``MotionConfig()``.
    q_start : array_like, shape (6,), or None
        The robot's configuration, rad; it must put the tool at the path's first point (cut the
        path in from the robot first). None: the IK from ``HOME_Q``.
    kinematics : UR5Kinematics or None
        Reused if given (of the same config); built otherwise.

    Returns
    -------
    Trajectory
        Sampled at ``config.rate``.

    Raises
    ------
    UnreachableError
        Naming the path row and the reason.
    InputError
        For a bad path or start.
    TrajectoryError
        If the path cannot be timed within the limits and the tolerance.
    """
    config = config or MotionConfig()
    kinematics = kinematics or UR5Kinematics.from_config(config)
    pieces, gripper_values = joint_pieces(path, config, kinematics, q_start)
    profiles = [_time_piece(piece, config) for piece in pieces]
    return _sample(kinematics, pieces, profiles, gripper_values, config)


def joint_pieces(path, config: MotionConfig, kinematics: UR5Kinematics, q_start=None
                 ) -> tuple[list[JointPath], list[float]]:
    """The joint paths between the gripper events of ``path`` (T, 5) or (T, 6), and the gripper value
    (0 or 1) during each; see :func:`plan_trajectory` for ``q_start`` and the errors."""
    path = as_path(path)
    points, closed = path[:, 1:4], path[:, 4] >= 0.5
    yaw = path[:, 5] if path.shape[1] == 6 else np.zeros(len(path))
    seed = None if q_start is None else as_configuration(q_start, "q_start")
    bounds = _segment_bounds(closed)
    # IK at the knots only; the rows between are checked on the joint path below.
    keeps = [a + knot_rows(points[a:b + 1], yaw[a:b + 1], config.path_tolerance)
             for a, b in bounds]
    knots = np.unique(np.concatenate(keeps))
    Q = kinematics.ik_path(points, seed, yaw, rows=knots)
    if q_start is not None:
        _check_start(kinematics, q_start, points[0], Q[0], config.path_tolerance)
        Q[0] = q_start
    pieces = []
    for (a, b), keep in zip(bounds, keeps):
        rows = np.arange(a, b + 1)
        piece = build_joint_path(kinematics, points[rows], Q[np.searchsorted(knots, keep)],
                                 keep - a, rows, config.path_tolerance, yaw[rows])
        kinematics.check_configurations(points[rows], piece.configurations(piece.path_s), rows)
        pieces.append(piece)
    return pieces, [float(closed[a]) for a, _ in bounds]


def _check_start(kinematics: UR5Kinematics, q_start, point: np.ndarray, q_first: np.ndarray,
                 tolerance: float) -> None:
    tool, _ = kinematics.fk(q_start)
    gap = float(np.linalg.norm(tool - point))
    if gap > tolerance:
        raise InputError(f"the path starts {gap * 1e3:.1f} mm from the robot's tool point "
                         f"{tool.round(4).tolist()}: cut the path in from the robot first")
    turn = float(np.abs(q_first - q_start).max())
    if turn > START_TOLERANCE_Q:
        raise InputError(f"q_start holds the tool in another orientation or branch than the "
                         f"planner's (a joint differs by {turn:.3f} rad): home the robot first")


def _sample(kinematics: UR5Kinematics, pieces: list[JointPath], profiles: list[SmoothedProfile],
            gripper_values: list[float], config: MotionConfig) -> Trajectory:
    """Sample the pieces, each followed by a gripper dwell except the last, at the control rate."""
    # Each piece starts on a whole CHECK_STEP, so the samples are among those its timing was
    # checked at.
    starts = [0.0]
    for profile in profiles[:-1]:
        steps = math.ceil((starts[-1] + profile.duration + config.gripper_time) / CHECK_STEP - 1e-6)
        starts.append(steps * CHECK_STEP)
    duration = float(starts[-1] + profiles[-1].duration)
    t = np.arange(int(math.ceil(duration * config.rate - 1e-9)) + 1) / config.rate
    derivatives = np.zeros((4, len(t), 6))
    g = np.empty(len(t))
    sampled = []
    for k, (piece, profile, start) in enumerate(zip(pieces, profiles, starts)):
        stop = start + profile.duration
        last = k + 1 == len(pieces)
        motion = (t >= start) & (t < stop)
        dwell = (t >= stop) & (t < (math.inf if last else starts[k + 1]))
        here = motion | dwell
        s, sd, sdd, sddd = profile.sample(t[here] - start)[:, :, None]
        q, q1, q2, q3 = piece.derivatives(s[:, 0])
        derivatives[:, here] = [q, q1 * sd,                                   # qd = q' sd
                                q2 * sd**2 + q1 * sdd,                        # qdd
                                q3 * sd**3 + 3 * q2 * sd * sdd + q1 * sddd]   # qddd
        g[motion] = gripper_values[k]
        g[dwell] = gripper_values[k if last else k + 1]
        sampled.append((here, piece, s[:, 0]))
    tool = kinematics.fk_path(derivatives[0])
    deviation = max(float(np.linalg.norm(tool[here] - piece.polyline(s), axis=1).max(initial=0.0))
                    for here, piece, s in sampled)
    if deviation > config.path_tolerance:
        raise TrajectoryError(f"the trajectory strays {deviation * 1e3:.2f} mm from the path "
                              f"(tolerance {config.path_tolerance * 1e3:.1f} mm)")
    lower = sum(segment_lower_bound(piece.q, piece.length, config) for piece in pieces)
    return Trajectory(t, *derivatives, tool, g, config.limits, duration,
                      float(lower + config.gripper_time * (len(pieces) - 1)), deviation)
