"""Time parametrisation of a joint-space path q(s) by a 1-DoF Ruckig profile on s.

The joint trajectory is q(t) = q(s(t)), so by the chain rule

    qd   = q'(s) sd
    qdd  = q''(s) sd^2 + q'(s) sdd
    qddd = q'''(s) sd^3 + 3 q''(s) sd sdd + q'(s) sddd

With bounds |q'| <= a1, |q''| <= a2, |q'''| <= a3 over a segment (per joint), limits V, A, J on
|sd|, |sdd|, |sddd| keep every joint within its velocity, acceleration and jerk limits when

    a1 V <= vmax,   a2 V^2 + a1 A <= amax,   a3 V^3 + 3 a2 V A + a1 J <= jmax.

``parameter_limits`` picks such V, A, J; ``rest_to_rest_profile`` asks Ruckig for the time-optimal
jerk-limited profile of s from 0 to L at rest under them (no intermediate waypoints: the
community edition of Ruckig would call its cloud service for those). The tool stays exactly on the
path q(s) at any speed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import ruckig

from tplfd.errors import TrajectoryError

# Shares of the acceleration and jerk budgets left to the path curvature terms.
CURVATURE_SHARE_ACCELERATION = 0.5
CURVATURE_SHARE_JERK = 1.0 / 3.0


@dataclasses.dataclass(frozen=True)
class JerkProfile:
    """A jerk-limited 1-DoF profile over ``length`` (Ruckig's 7 phases of constant jerk).

    phase_start : array, shape (7,), start time of each phase, s.
    p, v, a : array, shape (7,), position, velocity, acceleration of s at the start of each phase.
    j : array, shape (7,), the constant jerk of each phase.
    """

    length: float
    duration: float
    phase_start: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray

    def sample(self, t) -> np.ndarray:
        """s and its first three derivatives at times ``t`` : array, shape (N,) -> shape (4, N).

        Times before 0 give the start and after ``duration`` the end, at rest.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.phase_start, t, side="right") - 1, 0, 6)
        tau = t - self.phase_start[k]
        p, v, a, j = self.p[k], self.v[k], self.a[k], self.j[k]
        return np.stack([p + tau * (v + tau * (a / 2 + tau * j / 6)),
                         v + tau * (a + tau * j / 2),
                         a + tau * j,
                         np.where(t < self.duration, j, 0.0)])


def rest_to_rest_profile(length: float, V: float, A: float, J: float) -> JerkProfile:
    """The time-optimal profile of s over ``length`` >= 0 at rest at both ends, |sd| <= V,
    |sdd| <= A, |sddd| <= J."""
    if length <= 0:
        zeros = np.zeros(7)
        return JerkProfile(0.0, 0.0, zeros, zeros, zeros, zeros, zeros)
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [float(length)]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [float(V)], [float(A)], [float(J)]
    trajectory = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1).calculate(inp, trajectory)
    if result != ruckig.Result.Working:
        raise TrajectoryError(f"Ruckig could not time a path of {length:.4f} with V={V:.4g}, "
                              f"A={A:.4g}, J={J:.4g}: {result}")
    profile = trajectory.profiles[0][0]
    durations = np.asarray(profile.t, dtype=float)
    return JerkProfile(float(length), float(trajectory.duration),
                            np.concatenate([[0.0], np.cumsum(durations)[:-1]]),
                            np.asarray(profile.p[:7]), np.asarray(profile.v[:7]),
                            np.asarray(profile.a[:7]), np.asarray(profile.j, dtype=float))


def _ratio(numerator: np.ndarray, denominator: np.ndarray) -> float:
    """min over joints of numerator / denominator, ignoring joints with denominator 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(denominator > 0, numerator / denominator, np.inf)
    return float(np.min(ratios))


def parameter_limits(bounds: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                     jerk: np.ndarray, max_speed: float) -> tuple[float, float, float]:
    """Limits V, A, J on the path parameter that keep every joint within its limits.

    bounds : array, shape (3, 6), the maxima of |q'|, |q''|, |q'''| over the segment per joint.
    velocity, acceleration, jerk : array, shape (6,), the joint limits.
    max_speed : a cap on V (the tool speed, when s is the arc length of the tool path).
    """
    a1, a2, a3 = bounds
    V = min(max_speed, _ratio(velocity, a1),
            _ratio(CURVATURE_SHARE_ACCELERATION * acceleration, a2) ** 0.5,
            _ratio(CURVATURE_SHARE_JERK * jerk, a3) ** (1 / 3))
    A = _ratio(acceleration - a2 * V**2, a1)
    A = min(A, _ratio(CURVATURE_SHARE_JERK * jerk, 3 * a2 * V))
    J = _ratio(jerk - a3 * V**3 - 3 * a2 * V * A, a1)
    if not all(np.isfinite([V, A, J])) or min(V, A, J) <= 0:
        raise TrajectoryError(f"no positive path limits from derivative bounds "
                              f"{np.round(bounds, 4).tolist()}: V={V}, A={A}, J={J}")
    return V, A, J
