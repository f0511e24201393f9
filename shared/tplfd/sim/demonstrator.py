"""The scripted demonstrator: a task's waypoints -> a recorded path (t, x, y, z, g[, yaw]).

Section 3.2: the user saves waypoints and the path is interpolated between them. Each segment
between two waypoints is a minimum-jerk motion (at rest at both ends); a trace is followed along its
polyline with a minimum-jerk time law; the gripper changes state during a short dwell at its
waypoint. A human demonstration varies (start by a few cm, the motion between the parts by
1-3 cm, timing by about 5 %) but is precise where the tool works at the parts; the ideal path
(``rng=None``) is the same without any variation: what a perfect reproduction gives.

In a task with a gripper the path also carries the tool's yaw (column 5, :mod:`tplfd.sim.grip`):
from the start it turns, while approaching, to grip the next part across its short side (the
equivalent nearest the yaw it comes from: a cube on whichever face pair is nearer), keeps that
yaw while lifting, and turns while carrying so as to set the part down aligned with its target
(a hand has no orientation to align with: the part is handed over as held).
The yaw moves with each segment's minimum-jerk law. Its human variation (``yaw_noise`` at the
parts, ``start_spread / 0.1`` rad at the start) is drawn from a generator of its own, seeded by
the parts' poses, so that the positions are those of a position-only demonstrator.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError
from tplfd.sim.grip import grip_yaw, place_yaw
from tplfd.sim.objects import part
from tplfd.sim.tasks import Task


@dataclasses.dataclass(frozen=True)
class DemonstratorConfig:
    """How the scripted demonstrator moves and varies.

    Parameters
    ----------
    rate_hz : float
        Samples per second of the recorded path.
    speed : float
        m/s, mean tool speed of a segment (its duration is length / speed, at least
        ``min_segment_s``).
    min_segment_s : float
        s, the shortest segment.
    trace_speed : float
        m/s, mean speed along a trace (glue line, circle).
    dwell_s : float
        s, pause at a waypoint where the gripper changes state.
    start_spread : float
        m, the start point lies uniformly within this radius (horizontal) of its mean.
    transfer_bump : (float, float)
        m, range (lo, hi) of the sideways deviation of a motion between parts.
    approach_spread : float
        m, std of the horizontal offset of a free (approach) waypoint.
    timing_spread : float
        Relative spread of the demonstration's pace (uniform +-), in [0, 0.5).
    precise_noise : float
        m, std of the error at a precise waypoint.
    yaw_noise : float
        rad, std of the tool's yaw error at a precise waypoint.
    yaw : bool
        Record the tool's yaw (column 5) in a task with a gripper; False: the fixed orientation.

    Raises
    ------
    InputError
        Naming the field, if one is out of range.
    """

    rate_hz: float = 20.0
    speed: float = 0.10
    min_segment_s: float = 0.6
    trace_speed: float = 0.03
    dwell_s: float = 0.6
    start_spread: float = 0.03
    transfer_bump: tuple[float, float] = (0.01, 0.03)
    approach_spread: float = 0.004
    timing_spread: float = 0.05
    precise_noise: float = 0.0003
    yaw_noise: float = 0.003
    yaw: bool = True

    def __post_init__(self) -> None:
        positive = {"rate_hz": self.rate_hz, "speed": self.speed, "min_segment_s": self.min_segment_s,
                    "trace_speed": self.trace_speed}
        for name, value in positive.items():
            if not value > 0:
                raise InputError(f"DemonstratorConfig.{name} must be > 0, got {value}")
        spreads = {"dwell_s": self.dwell_s, "start_spread": self.start_spread,
                   "approach_spread": self.approach_spread, "precise_noise": self.precise_noise,
                   "yaw_noise": self.yaw_noise}
        for name, value in spreads.items():
            if value < 0:
                raise InputError(f"DemonstratorConfig.{name} must be >= 0, got {value}")
        lo, hi = self.transfer_bump
        if not 0 <= lo <= hi:
            raise InputError(f"DemonstratorConfig.transfer_bump must be 0 <= lo <= hi, got "
                             f"{self.transfer_bump}")
        if not 0 <= self.timing_spread < 0.5:
            raise InputError(f"DemonstratorConfig.timing_spread must be in [0, 0.5), got "
                             f"{self.timing_spread}")


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau in [0, 1] -> s in [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def _along(polyline: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at fractions s (N,) of the arc length of polyline (K, 3) -> (N, 3)."""
    lengths = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    target = s * arc[-1]
    return np.column_stack([np.interp(target, arc, polyline[:, k]) for k in range(3)])


@dataclasses.dataclass
class _Segment:
    """One motion: a polyline (K, 3) followed with a min-jerk law over ``duration`` seconds, the
    yaw turning from yaw[0] to yaw[1] with the same law."""

    polyline: np.ndarray
    duration: float
    bump: np.ndarray  # (3,) sideways deviation at mid-segment (zero for precise motions)
    yaw: tuple[float, float] = (0.0, 0.0)

    def sample(self, tau: np.ndarray) -> np.ndarray:
        """Positions and yaw at normalised times tau (N,) -> (N, 4)."""
        s = min_jerk(tau)
        xyz = _along(self.polyline, s) + np.sin(np.pi * s)[:, None] * self.bump
        return np.column_stack([xyz, self.yaw[0] + (self.yaw[1] - self.yaw[0]) * s])


def _bump(direction: np.ndarray, rng: np.random.Generator, size: tuple[float, float]) -> np.ndarray:
    """A random deviation (3,) of length in ``size``, perpendicular to ``direction``, never downwards."""
    d = direction / (np.linalg.norm(direction) + 1e-12)
    v = rng.normal(size=3)
    v -= d * (v @ d)
    v /= np.linalg.norm(v) + 1e-12
    v *= rng.uniform(*size)
    v[2] = abs(v[2])
    return v


def _knots(task: Task, poses: dict[str, np.ndarray], rng: np.random.Generator | None,
           config: DemonstratorConfig) -> list[tuple[np.ndarray, float, bool]]:
    """Waypoints in the base frame with the demonstrator's variation: [(points (K, 3), g, precise)]."""
    knots = []
    for index, waypoint in enumerate(task.waypoints):
        points = waypoint.world(poses)
        if rng is not None:
            if index == 0:  # the hand starts somewhere near the usual start
                radius = config.start_spread * np.sqrt(rng.uniform())
                angle = rng.uniform(0, 2 * np.pi)
                points = points + [radius * np.cos(angle), radius * np.sin(angle),
                                   rng.uniform(-0.3, 0.3) * config.start_spread]
            elif waypoint.precise:
                points = points + rng.normal(0.0, config.precise_noise, 3)
            else:
                points = points + [*rng.normal(0.0, config.approach_spread, 2), 0.0]
        knots.append((points, waypoint.g, waypoint.precise))
    return knots


def _yaw_rng(poses: dict[str, np.ndarray]) -> np.random.Generator:
    """The yaw's own generator, seeded by the poses (it leaves the positions' generator alone)."""
    values = np.concatenate([np.asarray(poses[name], dtype=float) for name in sorted(poses)])
    return np.random.default_rng(np.frombuffer(values.tobytes(), dtype=np.uint32))


def knot_yaws(task: Task, poses: dict[str, np.ndarray], rng: np.random.Generator | None = None,
              config: DemonstratorConfig = DemonstratorConfig()) -> list[float] | None:
    """The tool's yaw at each waypoint of ``task`` (module docstring), or None for a task without
    a gripper.  rng : the yaw's variation, or None for the ideal yaws."""
    gripper = [w.g for w in task.waypoints]
    if not any(gripper):
        return None
    closes = [i for i in range(1, len(gripper)) if gripper[i] > gripper[i - 1]]
    yaw = 0.0 if rng is None else rng.normal(0.0, config.start_spread / 0.1)
    held, offset, out = None, 0.0, []
    for i, waypoint in enumerate(task.waypoints):
        frame = waypoint.frame
        grips_next = next((task.waypoints[c].frame for c in closes if c >= i), None)
        if held is None and frame is not None and frame == grips_next:
            yaw = grip_yaw(part(task.kinds[frame]), poses[frame][2], yaw)
        elif held is not None and frame not in (None, held) and part(task.kinds[frame]).shape != "hand":
            yaw = place_yaw(part(task.kinds[held]), offset, poses[frame][2], yaw)   # (a hand: as held)
        noisy = yaw + (rng.normal(0.0, config.yaw_noise) if rng is not None and waypoint.precise else 0.0)
        if i in closes:
            held, offset = frame, noisy - poses[frame][2]
        elif i > 0 and gripper[i] < gripper[i - 1]:
            held = None
        out.append(noisy)
    return out


def demonstrate(task: Task, poses: dict[str, np.ndarray], rng: np.random.Generator | None = None,
                config: DemonstratorConfig = DemonstratorConfig()) -> np.ndarray:
    """Record the path of ``task`` for parts at ``poses``.

    Parameters
    ----------
    task : Task
        The task demonstrated.
    poses : dict of str to ndarray, shape (3,)
        The poses (x, y in m, theta in rad) of the task's parts.
    rng : numpy.random.Generator or None
        The human variation; None gives the ideal path.
    config : DemonstratorConfig
        How it moves and varies.

    Returns
    -------
    ndarray, shape (T, 5) or (T, 6)
        t (s, from 0, at ``config.rate_hz``), x, y, z (m), g, and the tool's yaw (rad) last for
        a task with a gripper.

    Raises
    ------
    InputError
        If ``poses`` lacks one of the task's parts.
    """
    missing = [p.name for p in task.parts if p.name not in poses]
    if missing:
        raise InputError(f"poses lack part(s) {missing} of task {task.name!r}")
    knots = _knots(task, poses, rng, config)
    yaws = knot_yaws(task, poses, None if rng is None else _yaw_rng(poses), config) if config.yaw else None
    knot_yaw = yaws if yaws is not None else [0.0] * len(knots)
    pace = 1.0 if rng is None else rng.uniform(1 - config.timing_spread, 1 + config.timing_spread)

    def jitter() -> float:
        return pace * (1.0 if rng is None else rng.uniform(0.97, 1.03))

    segments: list[tuple[float, _Segment]] = []  # (start time, motion)
    switches: list[tuple[float, float]] = []  # (time, gripper state from then on)
    t, g, point = 0.0, knots[0][1], knots[0][0][-1]
    for k, ((points, g_next, precise), (_, _, precise_before)) in enumerate(zip(knots[1:], knots[:-1])):
        turn, hold = (knot_yaw[k], knot_yaw[k + 1]), (knot_yaw[k + 1], knot_yaw[k + 1])
        transfer = rng is not None and not precise and not precise_before
        bump = _bump(points[0] - point, rng, config.transfer_bump) if transfer else np.zeros(3)
        duration = max(config.min_segment_s, float(np.linalg.norm(points[0] - point)) / config.speed)
        motions = [_Segment(np.vstack([point, points[0]]), duration * jitter(), bump, turn)]
        if len(points) > 1:  # a trace, followed at its own pace once reached
            length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
            motions.append(_Segment(points, max(config.min_segment_s, length / config.trace_speed)
                                    * jitter(), np.zeros(3), hold))
        if g_next != g:  # the gripper closes or opens at rest, halfway through a dwell
            rest = config.dwell_s * jitter()
            motions.append(_Segment(np.vstack([points[-1], points[-1]]), rest, np.zeros(3), hold))
            switches.append((t + sum(m.duration for m in motions) - 0.5 * rest, g_next))
            g = g_next
        for motion in motions:
            segments.append((t, motion))
            t += motion.duration
        point = points[-1]
    path = _sample(segments, switches, t, knots[0][1], config.rate_hz)
    return path if yaws is not None else path[:, :5]


def _sample(segments, switches, total: float, g0: float, rate_hz: float) -> np.ndarray:
    """Sample the timeline at ``rate_hz`` -> (T, 6) t, x, y, z, g, yaw; the last sample is at ``total``.

    segments : [(start time, _Segment)] in order; switches : [(time, gripper state from then on)]
    """
    times = np.arange(0.0, total, 1.0 / rate_hz)
    if total - times[-1] > 0.25 / rate_hz:
        times = np.append(times, total)
    else:
        times[-1] = total
    starts = np.array([t0 for t0, _ in segments])
    which = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(segments) - 1)
    xyz_yaw = np.empty((len(times), 4))
    for k, (t0, segment) in enumerate(segments):
        mask = which == k
        xyz_yaw[mask] = segment.sample((times[mask] - t0) / segment.duration)
    g = np.full(len(times), g0, dtype=float)
    for t_switch, state in switches:
        g[times >= t_switch] = state
    return np.column_stack([times, xyz_yaw[:, :3], g, xyz_yaw[:, 3]])
