"""Batched Gaussian densities and the product of Gaussians, in the log domain where it matters."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Centred:
    """Points centred on their mean per frame, and their outer products (reused over EM's steps).

    centre : (P, 1, d);  X : (P, N, d), the points minus the centre;  outer : (P, N, d*d), x x^T flattened;
    stacked : (P*(d*d + d), N), every frame's outer products and points, one column per point
    """

    centre: np.ndarray
    X: np.ndarray
    outer: np.ndarray
    stacked: np.ndarray

    @classmethod
    def of(cls, X: np.ndarray) -> "Centred":
        """X : (P, N, d)."""
        centre = X.mean(axis=1, keepdims=True)
        Xc = X - centre
        outer = (Xc[..., :, None] * Xc[..., None, :]).reshape(*X.shape[:-1], X.shape[-1] ** 2)
        stacked = np.concatenate([outer, Xc], axis=-1).transpose(0, 2, 1).reshape(-1, X.shape[1])
        return cls(centre, Xc, outer, np.ascontiguousarray(stacked))


def log_density(X: np.ndarray, mu: np.ndarray, sigma: np.ndarray, centred: Centred | None = None) -> np.ndarray:
    """Log of eq. 9 summed over the frames: sum_p log N(x_n^(p) | mu_k^(p), Sigma_k^(p)), each
    component's log of the product over the frames (eq. 10's product, without the prior).

    X : array, shape (P, N, d);  mu : array, shape (P, K, d);  sigma : array, shape (P, K, d, d)
    centred : ``Centred.of(X)``, if at hand
    Returns array, shape (K, N).
    The Mahalanobis term (x - mu)^T Sigma^-1 (x - mu) is expanded into x^T Sigma^-1 x - 2 mu^T Sigma^-1 x
    + mu^T Sigma^-1 mu, so all frames' terms are one matrix product with the points' outer products
    ((K, P*(d*d + d)) @ (P*(d*d + d), N)) instead of a (P, K, N, d) array of differences. The points
    are centred on their mean first (the same Gaussians, shifted), which keeps the expansion's
    cancellation near the rounding of the centred values.
    """
    n_frames, k, d = mu.shape
    c = centred if centred is not None else Centred.of(X)
    mc = mu - c.centre
    L = np.linalg.cholesky(sigma)                                    # (P, K, d, d)
    L_inv = np.linalg.inv(L)                                         # triangular, d x d
    precision = np.swapaxes(L_inv, -1, -2) @ L_inv                   # Sigma^-1 = L^-T L^-1
    lin = (precision @ mc[..., None])[..., 0]                        # Sigma^-1 mu : (P, K, d)
    coef = np.concatenate([-0.5 * precision.reshape(n_frames, k, d * d), lin], axis=-1)   # (P, K, d*d + d)
    log_det = 2.0 * np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1)   # (P, K)
    const = -0.5 * ((mc * lin).sum(-1) + log_det + d * np.log(2.0 * np.pi)).sum(0)   # (K,)
    return coef.transpose(1, 0, 2).reshape(k, -1) @ c.stacked + const[:, None]


def log_density_1d(x: np.ndarray, mu: np.ndarray, var: np.ndarray) -> np.ndarray:
    """Log density of scalar Gaussians.  x : (T,), mu, var : (P, K) -> array, shape (P, K, T)."""
    diff = x[None, None, :] - mu[..., None]
    return -0.5 * (diff**2 / var[..., None] + np.log(2.0 * np.pi * var[..., None]))


def product(mu: np.ndarray, precision: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Product of Gaussians over the leading axis (TP-GMR's fusion of frames, section 3.7).

    mu : array, shape (Q, T, D);  precision : array, shape (Q, T, D, D)
    Returns (mu (T, D), sigma (T, D, D)) with sigma = (sum_q precision_q)^-1 and
    mu = sigma @ sum_q precision_q mu_q.
    """
    sigma = np.linalg.inv(precision.sum(0))
    weighted = np.einsum("qtij,qtj->ti", precision, mu)
    return np.einsum("tij,tj->ti", sigma, weighted), sigma


def student_t_weights(mu: np.ndarray, precision: np.ndarray, dof: float, iterations: int = 20,
                      tol: float = 1e-3) -> np.ndarray:
    """Weights of the frames in a product of Student-t experts, by iteratively reweighted products.

    Each frame's Gaussian N(mu_q, precision_q^-1) is read as a Student-t with ``dof`` degrees of
    freedom (the predictive of a Gaussian estimated from few demonstrations). The most likely
    point x of the product of those Student-t solves x = (sum_q w_q P_q)^-1 sum_q w_q P_q mu_q with
    w_q = (dof + D) / (dof + d_q^2), d_q^2 = (x - mu_q)^T P_q (x - mu_q): a frame whose Gaussian
    is far from where the other frames put the point loses weight instead of pulling it away.
    The iteration starts from the plain product (all w = 1) and stops when no weight changes by
    more than ``tol`` of itself, or after ``iterations`` (where two frames disagree by many standard
    deviations it converges slowly; why 20 is enough: docs/learning.md).

    mu : array, shape (Q, T, D);  precision : array, shape (Q, T, D, D);  dof : float > 0
    Returns w : array, shape (Q, T), each in (0, (dof + D) / dof].
    """
    dim = mu.shape[-1]
    w = np.ones(mu.shape[:2])
    pulled = (precision @ mu[..., None])[..., 0]                        # P_q mu_q, (Q, T, D)
    for _ in range(iterations):
        # the mean of product(mu, w P), by a solve: the covariance is not needed here
        x = np.linalg.solve(np.einsum("qt,qtij->tij", w, precision),
                            np.einsum("qt,qti->ti", w, pulled)[..., None])[..., 0]
        diff = mu - x
        # two-operand einsums (a batched matmul of 4 x 4 by 4 x 1 costs more; 12 % of an iteration)
        maha = np.einsum("qti,qti->qt", diff, np.einsum("qtij,qtj->qti", precision, diff))   # (Q, T)
        new = (dof + dim) / (dof + maha)
        done = (np.abs(new - w) / new).max() < tol
        w = new
        if done:
            break
    return w
