"""Time parametrisation of a joint-space path q(s) by chained 1-DoF Ruckig profiles on s.

The joint trajectory is q(t) = q(s(t)), so by the chain rule

    qd   = q'(s) sd
    qdd  = q''(s) sd^2 + q'(s) sdd
    qddd = q'''(s) sd^3 + 3 q''(s) sd sdd + q'(s) sddd

With bounds |q'| <= a1, |q''| <= a2, |q'''| <= a3 over a stretch of the path (per joint), limits
V, A, J on |sd|, |sdd|, |sddd| keep every joint within its velocity, acceleration and jerk limits
when

    a1 V <= vmax,   a2 V^2 + a1 A <= amax,   a3 V^3 + 3 a2 V A + a1 J <= jmax.

The path is cut into stretches, each with its own V, A, J (``parameter_limits``). The stretches
are joined at rest acceleration (sdd = 0) with pass-through speeds chosen by a backward and a
forward pass so that every speed change fits in its stretch (``junction_speeds``); Ruckig then
times each stretch state-to-state, time-optimally (``stretch_profile``). No intermediate
waypoints are ever given to Ruckig: its community edition would call its cloud service for them.
The tool stays exactly on the path q(s) at any speed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import ruckig

from tplfd.errors import TrajectoryError
from tplfd.motion.ruckig_call import calculate

# Shares of the acceleration and jerk budgets left to the path curvature terms.
CURVATURE_SHARE_ACCELERATION = 0.5
CURVATURE_SHARE_JERK = 1.0 / 3.0
# Margins that keep Ruckig's answer inside the feasible set despite rounding.
SPEED_MARGIN = 0.999
DISTANCE_MARGIN = 0.995


@dataclasses.dataclass(frozen=True)
class JerkProfile:
    """A 1-DoF motion in phases of constant jerk (Ruckig's profile, or several chained).

    phase_start : array, shape (n,), start time of each phase, s; ``duration`` ends the last.
    p, v, a : array, shape (n,), position, velocity, acceleration at the start of each phase.
    j : array, shape (n,), the constant jerk of each phase.
    """

    duration: float
    phase_start: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray

    def sample(self, t) -> np.ndarray:
        """Position and its first three derivatives at ``t`` : array, shape (N,) -> (4, N).

        Times are clipped to [0, duration]; the jerk is 0 from ``duration`` on.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.phase_start, t, side="right") - 1, 0,
                    len(self.phase_start) - 1)
        tau = t - self.phase_start[k]
        p, v, a, j = self.p[k], self.v[k], self.a[k], self.j[k]
        return np.stack([p + tau * (v + tau * (a / 2 + tau * j / 6)),
                         v + tau * (a + tau * j / 2),
                         a + tau * j,
                         np.where(t < self.duration, j, 0.0)])

    @classmethod
    def at_rest(cls, position: float = 0.0) -> "JerkProfile":
        """Standing still at ``position``, duration 0."""
        zero = np.zeros(1)
        return cls(0.0, zero, zero + position, zero, zero, zero)

    @classmethod
    def chain(cls, profiles: list["JerkProfile"], offsets: np.ndarray) -> "JerkProfile":
        """``profiles`` one after the other, the k-th shifted in position by ``offsets[k]``."""
        starts = np.cumsum([0.0] + [p.duration for p in profiles[:-1]])
        return cls(float(sum(p.duration for p in profiles)),
                   np.concatenate([p.phase_start + t0 for p, t0 in zip(profiles, starts)]),
                   np.concatenate([p.p + s0 for p, s0 in zip(profiles, offsets)]),
                   *(np.concatenate([getattr(p, name) for p in profiles])
                     for name in ("v", "a", "j")))


def stretch_profile(length: float, v_start: float, v_end: float, V: float, A: float, J: float
                    ) -> JerkProfile:
    """The time-optimal profile of s from (0, v_start, 0) to (length, v_end, 0) with |sd| <= V,
    |sdd| <= A, |sddd| <= J (one Ruckig state-to-state call)."""
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity = [0.0], [float(v_start)]
    inp.target_position, inp.target_velocity = [float(length)], [float(v_end)]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [float(V)], [float(A)], [float(J)]
    inp.min_velocity = [0.0]  # never backwards along the path
    try:
        trajectory = calculate(inp)
    except TrajectoryError as error:
        raise TrajectoryError(f"cannot time a stretch of {length:.5f} from speed {v_start:.4g} "
                              f"to {v_end:.4g} with V={V:.4g}, A={A:.4g}, J={J:.4g}: "
                              f"{error}") from None
    profile = trajectory.profiles[0][0]
    if profile.brake.duration > 0:
        raise TrajectoryError(f"a stretch of {length:.5f} starts above its speed limit "
                              f"({v_start:.4g} > {V:.4g})")
    durations = np.asarray(profile.t, dtype=float)
    return JerkProfile(float(trajectory.duration),
                       np.concatenate([[0.0], np.cumsum(durations)[:-1]]),
                       np.asarray(profile.p[:7]), np.asarray(profile.v[:7]),
                       np.asarray(profile.a[:7]), np.asarray(profile.j, dtype=float))


def _ratio(numerator: np.ndarray, denominator: np.ndarray) -> np.ndarray:
    """min over the last axis (joints) of numerator / denominator; joints with denominator 0
    do not constrain."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(denominator > 0, numerator / denominator, np.inf).min(axis=-1)


def parameter_limits(bounds: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                     jerk: np.ndarray, max_speed: float) -> np.ndarray:
    """Limits V, A, J on the path parameter that keep every joint within its limits.

    bounds : array, shape (m, 3, 6), per stretch the maxima of |q'|, |q''|, |q'''| per joint.
    velocity, acceleration, jerk : array, shape (6,), the joint limits.
    max_speed : a cap on V (the tool speed, when s is the arc length of the tool path).

    Returns an array of shape (m, 3): V, A, J per stretch.
    """
    a1, a2, a3 = bounds[:, 0], bounds[:, 1], bounds[:, 2]
    V = np.minimum.reduce([np.full(len(bounds), float(max_speed)), _ratio(velocity, a1),
                           _ratio(CURVATURE_SHARE_ACCELERATION * acceleration, a2) ** 0.5,
                           _ratio(CURVATURE_SHARE_JERK * jerk, a3) ** (1 / 3)])
    Vc = V[:, None]
    A = np.minimum(_ratio(acceleration - a2 * Vc**2, a1),
                   _ratio(CURVATURE_SHARE_JERK * jerk, 3 * a2 * Vc))
    J = _ratio(jerk - a3 * Vc**3 - 3 * a2 * Vc * A[:, None], a1)
    limits = np.column_stack([V, A, J])
    if not np.all(np.isfinite(limits) & (limits > 0)):
        k = int(np.flatnonzero(~np.all(np.isfinite(limits) & (limits > 0), axis=1))[0])
        raise TrajectoryError(f"no positive path limits for stretch {k} from derivative bounds "
                              f"{np.round(bounds[k], 4).tolist()}: V, A, J = {limits[k].tolist()}")
    return limits


def transition_distance(v_from, v_to, A, J) -> np.ndarray:
    """Distance an S-curve needs to change speed from ``v_from`` to ``v_to``, at zero
    acceleration at both ends, with |sdd| <= A and |sddd| <= J (arrays broadcast).

    The speed is symmetric about the middle of the change, so the distance is the mean speed
    times the time: 2 sqrt(dv / J) if the acceleration limit is not reached, else dv/A + A/J.
    """
    dv = np.abs(np.asarray(v_to, dtype=float) - v_from)
    time = np.where(dv <= A**2 / J, 2 * np.sqrt(dv / J), dv / A + A / J)
    return (np.asarray(v_from) + v_to) / 2 * time


def _fastest_speed(v_other: float, length: float, A: float, J: float, cap: float) -> float:
    """The largest speed <= cap from or to which ``v_other`` is reachable within ``length``."""
    if transition_distance(cap, v_other, A, J) <= DISTANCE_MARGIN * length:
        return cap
    low, high = min(v_other, cap), cap
    for _ in range(60):
        middle = (low + high) / 2
        if transition_distance(middle, v_other, A, J) <= DISTANCE_MARGIN * length:
            low = middle
        else:
            high = middle
    return low


def junction_speeds(lengths: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Pass-through speeds (m + 1,) between m stretches, 0 at both ends.

    lengths : array, shape (m,); limits : array, shape (m, 3), V, A, J per stretch.
    A speed never exceeds the limits of the stretches on either side, and every stretch can
    change from its entry speed to its exit speed within its length (backward pass for
    braking, forward pass for accelerating, as in time-optimal path parametrisation).
    """
    V = SPEED_MARGIN * limits[:, 0]
    speeds = np.zeros(len(lengths) + 1)
    speeds[1:-1] = np.minimum(V[:-1], V[1:])
    for k in range(len(lengths) - 1, -1, -1):
        speeds[k] = _fastest_speed(speeds[k + 1], lengths[k], *limits[k, 1:], speeds[k])
    for k in range(1, len(lengths) + 1):
        speeds[k] = _fastest_speed(speeds[k - 1], lengths[k - 1], *limits[k - 1, 1:], speeds[k])
    return speeds


def time_path(edges: np.ndarray, limits: np.ndarray) -> JerkProfile:
    """The profile of s over the stretches [edges[k], edges[k + 1]] with limits (m, 3)."""
    lengths = np.diff(edges)
    speeds = junction_speeds(lengths, limits)
    profiles = [stretch_profile(length, speeds[k], speeds[k + 1], *limits[k])
                for k, length in enumerate(lengths)]
    return JerkProfile.chain(profiles, edges[:-1])
