"""A lower bound on the duration of any motion along a path within the joint limits.

Per rest-to-rest segment the bound is the largest of
- the time-optimal jerk-limited rest-to-rest motion of each joint from its first to its last
  value (Ruckig, joints independent: the true optimum of a motion that ignores the path);
- the time each joint needs, at its velocity and acceleration limits, to cover the total
  variation of its values along the path's knots (a joint that goes back and forth travels that
  far; jerk is left out, it does not bound the speed's magnitude, which is not smooth at reversals);
- the tool path's length at the tool speed cap.
"""

from __future__ import annotations

import numpy as np
import ruckig

from tplfd.motion.config import MotionConfig
from tplfd.motion.ruckig_call import calculate


def distance_time(distance: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray
                  ) -> np.ndarray:
    """Shortest time (n,) to cover ``distance`` (n,) from rest to rest at |v| <= velocity and
    |a| <= acceleration: a trapezoidal (or triangular) speed profile."""
    triangular = distance < velocity**2 / acceleration
    return np.where(triangular, 2 * np.sqrt(distance / acceleration),
                    distance / velocity + velocity / acceleration)


def rest_to_rest_time(q_from: np.ndarray, q_to: np.ndarray, config: MotionConfig) -> float:
    """Duration of the time-optimal jerk-limited joint motion from ``q_from`` (6,) to ``q_to``
    (6,), at rest at both ends."""
    if np.allclose(q_from, q_to, rtol=0.0, atol=1e-12):
        return 0.0
    limits = config.limits.arrays()
    inp = ruckig.InputParameter(6)
    inp.current_position, inp.target_position = list(q_from), list(q_to)
    inp.max_velocity = list(limits["velocity"])
    inp.max_acceleration = list(limits["acceleration"])
    inp.max_jerk = list(limits["jerk"])
    return float(calculate(inp).duration)


def segment_lower_bound(q: np.ndarray, length: float, config: MotionConfig) -> float:
    """Lower bound (s) on the duration of a rest-to-rest motion through the knots ``q`` (n, 6)
    of a tool path of ``length`` m."""
    limits = config.limits.arrays()
    variation = np.abs(np.diff(q, axis=0)).sum(axis=0)
    return max(rest_to_rest_time(q[0], q[-1], config),
               float(distance_time(variation, limits["velocity"], limits["acceleration"]).max()),
               length / config.limits.tool_speed)
