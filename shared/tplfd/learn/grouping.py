"""Grouping redundant frames (section 3.4, Algorithm 1), vectorised over all pairs.

For every pair (j, k), across the M demonstrations: the distance Delta b (eq. 1) and the relative
angle Delta alpha (eq. 2); the pair is redundant (eq. 7) when both are nearly constant:

    sigma(Delta b) / mu(Delta b) < eps        (eqs. 3-4, as in the paper)
    sigma_c(Delta alpha) / max(|mu_c(Delta alpha)|, angle_floor) < eps

The angle test departs from the paper's sigma/mu in two ways, both needed for a sound test:
- angles wrap at +-pi: mu_c is the circular mean atan2(mean sin, mean cos) and sigma_c the RMS of
  the wrapped deviations wrap(Delta alpha_m - mu_c) (eq. 6 with the wrapped difference). Where the
  angles do not straddle +-pi these equal the paper's eqs. 5-6 exactly;
- a mean relative angle near 0 (features of one rigid object that share an orientation) makes the
  paper's sigma/mu explode, so such features were never grouped; dividing by
  max(|mu_c|, angle_floor) (1 rad by default) keeps the paper's ratio wherever |mu_c| >= angle_floor
  and asks sigma_c < eps * angle_floor (0.05 rad, ~3 degrees, at eps = 0.05) below it.
Coincident frames (mean distance 0) are redundant as far as the distance goes.

Redundant pairs form the redundancy matrix obj (eq. 8); objects are its connected components; the
lead frame of an object is its most confident frame; eps grows by ``step`` until there are at most
``maxlead`` lead frames (steps 7-8). The number of leads falls as eps grows, so the first eps
eps + n * step that is small enough is found by bisection over n, with the same answer as the
paper's loop.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import connected_components

from tplfd.errors import InputError
from tplfd.learn import checks
from tplfd.learn.config import GroupingConfig


def redundancy_ratios(pos: np.ndarray, ang: np.ndarray, angle_floor: float = 1.0) -> np.ndarray:
    """max(distance ratio, angle ratio) of every pair of frames (eqs. 1-6).

    A pair is redundant when its ratio is below eps (eq. 7).

    Parameters
    ----------
    pos : ndarray, shape (M, P, 2)
        Frame origins in each demonstration, m.
    ang : ndarray, shape (M, P)
        Frame orientations, rad.
    angle_floor : float
        rad; the angle test divides by max(|mean relative angle|, angle_floor).

    Returns
    -------
    ndarray, shape (P, P)
        Symmetric, 0 on the diagonal.
    """
    x, y = pos[..., 0], pos[..., 1]
    delta_b = np.hypot(x[:, :, None] - x[:, None, :], y[:, :, None] - y[:, None, :])   # eq. 1: (M, P, P)
    mu_b, sigma_b = delta_b.mean(0), delta_b.std(0)                                # eqs. 3-4
    # distances are >= 0, so sigma <= sqrt(M) mu: a zero mean means coincident frames, ratio 0
    ratio_b = sigma_b / np.maximum(mu_b, 1e-12)
    delta_a = ang[:, :, None] - ang[:, None, :]                                    # eq. 2
    c, s = np.cos(ang), np.sin(ang)                # mean sin/cos of a_j - a_k by the angle sums
    mean_sin = (s.T @ c - c.T @ s) / len(ang)
    mean_cos = (c.T @ c + s.T @ s) / len(ang)
    mu_a = np.arctan2(mean_sin, mean_cos)                                          # circular eq. 5
    dev = np.mod(delta_a - mu_a + np.pi, 2.0 * np.pi) - np.pi                       # wrapped deviation
    sigma_a = np.sqrt((dev**2).mean(0))                                            # circular eq. 6
    ratio_a = sigma_a / np.maximum(np.abs(mu_a), angle_floor)
    ratio = np.maximum(ratio_b, ratio_a)
    np.fill_diagonal(ratio, 0.0)
    return ratio


def _groups(ratio: np.ndarray, eps: float, conf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Objects (connected components of ratio < eps) and their most confident frames."""
    n_groups, labels = connected_components(ratio < eps, directed=False)
    order = np.lexsort((-conf, labels))                 # by group, most confident first
    first = np.r_[True, labels[order][1:] != labels[order][:-1]]
    return labels, order[first]


def group_redundant(pos, ang, conf, eps: float = 0.05, step: float = 0.01, maxlead: int = 25,
                    config: GroupingConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 1: group the frames of rigid objects and pick one lead frame per object.

    Parameters
    ----------
    pos : ndarray, shape (M, P, 2)
        Frame origins in each demonstration, m; M >= 2.
    ang : ndarray, shape (M, P)
        Frame orientations, rad.
    conf : ndarray, shape (P,)
        Detection confidence of each frame.
    eps, step, maxlead : float, float, int
        Algorithm 1's threshold, its increment and the most lead frames; ignored when
        ``config`` is given.
    config : GroupingConfig or None
        All of them and ``angle_floor``; None: ``GroupingConfig(eps, step, maxlead)``.

    Returns
    -------
    labels : ndarray of int, shape (P,)
        The object of each frame, 0..G-1.
    leads : ndarray of int, shape (G,)
        ``leads[g]``: the most confident frame of object g.

    Raises
    ------
    InputError
        If the shapes disagree, a value is not finite or there are fewer than 2 demonstrations.
    """
    config = config if config is not None else GroupingConfig(eps=eps, step=step, maxlead=maxlead)
    pos = checks.finite_array("pos", pos, ndim=3)
    ang = checks.finite_array("ang", ang, ndim=2)
    conf = checks.finite_array("conf", conf, ndim=1)
    n_demos, n_frames = ang.shape
    if pos.shape != (n_demos, n_frames, 2) or conf.shape != (n_frames,):
        raise InputError(f"pos must have shape (M, P, 2), ang (M, P) and conf (P,); got pos "
                         f"{pos.shape}, ang {ang.shape}, conf {conf.shape}")
    if n_demos < 2:
        raise InputError(f"pos/ang must hold at least 2 demonstrations, got {n_demos}")
    ratio = redundancy_ratios(pos, ang, config.angle_floor)

    def eps_at(n: int) -> float:
        return config.eps + n * config.step

    # at eps_at(n_all) every pair is redundant: one object, at most maxlead leads
    n_all = int(np.ceil(max(ratio.max() - config.eps, 0.0) / config.step)) + 1
    lo, hi = -1, n_all                  # invariant: too many leads at lo (or lo = -1), few enough at hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if len(_groups(ratio, eps_at(mid), conf)[1]) <= config.maxlead:
            hi = mid
        else:
            lo = mid
    return _groups(ratio, eps_at(hi), conf)
