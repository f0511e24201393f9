"""Jerk-limited timing of a joint path q(s): TOPP-RA, then a moving average in time, verified.

The joint trajectory is q(t) = q(s(t)), so by the chain rule

    qd   = q' sd
    qdd  = q'' sd^2 + q' sdd
    qddd = q''' sd^3 + 3 q'' sd sdd + q' sddd

and the tool stays exactly on the path whatever s(t) is. The timing of one rest-to-rest piece:

1. TOPP-RA (``tplfd.motion.topp_ra``) gives the time-optimal s*(t) under the joint velocity and
   acceleration limits and the speed caps (tool speed; and sd <= (share jmax / |q'''|)^(1/3),
   so that the path's own jerk term q''' sd^3 keeps a share of the jerk budget). Its path
   acceleration is piecewise constant: infinite jerk at every switch.
2. s(t) is the moving average of s* over a window w: s(t) = (1/w) int_{t-w}^{t} s*(tau) dtau.
   Then sd, sdd and sddd are the differences (s*(t) - s*(t-w)) / w, (sd*(t) - sd*(t-w)) / w and
   (sdd*(t) - sdd*(t-w)) / w: the speed is an average of TOPP-RA's (so within its speed caps),
   the path acceleration is continuous and its jerk is the jump of TOPP-RA's acceleration over
   the window divided by w: w is the shortest window (bisection) that keeps |q'| |sddd| within
   JERK_SHARE_ACCELERATION of every joint's jerk limit. The motion lasts w longer than TOPP-RA's.
3. The joint velocity, acceleration and jerk are evaluated every millisecond (at every control
   sample: each piece starts on a whole millisecond). Where the averaging passes a bend faster
   than TOPP-RA (an average of speeds before and after it), TOPP-RA's speed cap is lowered over
   the span of s that the excess averaged over, by the excess ratio (its square root for
   accelerations, cube root for jerks), and 1-3 repeated. An excess of at most SLOWER_INSTEAD
   (or what is left after a few rounds) is removed by slowing the whole piece uniformly
   (s(t / r): velocities / r, accelerations / r^2, jerks / r^3), so every checked sample is
   within the limits. Where this gives up optimality: docs/motion.md.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from tplfd.motion.topp_ra import STOPPED, PhaseProfile, parametrize

JERK_SHARE_PATH = 0.5
JERK_SHARE_ACCELERATION = 0.8
REPAIR_ROUNDS = 4
REPAIR_MARGIN = 0.97         # a lowered speed cap aims this far below the limit
# An excess up to this speed factor is removed by the slowdown at once, not repaired: a repair
# lowers the speed where it averaged by the excess / REPAIR_MARGIN, more than this slows all of it
SLOWER_INSTEAD = 1 / REPAIR_MARGIN
CHECK_STEP = 1e-3            # s; the limits are checked every millisecond of each piece
FIRST_CHECK_STEPS = 4        # the first round (repaired on most pieces) finds its excess every 4 ms
WINDOW_BISECTIONS = 6


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (6,) and the cap on the path speed (m/s along the tool path)."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    speed: float


@dataclasses.dataclass(frozen=True)
class SmoothedProfile:
    """s(t) = the moving average over ``window`` of TOPP-RA's s*(t), played ``slowdown`` x slower.

    t : array, shape (N + 1,), TOPP-RA's times at its grid points; s, sd : (N + 1,) there;
    u : array, shape (N,), its constant path acceleration per grid interval.
    """

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    u: np.ndarray
    window: float
    slowdown: float = 1.0

    @property
    def duration(self) -> float:
        return float((self.t[-1] + self.window) * self.slowdown)

    @classmethod
    def at_rest(cls) -> "SmoothedProfile":
        """Standing still at s = 0, duration 0."""
        zero = np.zeros(1)
        return cls(zero, zero, zero, np.zeros(0), 0.0)

    @functools.cached_property
    def _integrals(self) -> np.ndarray:
        """The integral of s* from 0 to each grid time (N + 1,)."""
        step = np.diff(self.t)
        return np.concatenate([[0.0], np.cumsum(step * (self.s[:-1] + step * (
            self.sd[:-1] / 2 + step * self.u / 6)))])

    def _reference(self, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        """TOPP-RA's s*, sd*, sdd* and the integral of s* from 0, at times ``tau`` (M,) (at rest
        at s = 0 before 0 and at the end after its duration)."""
        end = self.t[-1]
        inside = np.clip(tau, 0.0, end)
        k = np.clip(np.searchsorted(self.t, inside, side="right") - 1, 0, max(len(self.u) - 1, 0))
        dt = inside - self.t[k]
        s0, v0 = self.s[k], self.sd[k]
        a = self.u[k] if len(self.u) else np.zeros_like(tau)
        position = s0 + dt * (v0 + dt * a / 2)
        integral = (self._integrals[k] + dt * (s0 + dt * (v0 / 2 + dt * a / 6))
                    + np.maximum(tau - end, 0.0) * self.s[-1])
        moving = (tau >= 0) & (tau < end)
        return position, np.where(moving, v0 + dt * a, 0.0), np.where(moving, a, 0.0), integral

    def sample(self, t) -> np.ndarray:
        """s, sd, sdd, sddd at ``t`` : array, shape (M,) -> (4, M); at rest outside [0, duration]."""
        t = np.asarray(t, dtype=float) / self.slowdown
        if self.window == 0:
            return np.zeros((4, len(t)))
        now, before = self._reference(t), self._reference(t - self.window)
        w, r = self.window, self.slowdown
        return np.stack([(now[3] - before[3]) / w, (now[0] - before[0]) / (w * r),
                         (now[1] - before[1]) / (w * r**2), (now[2] - before[2]) / (w * r**3)])

    def averaged_span(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The s-range [s*(t - w), s*(t)] of TOPP-RA's motion that the average at ``t`` draws on."""
        t = np.asarray(t, dtype=float) / self.slowdown
        return self._reference(t - self.window)[0], self._reference(t)[0]


def smoothing_window(profile: SmoothedProfile, path, limits: JointLimits, dt: float) -> float:
    """The shortest averaging window w (s) whose jerk term |q'| |sdd*(t) - sdd*(t - w)| / w stays
    within its share of every joint's jerk limit, found by bisection between the window that
    bounds it for any t and a hundredth of it. The term is evaluated every ``dt`` of TOPP-RA's
    motion, with the window rounded to whole steps and q' taken at TOPP-RA's position half a
    window back (the averaged position): close enough to choose w, the limits are checked after.
    """
    spread = float(profile.u.max() - profile.u.min())
    budget = JERK_SHARE_ACCELERATION * limits.jerk
    longest = max(spread * float((np.abs(path.derivatives(profile.s, (1,))[0]).max(axis=0) / budget).max()),
                  dt)
    t = np.arange(0.0, profile.t[-1] + longest + dt, dt)
    position, _, acceleration, _ = profile._reference(t)
    # |q'_j| / budget_j, its largest over the joints (M,): the term fits every joint's share if
    # that times |sdd*(t) - sdd*(t - w)| / w is at most 1 (one comparison per time, not six)
    reach = np.max(np.abs(path.derivatives(position, (1,))[0]) / budget, axis=1)
    rest = np.zeros(len(t))

    def fits(window: float) -> bool:
        steps = max(int(round(window / dt)), 1)
        before = np.concatenate([rest[:steps], acceleration[:-steps]])
        middle = np.concatenate([np.repeat(reach[:1], steps // 2), reach[:len(t) - steps // 2]])
        return bool(np.all(middle * (np.abs(acceleration - before) / window) <= 1.0))

    low, high = np.log(max(longest / 100, dt)), np.log(longest)
    for _ in range(WINDOW_BISECTIONS):
        middle = (low + high) / 2
        low, high = (low, middle) if fits(float(np.exp(middle))) else (middle, high)
    return float(np.exp(high))


def limit_use(derivatives: np.ndarray, limits: JointLimits) -> np.ndarray:
    """How much of the limits a motion uses, as a speed factor (M,): the largest of |qd| / v,
    sqrt(|qdd| / a) and cbrt(|qddd| / j) over the joints. derivatives : (3, M, 6)."""
    # the roots after the largest over the joints (they keep the order): the same figures, a
    # sixth of the roots (the check runs at every millisecond of every piece, every round)
    return np.maximum.reduce([_largest_share(derivatives[0], limits.velocity),
                              np.sqrt(_largest_share(derivatives[1], limits.acceleration)),
                              np.cbrt(_largest_share(derivatives[2], limits.jerk))])


def _largest_share(values: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """max over the joints of |values| / limit, values : (M, 6) -> (M,). One elementwise maximum
    per joint column: numpy's reduction along a row of 6 costs about twice as much."""
    share = np.abs(values)
    share /= limit
    return np.maximum.reduce([share[:, j] for j in range(share.shape[1])])


def joint_derivatives(path, profile: SmoothedProfile, t: np.ndarray) -> np.ndarray:
    """qd, qdd, qddd (3, M, 6) along ``path`` (a JointPath) at the times ``t`` (M,)."""
    s, sd, sdd, sddd = profile.sample(t)[:, :, None]
    q1, q2, q3 = path.derivatives(s[:, 0], orders=(1, 2, 3))
    # in place into one array: the (M, 6) products are most of a limit check's cost
    out = np.empty((3, *q1.shape))
    np.multiply(q1, sd, out=out[0])                                   # qd = q' sd
    np.multiply(q2, sd * sd, out=out[1])
    out[1] += q1 * sdd                                                # qdd = q'' sd^2 + q' sdd
    np.multiply(q3, sd * sd * sd, out=out[2])
    out[2] += q2 * (3 * sd * sdd)
    out[2] += q1 * sddd                                               # qddd
    return out


def time_path(path, grid: np.ndarray, limits: JointLimits) -> SmoothedProfile:
    """The jerk-limited rest-to-rest profile of s along ``path`` (a JointPath), within the limits
    at every multiple of CHECK_STEP (pieces start on one, so every control sample at a rate
    dividing 1 kHz is among them).

    grid : array, shape (N + 1,), TOPP-RA's grid on [0, path.length].
    """
    dq, ddq, dddq = path.derivatives(grid, orders=(1, 2, 3))
    third = np.maximum(np.abs(dddq), np.abs(path.derivatives(grid - 1e-9, orders=(3,))[0]))  # q''' jumps at knots
    with np.errstate(divide="ignore"):
        x_cap = np.minimum.reduce([
            np.full(len(grid), limits.speed**2),
            ((limits.velocity / np.abs(dq)) ** 2).min(axis=1),
            ((JERK_SHARE_PATH * limits.jerk / third) ** (2 / 3)).min(axis=1)])
    for round in range(REPAIR_ROUNDS):
        # The first round is checked every FIRST_CHECK_STEPS milliseconds: it is repaired on most
        # pieces (the averaging passes their bends too fast), which needs only where the excess
        # is; if it passes there, every millisecond decides
        smoothed, use, checks = _smooth_and_check(path, grid, dq, ddq, x_cap, limits,
                                                  FIRST_CHECK_STEPS if round == 0 else 1)
        if round == 0 and use.max() <= SLOWER_INSTEAD:
            use, checks = _checked(path, smoothed, limits)
        if use.max() <= SLOWER_INSTEAD:
            return _slowed(path, smoothed, use, limits)
        over = use > 1
        # Lower TOPP-RA's cap over the s-span each excess averaged over, by its ratio.
        start, end = smoothed.averaged_span(checks[over])
        covered = (grid >= start[:, None]) & (grid <= end[:, None])         # (excesses, N + 1)
        factor = np.where(covered, use[over][:, None], 1.0).max(axis=0)
        # The profile may hold creep points between the grid's (topp_ra._creep_across_stops); a
        # stop it was forced to (x below topp_ra.STOPPED, exactly 0 or not) is not made a zero
        # cap, which would forbid the creep.
        speed = np.interp(grid, smoothed.s, smoothed.sd)
        x_cap = np.where(speed**2 >= STOPPED,
                         np.minimum(x_cap, (REPAIR_MARGIN * speed / factor) ** 2), x_cap)
    smoothed, use, _ = _smooth_and_check(path, grid, dq, ddq, x_cap, limits)
    return _slowed(path, smoothed, use, limits)


def _slowed(path, smoothed: SmoothedProfile, use: np.ndarray, limits: JointLimits
            ) -> SmoothedProfile:
    """``smoothed`` played slower by its largest limit use ``use`` (M,) while that exceeds 1.

    Slowed, its check times fall between the ones ``use`` was taken at, where a peak of the
    acceleration (a kink of the averaged sdd) can stand a little higher (up to 4e-4 as a speed
    factor on the benchmark paths): it is checked again at its own times and slowed by the square
    of what is left (slowed by what is left alone, the check times move onto the peak by ~0.4 of
    it per round: 15 rounds on the reproduced pick_place path; squared, one or two).
    """
    power = 1
    while use.max() > 1:
        smoothed = dataclasses.replace(
            smoothed, slowdown=smoothed.slowdown * float(use.max()) ** power * (1 + 1e-9))
        use, _ = _checked(path, smoothed, limits)
        power = 2
    return smoothed


def _smooth_and_check(path, grid, dq, ddq, x_cap, limits: JointLimits, steps: int = 1):
    """TOPP-RA under ``x_cap``, averaged; its limit use at the check times (every ``steps``
    CHECK_STEPs)."""
    optimal = parametrize(grid, dq, ddq, limits.acceleration, x_cap)
    reference = SmoothedProfile(optimal.times(), optimal.s, optimal.sd, optimal.u, 0.0)
    smoothed = dataclasses.replace(reference,
                                   window=smoothing_window(reference, path, limits, 2 * CHECK_STEP))
    return (smoothed, *_checked(path, smoothed, limits, steps))


def _checked(path, smoothed: SmoothedProfile, limits: JointLimits, steps: int = 1
             ) -> tuple[np.ndarray, np.ndarray]:
    """The limit use (M,) of ``smoothed`` at its check times (M,), every ``steps`` CHECK_STEPs,
    and those."""
    checks = np.arange(0.0, smoothed.duration + CHECK_STEP, steps * CHECK_STEP)
    return limit_use(joint_derivatives(path, smoothed, checks), limits), checks
