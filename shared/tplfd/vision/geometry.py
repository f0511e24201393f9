"""Plane motions as complex numbers and their robust fits.

A similarity (or, with ``|a| = 1``, a rigid motion) of the plane maps a point ``z = x + iy`` to
``a z + b``: rotation ``angle(a)``, scale ``|a|``, translation ``b``.  Keypoints carry their own
orientation and size, so one match already proposes a motion: the fits below try one hypothesis
per match, count the matches that agree with it, and refine the winner by least squares.
"""

from __future__ import annotations

import dataclasses

import numpy as np

# Scale of the Cauchy weights in the rounds of weighted least squares, as fractions of the inlier
# tolerance (a large scale is plain least squares).
CAUCHY_SCHEDULE = (100.0, 100.0, 1.0, 0.5, 0.3, 0.3)
BLOCK = 256      # hypotheses per block of an inlier matrix


def to_complex(points: np.ndarray) -> np.ndarray:
    """points : array, shape (N, 2) -> array, shape (N,), complex."""
    points = np.asarray(points, dtype=float)
    return points[..., 0] + 1j * points[..., 1]


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap radians into [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def fit_motion(src: np.ndarray, dst: np.ndarray, rigid: bool,
               weights: np.ndarray | None = None) -> tuple[complex, complex]:
    """Weighted least-squares similarity (or rigid motion) ``dst ~ a src + b`` (2-D Umeyama).

    src, dst : array, shape (N,), complex, N >= 2 (N = 1 gives a pure translation)
    weights : array, shape (N,), non-negative, or None (all ones)
    returns : (a, b) complex
    """
    w = np.ones(len(src)) if weights is None else weights
    w = w / w.sum()
    zs, zd = np.sum(w * src), np.sum(w * dst)
    ds, dd = src - zs, dst - zd
    cross = np.sum(w * dd * np.conj(ds))
    if abs(cross) < 1e-300:
        a = 1.0 + 0.0j
    elif rigid:
        a = cross / abs(cross)
    else:
        a = cross / np.sum(w * np.abs(ds) ** 2)
    return complex(a), complex(zd - a * zs)


def point_hypotheses(src: np.ndarray, dst: np.ndarray, rotation: np.ndarray,
                     scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The motion each single match proposes from its keypoints' orientation and size change.

    src, dst : array, shape (H,), complex    matched positions
    rotation : array, shape (H,)             orientation change of each match, radians
    scale : array, shape (H,)                size ratio of each match (ones for a rigid motion)
    returns : a, b : arrays, shape (H,), complex
    """
    a = scale * np.exp(1j * rotation)
    return a, dst - a * src


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """How well a match must agree with a motion to count as its inlier.

    distance : residual allowed for a refined motion, units of the points
    angle : orientation disagreement allowed, radians, below pi
    scale : relative size disagreement allowed (ignored for rigid motions)
    """

    distance: float
    angle: float
    scale: float


@dataclasses.dataclass(frozen=True)
class MatchShapes:
    """Each match's own orientation change and size ratio in the forms the inlier tests use.

    turn_cos, turn_sin : arrays, shape (N,)   cos and sin of the orientation change
    log_scale : array, shape (N,)             log of the size ratio
    """

    turn_cos: np.ndarray
    turn_sin: np.ndarray
    log_scale: np.ndarray

    @classmethod
    def of(cls, rotation: np.ndarray, scale: np.ndarray) -> "MatchShapes":
        """rotation, scale : arrays, shape (N,), radians and size ratios."""
        return cls(np.cos(rotation), np.sin(rotation), np.log(scale))


def _shape_agrees(unit: np.ndarray, size: np.ndarray, shapes: MatchShapes, tol: Tolerance) -> np.ndarray:
    """Which matches' orientation and size agree with motions of rotation ``unit`` (H,) complex,
    |unit| = 1, and scale ``size`` (H,): |wrap(rotation - angle)| <= tol.angle as
    cos(rotation - angle) >= cos(tol.angle) (tol.angle < pi), |log(scale / size)| <= log(1 +
    tol.scale) on the logarithms of each side.  returns (H, N) bool"""
    return ((shapes.turn_cos * unit.real[:, None] + shapes.turn_sin * unit.imag[:, None] >= np.cos(tol.angle))
            & (np.abs(shapes.log_scale - np.log(size)[:, None]) <= np.log1p(tol.scale)))


def inlier_matrix(a: np.ndarray, b: np.ndarray, src: np.ndarray, dst: np.ndarray, rotation: np.ndarray,
                  scale: np.ndarray, anchor: np.ndarray | None, tol: Tolerance) -> np.ndarray:
    """Which matches agree with which motion.

    a, b : arrays, shape (H,), complex        H motions
    src, dst : arrays, shape (N,), complex    N matches
    rotation, scale : arrays, shape (N,)      each match's own orientation change and size ratio
    anchor : array, shape (H,), complex, or None
        For a one-match hypothesis, the source point it came from: its angle and scale are only
        known to ``tol.angle`` / ``tol.scale``, so the allowed residual grows with the distance
        from the anchor.  None for refined motions (fixed tolerance).
    returns : array, shape (H, N), bool  (computed in blocks of hypotheses to bound the memory)

    The three tests in forms without an angle, a logarithm or a square root per element (the
    costly part of a localisation): the orientation and size as :func:`_shape_agrees` tests them,
    |residual| <= allowed on the squares; the residual only for the pairs whose orientation and
    size agree (most pairs' do not).
    """
    out = np.empty((len(a), len(src)), dtype=bool)
    shapes = MatchShapes.of(rotation, scale)
    for start in range(0, len(a), BLOCK):
        rows = slice(start, start + BLOCK)
        ab, bb = a[rows], b[rows]
        size = np.abs(ab)
        agree = _shape_agrees(ab / size, size, shapes, tol)
        h, n = np.nonzero(agree)
        allowed = tol.distance
        if anchor is not None:
            spread = size[h] * np.abs(src[n] - anchor[rows][h])
            allowed = allowed + spread * (np.sin(tol.angle) + tol.scale)
        residual = ab[h] * src[n] + bb[h] - dst[n]
        agree[h, n] = residual.real ** 2 + residual.imag ** 2 <= allowed ** 2
        out[rows] = agree
    return out


def motion_inliers(a: complex, b: complex, src: np.ndarray, dst: np.ndarray, shapes: MatchShapes,
                   tol: Tolerance) -> np.ndarray:
    """Which matches agree with the one refined motion (a, b): :func:`inlier_matrix`'s row for it
    (anchor None), with the matches' shapes computed once for the many motions of a refinement.

    src, dst : arrays, shape (N,), complex;  shapes : the N matches';  returns : array, shape (N,), bool
    """
    ab = np.array([a])
    size = np.abs(ab)
    residual = ab[0] * src + b - dst
    return _shape_agrees(ab / size, size, shapes, tol)[0] & \
        (residual.real ** 2 + residual.imag ** 2 <= tol.distance ** 2)


def count_inliers(inliers: np.ndarray, groups: np.ndarray | None = None) -> np.ndarray:
    """Inliers per motion, counting each group once.

    inliers : array, shape (H, N), bool
    groups : array, shape (N,), int, non-decreasing, or None (every match its own group)
        e.g. the model feature a candidate match belongs to: several candidates of one model
        feature count once.
    returns : array, shape (H,), int
    """
    if groups is None or len(groups) == 0:
        return inliers.sum(axis=1)
    starts = np.flatnonzero(np.r_[True, groups[1:] != groups[:-1]])
    return np.logical_or.reduceat(inliers, starts, axis=1).sum(axis=1)


def refine(h: int, candidates: np.ndarray, src: np.ndarray, dst: np.ndarray, rotation: np.ndarray,
           scale: np.ndarray, rigid: bool, tol: Tolerance) -> tuple[complex, complex, np.ndarray]:
    """Local optimisation of the motion proposed by match ``h``.

    Pairs the anchor match ``h`` with each of its ``candidates`` (its loose inliers); a pair fixes
    rotation and scale exactly, so a few wrong candidates cannot bias it.  The pair of least MSAC
    cost at ``tol.distance`` wins and is refined by weighted least squares on its inliers.

    h : index of the anchor match
    candidates : array, shape (N,), bool
    returns : (a, b, inliers (N,) bool) -- the final motion and its inliers at ``tol.distance``
    """
    a0, b0 = point_hypotheses(src[h:h + 1], dst[h:h + 1], rotation[h:h + 1],
                              np.ones(1) if rigid else scale[h:h + 1])
    partners = np.flatnonzero(candidates & (np.abs(src - src[h]) > 1e-12) & (np.abs(dst - dst[h]) > 1e-12))
    a = (dst[partners] - dst[h]) / (src[partners] - src[h])
    if rigid:
        a = a / np.abs(a)
    a = np.concatenate([a0, a])
    b = dst[h] - a * src[h]
    tight = inlier_matrix(a, b, src, dst, rotation, scale, None, tol)
    # MSAC: an inlier costs its squared residual, an outlier the squared tolerance, so among motions
    # with as many inliers the most precise one wins.
    residual = np.abs(a[:, None] * src[None, :] + b[:, None] - dst[None, :]) / tol.distance
    cost = np.where(tight, residual ** 2, 1.0).sum(axis=1)
    best = int(np.argmin(cost))
    return polish(complex(a[best]), complex(b[best]), tight[best], src, dst, rotation, scale, rigid, tol)


def polish(a: complex, b: complex, inliers: np.ndarray, src: np.ndarray, dst: np.ndarray, rotation: np.ndarray,
           scale: np.ndarray, rigid: bool, tol: Tolerance) -> tuple[complex, complex, np.ndarray]:
    """Alternate weighted least squares on the inliers and inlier selection at ``tol.distance``.

    inliers : array, shape (N,), bool   the starting inliers of the motion (a, b)
    returns : (a, b, inliers (N,) bool)
    """
    shapes = MatchShapes.of(rotation, scale)
    for fraction in CAUCHY_SCHEDULE:
        if inliers.sum() >= 2:
            # Cauchy weights, annealed: first every inlier pulls (away from a rough start), at the
            # end a match near the tolerance barely does.
            src_in, dst_in = src[inliers], dst[inliers]
            residual = np.abs(a * src_in + b - dst_in)
            weights = 1.0 / (1.0 + (residual / (fraction * tol.distance)) ** 2)
            a, b = fit_motion(src_in, dst_in, rigid, weights)
        inliers = motion_inliers(a, b, src, dst, shapes, tol)
    return a, b, inliers


def motion_clusters(src: np.ndarray, dst: np.ndarray, rotation: np.ndarray, scale: np.ndarray,
                    tol: Tolerance, min_size: int, rigid: bool = False) -> np.ndarray:
    """Split matches into groups that move together (sequential one-point RANSAC).

    Several objects move independently between two images; each group of matches explained by one
    motion is one object, and matches explained by none are wrong matches.

    src, dst : arrays, shape (N,), complex   matched positions in the two images
    rotation, scale : arrays, shape (N,)     keypoint orientation change and size ratio per match
    returns : labels : array, shape (N,), int   cluster of each match, -1 for rejected matches
    """
    n = len(src)
    labels = np.full(n, -1)
    if n == 0:
        return labels
    a, b = point_hypotheses(src, dst, rotation, np.ones(n) if rigid else scale)
    loose = inlier_matrix(a, b, src, dst, rotation, scale, src, tol)
    counts = loose.sum(axis=1)
    open_hypothesis = np.ones(n, dtype=bool)
    remaining = np.ones(n, dtype=bool)
    cluster = 0
    while True:
        scores = np.where(open_hypothesis & remaining, counts, -1)
        h = int(np.argmax(scores))
        if scores[h] < min_size:
            break
        open_hypothesis[h] = False
        _, _, members = refine(h, loose[h] & remaining, src, dst, rotation, scale, rigid, tol)
        members &= remaining
        if members.sum() < min_size:
            continue
        labels[members] = cluster
        remaining &= ~members
        counts -= loose[:, members].sum(axis=1)
        cluster += 1
    return labels
