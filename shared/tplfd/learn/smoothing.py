"""The smoothest path within TP-GMR's Gaussians (not in the paper; PbDlib tracks them by LQR).

TP-GMR's mean (eq. 24) blends the components active at each instant. Between the parts the
components of a path fitted to five demonstrations follow different demonstrations, so the mean
steps from one to the next: a zig-zag of ~1 cm that adds 10-60 % to the path's length on the
simulated tasks. The path kept is the one of least acceleration that stays within the Gaussians:

    x = argmin  sum_t (x_t - mu_t)^T S_t^-1 (x_t - mu_t)  +  sum_t |x''_t|^2 / a^2

with S_t the covariance of TP-GMR's Gaussian at t (eq. 18) and a (``accel_scale``, m/s^2) the
acceleration that costs as much as one standard deviation off the mean. Where the Gaussians are
tight (at the parts: under a millimetre) the path stays on the mean; where they are wide (between
the parts: centimetres) it is smoothed. One sparse linear solve, (T x n) unknowns.

The budget is relative to the path's own motion (:func:`relative_accel_scale`): a path of length L
over a duration D has accelerations of the order L/D^2, so the same task demonstrated k times
faster has k^2 larger ones (an absolute budget smoothed fast demonstrations far more:
docs/learning.md). The budget ``a`` is given at the simulator's pace, L/D^2 = ``REFERENCE_ACCEL``
(about 1 m in 11 s), and scaled by the path's own L/D^2.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

from tplfd.errors import InputError
from tplfd.learn import checks


def second_derivative(t: np.ndarray) -> sparse.csr_matrix:
    """Divided differences of second order on the instants t, shape (T-2, T): row i estimates x''(t_{i+1})."""
    h = np.diff(t)
    left, right = h[:-1], h[1:]
    span = left + right
    return sparse.diags([2 / (left * span), -2 / (left * right), 2 / (right * span)], [0, 1, 2],
                        shape=(t.size - 2, t.size), format="csr")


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
    # block diagonal of the T precisions, built at once (sparse.block_diag loops over the blocks)
    fit = sparse.bsr_matrix((precision, np.arange(n_points), np.arange(n_points + 1)),
                            shape=(n_points * n_spatial, n_points * n_spatial)).tocsr()
    curvature = second_derivative(t)
    roughness = sparse.kron(curvature.T @ curvature, sparse.identity(n_spatial)) / accel_scale**2
    rhs = np.einsum("tij,tj->ti", precision, mu[:, :n_spatial]).ravel()
    smooth = sparse_linalg.spsolve((fit + roughness).tocsc(), rhs).reshape(n_points, n_spatial)
    out = mu.copy()
    out[:, :n_spatial] = smooth
    return out
