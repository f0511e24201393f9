"""The tool's yaw in TP-GMM and TP-GMR: on the circle, relative to each oriented frame (not in the paper).

The paper reproduces positions only (section 3.7). A parallel gripper must also turn with the part
it grasps and with the slot it places it in, so a path may carry the tool's yaw about the vertical
(column 5 of a (T, 6) path, after the gripper). TP-GMM models the yaw as two more task columns,

    c = cos(n yaw),  s = sin(n yaw),

n being the grip's symmetry order (:func:`symmetry_order`). Seen from a frame at angle a, the pair
is rotated by -n a: (cos(n (yaw - a)), sin(n (yaw - a))), the yaw relative to the frame on the
circle. That is linear in (c, s), so it is one more 2 x 2 rotation block in the frame's A
(:func:`with_yaw`), and EM, GMR (eqs. 19-24) and the fusion of the frames (eqs. 17-18, Student-t)
treat it exactly like the position: where the part's frame is tight on the yaw (at the grasp) it
sets it, where it is not (the box's frame at the grasp) it has no say. Orientation-less frames (the
hand's ring Gaussians) carry no yaw (tpgmm.py drops the columns there).

Why n. A parallel gripper closing on a part is the same grasp at yaw and yaw + pi (n = 2); a cube
can be gripped on either face pair, the same at every quarter turn (n = 4). Demonstrators grip
whichever equivalent is nearest, so relative to the part the demonstrated yaws differ by quarter or
half turns; their mean on the circle of yaw itself would lie between the equivalents (grasping a
cube across its diagonal). On the circle of n yaw they coincide. n is the smallest of
:data:`ORDERS` under which, at every gripper switch, some frame sees the demonstrations' yaws agree.

Back to a yaw (:func:`decode`): atan2(s, c) / n is known up to multiples of 2 pi / n; along the
path the equivalent nearest the previous sample is taken (the tool never spins between two
samples), and the whole path is shifted by the multiple of 2 pi / n that brings its mean nearest
the demonstrations' mean yaw (``reference``): the same equivalent in every new scene, not one
that spins the wrist by a quarter turn from one scene to the next.

Where the task leaves the yaw free (:func:`free_rows`). TP-GMR gives each frame's Gaussian of
(c, s) at t (eqs. 19-20 and the mixture's second moment): its spread across the circle at its mean,
over the mean's length, is the spread of the demonstrated yaws relative to that frame
(:func:`yaw_spread`). Where no frame sees them agree within :data:`AGREEMENT` (the test of
:func:`symmetry_order`), no frame determines the yaw: an upright battery gripped at whatever yaw
the hand came with, the free motion between parts. The fused Gaussian is no test: the product of
frames that each know nothing (spread 16-50 deg) is several times tighter than any of them (6 deg,
battery_in_holder), as if the frames were independent evidence of one yaw. On free rows the
decoded yaw is noise (atan2 of a short mean) that turned the wrist by 30-50 deg and back;
:func:`hold_free` holds the yaw there (the robot's, before the first constrained row) and turns
only between constrained stretches, the shortest way under the symmetry's period.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tplfd.errors import InputError

ORDERS = (2, 4)               # a parallel gripper's half turn; a cube's quarter turn
AGREEMENT = np.radians(8.0)   # demonstrated yaws relative to a frame this close (circular std) agree
N_YAW_COLUMNS = 2             # (cos n yaw, sin n yaw), the last task columns


def circular_mean(angles, order: int = 1) -> float:
    """The mean of ``angles`` (any shape, rad) on the circle of ``order`` x angle, divided back by
    ``order`` (a value in (-pi/order, pi/order])."""
    z = np.exp(1j * order * np.asarray(angles, dtype=float)).mean()
    return float(np.angle(z) / order)


def circular_spread(angles: np.ndarray, order: int, axis: int = 0) -> np.ndarray:
    """Circular standard deviation of ``angles`` on the circle of ``order`` x angle, divided back
    by ``order`` (rad), along ``axis``."""
    length = np.abs(np.exp(1j * order * angles).mean(axis=axis))
    return np.sqrt(-2.0 * np.log(np.clip(length, 1e-12, 1.0))) / order


def symmetry_order(yaw_at_events: np.ndarray, frame_angles: np.ndarray) -> int:
    """The grip's symmetry order: the smallest n of :data:`ORDERS` under which, at every event,
    some frame sees the demonstrated yaws agree within :data:`AGREEMENT` (the largest if none does).

    yaw_at_events : array, shape (M, E), the tool's yaw at the E gripper switches of M demonstrations
    frame_angles : array, shape (M, P), the angles of the P oriented frames in each demonstration
    """
    yaw_at_events = np.asarray(yaw_at_events, dtype=float)
    frame_angles = np.asarray(frame_angles, dtype=float)
    if yaw_at_events.shape[1] == 0 or frame_angles.shape[1] == 0:
        return ORDERS[0]
    relative = yaw_at_events[:, :, None] - frame_angles[:, None, :]          # (M, E, P)
    for order in ORDERS:
        best_per_event = circular_spread(relative, order, axis=0).min(axis=1)   # (E,)
        if np.all(best_per_event <= AGREEMENT):
            return order
    return ORDERS[-1]


def encode(yaw: np.ndarray, order: int) -> np.ndarray:
    """(cos(n yaw), sin(n yaw)) : yaw array of any shape (...) -> array, shape (..., 2)."""
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([np.cos(order * yaw), np.sin(order * yaw)], axis=-1)


def with_yaw(A: np.ndarray, b: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames (A, b) on the columns (t, x, y, z, g) extended by the yaw's two columns.

    A : array, shape (..., 5, 5), x-y block a (scaled) rotation by the frame's angle (0 for
    orientation-less frames, whose yaw block TP-GMM does not use);  b : array, shape (..., 5)
    Returns A : array, shape (..., 7, 7) with the block R(n angle) on the yaw columns, and
    b : array, shape (..., 7), zero there (the yaw is relative to the frame's angle, not moved).
    """
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    ang = np.arctan2(A[..., 2, 1], A[..., 1, 1])
    d = A.shape[-1]
    out_A = np.zeros((*A.shape[:-2], d + 2, d + 2))
    out_A[..., :d, :d] = A
    c, s = np.cos(order * ang), np.sin(order * ang)
    out_A[..., d, d], out_A[..., d, d + 1], out_A[..., d + 1, d], out_A[..., d + 1, d + 1] = c, -s, s, c
    out_b = np.concatenate([b, np.zeros((*b.shape[:-1], 2))], axis=-1)
    return out_A, out_b


def decode(cs: np.ndarray, order: int, reference: float, free: np.ndarray | None = None) -> np.ndarray:
    """Yaw (T,) from TP-GMR's (c, s) columns (T, 2) (module docstring): continuous along the path,
    its mean the equivalent nearest ``reference`` (rad); with ``free`` (T,) bool, the mean over the
    other (constrained) rows, and the free rows held (:func:`hold_free`; all free: ``reference``)."""
    cs = np.asarray(cs, dtype=float)
    if cs.ndim != 2 or cs.shape[1] != 2 or len(cs) == 0:
        raise InputError(f"the yaw columns must have shape (T, 2), got {cs.shape}")
    period = 2.0 * np.pi / order
    yaw = np.unwrap(np.arctan2(cs[:, 1], cs[:, 0]) / order, period=period)
    if free is None:
        return yaw + np.round((reference - yaw.mean()) / period) * period
    free = _rows_mask(free, len(yaw))
    if free.all():
        return np.full(len(yaw), float(reference))
    yaw = hold_free(yaw, free, period)
    return yaw + np.round((reference - yaw[~free].mean()) / period) * period


def yaw_spread(mu: np.ndarray, sigma: np.ndarray, order: int) -> np.ndarray:
    """The spread (rad) of the yaw atan2(s, c) / n under a Gaussian N(mu, sigma) of (c, s): its
    standard deviation across the circle at the mean, over the mean's length (to first order;
    samples on the unit circle that agree give a mean of length 1, scattered ones a short mean).

    mu : array, shape (..., 2);  sigma : array, shape (..., 2, 2)  ->  array, shape (...)
    """
    mu, sigma = np.asarray(mu, dtype=float), np.asarray(sigma, dtype=float)
    length = np.maximum(np.linalg.norm(mu, axis=-1), 1e-12)
    across = np.stack([-mu[..., 1], mu[..., 0]], axis=-1) / length[..., None]
    variance = np.einsum("...i,...ij,...j->...", across, sigma, across)
    return np.sqrt(np.maximum(variance, 0.0)) / length / order


def free_rows(spread: np.ndarray, acting: np.ndarray) -> np.ndarray:
    """Rows where no frame determines the yaw (module docstring): no acting frame's
    :func:`yaw_spread` is within :data:`AGREEMENT`.

    spread : array, shape (Q, T), rad;  acting : array, shape (Q, T) bool (a frame outside its
    time window has no say)  ->  array, shape (T,) bool
    """
    return ~np.any(np.asarray(acting, dtype=bool) & (np.asarray(spread) <= AGREEMENT), axis=0)


def hold_free(yaw: np.ndarray, free: np.ndarray, period: float, start: float | None = None) -> np.ndarray:
    """The yaw (T,) with its ``free`` rows (T,) bool held: the constrained stretches keep their
    course, each moved by whole ``period`` (rad) to the equivalent nearest where the tool comes
    from (``start``, the robot's yaw at row 0, for the first; the previous stretch's end for the
    next); between two, the tool turns over the free rows (a smoothstep); before the first it
    turns from ``start`` (none: it holds the first stretch's yaw); after the last it holds.
    Nothing constrained: ``start`` held (none: the yaw as given).
    """
    out = np.asarray(yaw, dtype=float).copy()
    free = _rows_mask(free, len(out))
    previous_row, previous = None, None
    if start is not None:                                 # the robot's yaw: where row 0 comes from
        previous_row, previous = 0, float(start)
        out[0], free[0] = previous, True
    edges = np.flatnonzero(np.diff(np.r_[0, (~free).astype(int), 0]))
    if edges.size == 0:
        return out if start is None else np.full(len(out), previous)
    for first, last in zip(edges[::2], edges[1::2] - 1):
        if previous is not None:
            out[first:last + 1] += np.round((previous - out[first]) / period) * period
            gap = first - previous_row
            u = np.arange(1, gap) / gap
            out[previous_row + 1:first] = previous + (out[first] - previous) * u * u * (3 - 2 * u)
        else:
            out[:first] = out[first]
        previous_row, previous = last, out[last]
    out[previous_row + 1:] = previous
    return out


def _rows_mask(free, n_rows: int) -> np.ndarray:
    free = np.asarray(free, dtype=bool).copy()
    if free.shape != (n_rows,):
        raise InputError(f"the free rows must be a mask of shape ({n_rows},), got {free.shape}")
    return free


def equivalent_error(yaw, target, period: float) -> np.ndarray:
    """|yaw - target| up to multiples of ``period`` (rad, in [0, period / 2]); period 0 or less:
    any yaw is equivalent (a round part), the error is 0."""
    diff = np.asarray(yaw, dtype=float) - np.asarray(target, dtype=float)
    if period <= 0:
        return np.zeros_like(diff)
    return np.abs((diff + period / 2) % period - period / 2)


@dataclasses.dataclass(frozen=True)
class YawEncoding:
    """How a model carries the yaw: the grip's symmetry order n and the demonstrations' mean yaw
    (``reference``, rad), which picks the equivalent yaw in :func:`decode`."""

    order: int
    reference: float

    def data(self, data: np.ndarray) -> np.ndarray:
        """Paths (..., 6) t, x, y, z, g, yaw -> TP-GMM columns (..., 7) t, x, y, z, g, cos, sin."""
        return np.concatenate([data[..., :5], encode(data[..., 5], self.order)], axis=-1)

    def frames(self, A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:func:`with_yaw` at this order: A (..., 5, 5), b (..., 5) -> (..., 7, 7), (..., 7)."""
        return with_yaw(A, b, self.order)

    @property
    def period(self) -> float:
        """The yaw after which the grip is the same again, 2 pi / n (rad)."""
        return 2.0 * np.pi / self.order

    def path(self, columns: np.ndarray, free: np.ndarray | None = None) -> np.ndarray:
        """TP-GMR's path (T, 7) t, x, y, z, g, cos, sin -> (T, 6) t, x, y, z, g, yaw; ``free``
        (T,) bool: the rows where the yaw is free, held (:func:`decode`)."""
        return np.column_stack([columns[:, :5], decode(columns[:, 5:7], self.order, self.reference, free)])

    def to_dict(self) -> dict:
        return {"order": self.order, "reference": self.reference}

    @classmethod
    def from_dict(cls, d: dict) -> "YawEncoding":
        """From :meth:`to_dict`'s output; InputError if malformed."""
        try:
            order, reference = int(d["order"]), float(d["reference"])
        except (KeyError, TypeError, ValueError) as error:
            raise InputError(f"malformed yaw encoding {d!r}: {error}") from None
        if order not in ORDERS or not np.isfinite(reference):
            raise InputError(f"yaw encoding order must be one of {ORDERS} with a finite reference, got {d!r}")
        return cls(order, reference)


def learn_encoding(data: np.ndarray, frame_angles: np.ndarray) -> YawEncoding:
    """The encoding of aligned demonstrations (M, T, 6) (yaw last) seen from oriented frames at
    angles (M, P): the order at their gripper switches (:func:`symmetry_order`), the mean yaw."""
    closed = (data[:, :, 4] > 0.5).mean(axis=0) > 0.5
    switches = np.flatnonzero(np.diff(closed.astype(int))) + 1
    order = symmetry_order(data[:, switches, 5], frame_angles)
    return YawEncoding(order, circular_mean(data[..., 5]))
