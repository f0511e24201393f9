"""The smoothest path within TP-GMR's Gaussians (not in the paper; PbDlib tracks them by LQR).

TP-GMR's mean (eq. 24) blends the components active at each instant. Between the parts the
components of a path fitted to five demonstrations follow different demonstrations, so the mean
steps from one to the next: a zig-zag of ~1 cm that adds 10-60 % to the path's length on the
simulated tasks. The path kept is the one of least acceleration that stays within the Gaussians:

    x = argmin  sum_t (x_t - mu_t)^T S_t^-1 (x_t - mu_t)  +  sum_t |x''_t|^2 / a^2

with S_t the covariance of TP-GMR's Gaussian at t (eq. 18) and a (``accel_scale``, m/s^2) the
acceleration that costs as much as one standard deviation off the mean. Where the Gaussians are
tight (at the parts: under a millimetre) the path stays on the mean; where they are wide (between
the parts: centimetres) it is smoothed. One banded linear solve, (T x n) unknowns.

The budget is relative to the path's own motion (:func:`relative_accel_scale`): a path of length L
over a duration D has accelerations of the order L/D^2, so the same task demonstrated k times
faster has k^2 larger ones (an absolute budget smoothed fast demonstrations far more:
docs/learning.md). The budget ``a`` is given at the simulator's pace, L/D^2 = ``REFERENCE_ACCEL``
(about 1 m in 11 s), and scaled by the path's own L/D^2.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
from scipy import linalg

from tplfd.errors import InputError
from tplfd.learn import checks


def _second_difference_weights(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The weights (3 arrays (T-2,)) of x_i, x_{i+1}, x_{i+2} in the estimate of x''(t_{i+1})."""
    h = np.diff(t)
    left, right = h[:-1], h[1:]
    span = left + right
    return 2 / (left * span), -2 / (left * right), 2 / (right * span)


def second_derivative(t: np.ndarray) -> sparse.csr_matrix:
    """Divided differences of second order on the instants t, shape (T-2, T): row i estimates x''(t_{i+1})."""
    return sparse.diags(list(_second_difference_weights(t)), [0, 1, 2],
                        shape=(t.size - 2, t.size), format="csr")


def _roughness_bands(t: np.ndarray) -> list[np.ndarray]:
    """The diagonals 0, 1, 2 (lengths T, T-1, T-2) of D^T D, D = second_derivative(t)."""
    d0, d1, d2 = _second_difference_weights(t)
    main, first = np.zeros(t.size), np.zeros(t.size - 1)
    main[:-2] += d0**2
    main[1:-1] += d1**2
    main[2:] += d2**2
    first[:-1] += d0 * d1
    first[1:] += d1 * d2
    return [main, first, d0 * d2]


REFERENCE_ACCEL = 0.5 / 60.0   # m/s^2, L/D^2 of a path at the simulator's pace (1 m in ~11 s)


def relative_accel_scale(t: np.ndarray, points: np.ndarray, budget: float) -> float:
    """The acceleration scale of a path for ``budget`` (m/s^2 at the simulator's pace): ``budget``
    times its own L/D^2 over ``REFERENCE_ACCEL``; a path k times faster gets k^2 times more.

    t : (T,) times;  points : (T, n) positions (the spatial columns)
    """
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    duration = float(t[-1] - t[0])
    if not (length > 0 and duration > 0):
        return budget
    return budget * (length / duration**2) / REFERENCE_ACCEL


def smoothest_path(mu: np.ndarray, sigma: np.ndarray, t: np.ndarray, accel_scale: float,
                   n_spatial: int = 3) -> np.ndarray:
    """The path of least acceleration within the Gaussians N(mu_t, sigma_t) (module docstring).

    Parameters
    ----------
    mu : ndarray, shape (T, D)
        TP-GMR's mean, m (and the gripper).
    sigma : ndarray, shape (T, D, D)
        TP-GMR's covariance.
    t : ndarray, shape (T,)
        Times, s, strictly increasing.
    accel_scale : float
        m/s^2 > 0: the acceleration that costs as much as one standard deviation off the mean;
        larger keeps closer to ``mu``.
    n_spatial : int
        The first columns smoothed (x, y, z); the others (the gripper) are returned as given.

    Returns
    -------
    ndarray, shape (T, D)
        The smoothed path (``mu`` itself, copied, when T < 3).

    Raises
    ------
    InputError
        If the shapes disagree, a value is not finite, ``t`` does not increase, or
        ``accel_scale`` or ``n_spatial`` is out of range.
    """
    mu = checks.finite_array("mu", mu, ndim=2)
    sigma = checks.finite_array("sigma", sigma, ndim=3)
    t = checks.finite_array("t", t, ndim=1)
    n_points, dim = mu.shape
    if sigma.shape != (n_points, dim, dim) or t.shape != (n_points,):
        raise InputError(f"mu {mu.shape}, sigma {sigma.shape} and t {t.shape} must be (T, D), (T, D, D), (T,)")
    if not 1 <= n_spatial <= dim:
        raise InputError(f"n_spatial must be in [1, {dim}], got {n_spatial}")
    if not (np.isfinite(accel_scale) and accel_scale > 0):
        raise InputError(f"accel_scale must be a finite number > 0 (m/s^2), got {accel_scale!r}")
    if n_points < 3:
        return mu.copy()
    if np.any(np.diff(t) <= 0):
        raise InputError("t must be strictly increasing")
    precision = np.linalg.inv(sigma[:, :n_spatial, :n_spatial])           # (T, n, n)
    # The normal equations (P + kron(D^T D, I_n) / a^2) x = P mu, unknowns ordered (t, dim): a
    # symmetric positive definite band matrix of half-width 2n, stored as scipy's upper band form
    # (row u - k holds the k-th superdiagonal) and solved by a banded Cholesky factorisation.
    n, u = n_spatial, 2 * n_spatial
    bands = np.zeros((u + 1, n_points * n))
    for k in range(n):                           # the precisions: block diagonal, offsets < n
        bands[u - k].reshape(n_points, n)[:, k:] += precision[:, np.arange(n - k), np.arange(k, n)]
    for m, diagonal in enumerate(_roughness_bands(t)):   # D^T D's diagonal m at offset m n
        bands[u - m * n, m * n:] += np.repeat(diagonal, n) / accel_scale**2
    rhs = (precision @ mu[:, :n_spatial, None]).ravel()
    smooth = linalg.solveh_banded(bands, rhs).reshape(n_points, n_spatial)
    out = mu.copy()
    out[:, :n_spatial] = smooth
    return out
