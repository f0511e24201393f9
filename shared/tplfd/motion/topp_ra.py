"""Time-optimal path parametrisation by reachability analysis (TOPP-RA) under box limits.

TOPP-RA (Pham & Pham, IEEE T-RO 2018) on a grid s_0 < .. < s_N of a path q(s): with x = sd^2 and
the path acceleration u = sdd constant on each grid interval, x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i,
and the joint acceleration q'(s_i) u_i + q''(s_i) x_i must lie within +-amax ("collocation"). Per
joint j that is a band u in [k_j x - h_j, k_j x + h_j] with slope k_j = -q''_j / q'_j and
half-width h_j = amax_j / |q'_j|; velocity limits and speed caps bound x alone. For these box
limits each of TOPP-RA's small linear programs has a closed form, so no LP solver is needed:

- the feasible x at a grid point (the maximum velocity curve) is the largest x at which every
  band overlaps every other one;
- the backward pass (controllable sets, TOPP-RA Algorithm 1) gives the largest x_i from which the
  path can still reach the next set by the hardest braking u = max_j (k_j x - h_j);
- the forward pass (Algorithm 2) takes the largest admissible u_i whose next x stays controllable.

The result equals the ``toppra`` package's on the same grid (checked in tests/motion); it is ours
because ``toppra`` imports matplotlib (~0.5 s) and costs more per call than these loops.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import TrajectoryError

FLAT = 1e-9   # |q'| below this: the joint does not move along the path here
STOPPED = 1e-10   # x = sd^2 below this ((10 um/s)^2) is a stop: a mm at that speed takes 100 s
LONGEST_S = 600.0   # a piece's timing beyond this is refused: the path is all but stuck somewhere


@dataclasses.dataclass(frozen=True)
class PhaseProfile:
    """A time-optimal profile sd(s) on a grid.

    s : array, shape (N + 1,), grid points, s[0] = 0.
    x : array, shape (N + 1,), sd^2 at the grid points (0 at both ends).
    u : array, shape (N,), the constant path acceleration on each grid interval.
    """

    s: np.ndarray
    x: np.ndarray
    u: np.ndarray

    @property
    def sd(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.x, 0.0))

    def times(self) -> np.ndarray:
        """Time at each grid point (N + 1,), from 0: 2 ds / (sd_i + sd_{i+1}) per interval."""
        sd = self.sd
        mean_speed = sd[:-1] + sd[1:]
        with np.errstate(divide="ignore"):
            spans = 2 * np.diff(self.s) / mean_speed
        if not np.sum(spans) <= LONGEST_S:
            k = int(np.argmax(spans))
            raise TrajectoryError(f"the path cannot be followed past s = {self.s[k]:.4f} m: the "
                                  "limits allow no speed there (singular or too sharp)")
        return np.concatenate([[0.0], np.cumsum(spans)])


def acceleration_bands(dq: np.ndarray, ddq: np.ndarray, amax: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slopes k and half-widths h (N + 1, 6) of the admissible u per joint, and x caps (N + 1,)
    from the joints that do not move along the path (|q''| x <= amax there).

    dq, ddq : array, shape (N + 1, 6), q' and q'' at the grid points; amax : array, shape (6,).
    """
    moving = np.abs(dq) > FLAT
    safe = np.where(moving, dq, 1.0)
    k = np.where(moving, -ddq / safe, 0.0)
    h = np.where(moving, amax / np.abs(safe), np.inf)
    with np.errstate(divide="ignore"):
        still_cap = np.where(moving, np.inf, amax / np.abs(ddq)).min(axis=1)
    return k, h, still_cap


def maximum_velocity_curve(k: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Largest x (N + 1,) at which all joints' bands overlap: k_a x - h_a <= k_b x + h_b for every
    pair (a, b), i.e. x <= (h_a + h_b) / (k_a - k_b) where k_a > k_b."""
    slope = k[:, :, None] - k[:, None, :]
    width = h[:, :, None] + h[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        caps = np.where(slope > 0, width / slope, np.inf)
    return caps.reshape(len(k), -1).min(axis=1)


def parametrize(s: np.ndarray, dq: np.ndarray, ddq: np.ndarray, amax: np.ndarray,
                x_cap: np.ndarray) -> PhaseProfile:
    """The time-optimal rest-to-rest profile along the grid ``s`` (N + 1,).

    dq, ddq : array, shape (N + 1, 6), q' and q'' at the grid points.
    amax : array, shape (6,), the joint acceleration limits.
    x_cap : array, shape (N + 1,), caps on sd^2 (joint velocity limits, speed caps).

    Raises TrajectoryError if the path admits no motion somewhere (a zero cap inside the path).
    """
    k, h, still_cap = acceleration_bands(dq, ddq, amax)
    x_max = np.minimum.reduce([x_cap, still_cap, maximum_velocity_curve(k, h)])
    step = 2 * np.diff(s)                                              # 2 ds, (N,)
    # Backward pass (TOPP-RA Algorithm 1): x_i is controllable if the hardest braking
    # u = max_j (k_j x - h_j) reaches x_{i+1} <= K_{i+1}: x (1 + 2 ds k_j) <= K_{i+1} + 2 ds h_j
    # for every joint, and if some admissible u keeps x_{i+1} >= 0 (k_j x + h_j >= -x / 2 ds).
    grow = 1 + step[:, None] * k[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = np.where(grow > 0, 1 / grow, 0.0)
        offset = np.where(grow > 0, step[:, None] * h[:-1] * inverse, np.inf)
        fall = -(k[:-1] + 1 / step[:, None])
        stall = np.where(fall > 0, h[:-1] / fall, np.inf).min(axis=1)
    static = np.minimum(x_max[:-1], stall)
    # Both passes step through the grid one point at a time, on Python floats: a numpy
    # expression per point of 6 numbers costs ~3x the same arithmetic (the same IEEE operations,
    # so the same result).
    K = [0.0] * len(s)
    for i, (cap, rates, offsets) in reversed(list(enumerate(zip(static.tolist(), inverse.tolist(),
                                                                offset.tolist())))):
        K[i] = min(cap, min([K[i + 1] * r + o for r, o in zip(rates, offsets)]))
    # Forward pass (TOPP-RA Algorithm 2): the greatest admissible u that stays controllable.
    x = [0.0] * len(s)
    u = [0.0] * (len(s) - 1)
    for i, (slopes, widths, ds2) in enumerate(zip(k.tolist(), h.tolist(), step.tolist())):
        u[i] = min(min([a * x[i] + b for a, b in zip(slopes, widths)]), (K[i + 1] - x[i]) / ds2)
        x[i + 1] = max(x[i] + ds2 * u[i], 0.0)
    x, u = np.array(x), np.array(u)
    x[-1] = 0.0
    u[-1] = -x[-2] / step[-1]
    return _creep_across_stops(s, x, u, dq, ddq, amax, x_max)


def _creep_across_stops(s: np.ndarray, x: np.ndarray, u: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
                        amax: np.ndarray, x_max: np.ndarray) -> PhaseProfile:
    """The profile with every grid interval that starts and ends at rest crossed by a creep.

    A cusp of the path (it turns back on itself, so |q''| is huge) forces the forward pass to a stop
    at a grid point; if the next one is a stop too (the path's end, or another cusp), the interval
    between has no speed at either end and no constant u can cross it. Where the speed caps allow
    motion at both ends (x_max > 0: the stops come from the acceleration bands, not from a zero
    cap), it is split at its middle: accelerate at a, then brake at a, with a such that the
    collocation |q'_j u + q''_j x| <= amax_j holds at both ends for u = a and the middle's
    x = a ds, and x stays within both ends' caps. A zero cap stays a stop (an error in times()).
    dq, ddq : array, shape (N + 1, 6); amax : array, shape (6,); x_max : array, shape (N + 1,).
    """
    stopped = x < STOPPED
    stuck = np.flatnonzero(stopped[:-1] & stopped[1:] & (x_max[:-1] > 0) & (x_max[1:] > 0))
    if stuck.size == 0:
        return PhaseProfile(s, x, u)
    x = np.where(stopped, 0.0, x)
    ds = s[stuck + 1] - s[stuck]
    with np.errstate(divide="ignore"):
        a = np.minimum.reduce([(amax / np.abs(dq[end] + ddq[end] * ds[:, None])).min(axis=1)
                               for end in (stuck, stuck + 1)] + [x_max[stuck] / ds, x_max[stuck + 1] / ds])
    s = np.insert(s, stuck + 1, s[stuck] + ds / 2)
    x = np.insert(x, stuck + 1, a * ds)                  # x_mid = 0 + 2 (ds / 2) a
    u = np.insert(u, stuck, a)                           # the first half; the second brakes:
    u[stuck + np.arange(stuck.size) + 1] = -a
    return PhaseProfile(s, x, u)
