"""EM for a task-parameterised GMM (section 3.5; Calinon's tutorial, PbDlib's EM_tensorGMM).

One mixture of K components with per-frame means and covariances. The frames come in blocks of
equal dimension (oriented frames: 1+D columns; ring frames: D columns, see tpgmm.py), each block
vectorised over its frames and the components; a point's likelihood under component k is
prior_k * prod_frames N(x^(p) | mu_k^(p), Sigma_k^(p)), computed in the log domain so that many frames
do not underflow.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from tplfd.errors import InputError
from tplfd.learn.config import GMMConfig
from tplfd.learn.gaussian import Centred, log_density

Progress = Callable[[int, int, str], None]


@dataclasses.dataclass
class Mixture:
    """Parameters of a TP-GMM.

    priors : array, shape (K,)
    mu : list of arrays, one per block, shape (P_b, K, d_b)
    sigma : list of arrays, one per block, shape (P_b, K, d_b, d_b)
    """

    priors: np.ndarray
    mu: list[np.ndarray]
    sigma: list[np.ndarray]


@dataclasses.dataclass(frozen=True)
class FitReport:
    """What EM did.

    ``reg`` on the covariances makes the M-step a regularised one, so the log-likelihood may fall
    a little at the very last step near convergence (docs/learning.md).

    Parameters
    ----------
    converged : bool
        Whether the average log-likelihood grew by less than ``tol`` before ``max_steps``.
    n_steps : int
        EM steps run.
    log_likelihood : ndarray, shape (n_steps,)
        Entry n is the average log-likelihood of the data under the parameters before the n-th
        M-step (PbDlib's convention).
    n_components : int
        K of the fitted mixture.
    bic : dict of int to float
        K -> BIC of every K tried, filled when K was chosen automatically.
    """

    converged: bool
    n_steps: int
    log_likelihood: np.ndarray
    n_components: int
    bic: dict[int, float] = dataclasses.field(default_factory=dict)


def _regularise(sigma: np.ndarray, reg: float) -> np.ndarray:
    d = sigma.shape[-1]
    return sigma + reg * np.eye(d)


def _weighted_scatter(X: np.ndarray, mu: np.ndarray, weights: np.ndarray,
                      centred: Centred | None = None) -> np.ndarray:
    """sum_n w_kn (x_n - mu_k)(x_n - mu_k)^T per frame.  X (P, N, d), mu (P, K, d), weights (K, N),
    centred: ``Centred.of(X)`` if at hand -> array, shape (P, K, d, d).

    Expanded as S2 - s1 mu^T - mu s1^T + w mu mu^T with S2 = sum_n w_kn x_n x_n^T, s1 = sum_n w_kn x_n
    and w = sum_n w_kn: two matrix products over the points ((K, N) @ (N, d*d)) instead of a
    (P, K, N, d) array of differences; the points are centred on their mean first (the scatter does
    not change), which keeps the cancellation near the rounding of the centred values.
    """
    c = centred if centred is not None else Centred.of(X)
    mc = mu - c.centre
    s2 = (weights @ c.outer).reshape(*mc.shape, X.shape[-1])             # (P, K, d, d)
    s1 = weights @ c.X                                                   # (P, K, d)
    cross = s1[..., :, None] * mc[..., None, :]
    scatter = s2 - cross - np.swapaxes(cross, -1, -2) + weights.sum(1)[None, :, None, None] * (
        mc[..., :, None] * mc[..., None, :])
    return 0.5 * (scatter + np.swapaxes(scatter, -1, -2))             # symmetric to the last bit


def init_time_based(blocks: Sequence[np.ndarray], t: np.ndarray, n_components: int,
                    reg: float) -> Mixture:
    """PbDlib's time-based initialisation (init_tensorGMM_timeBased).

    blocks : arrays, shape (P_b, N, d_b);  t : array, shape (N,), the time of each point.
    K equal bins [t_i, t_i+1) between min(t) and max(t) (the very last sample falls in no bin);
    per bin the mean and the N-1 sample covariance + reg I of every frame; priors = bin counts.
    """
    edges = np.linspace(t.min(), t.max(), n_components + 1)
    members = (t[None, :] >= edges[:-1, None]) & (t[None, :] < edges[1:, None])   # (K, N)
    counts = members.sum(1)
    if np.any(counts < 2):
        raise InputError(f"n_components={n_components} is too many for the time-based "
                         f"initialisation: a time bin holds {int(counts.min())} point(s) (need >= 2)")
    weights = members / counts[:, None]
    mus, sigmas = [], []
    for X in blocks:
        mu = weights @ X
        scatter = _weighted_scatter(X, mu, members.astype(float))
        mus.append(mu)
        sigmas.append(_regularise(scatter / (counts - 1)[None, :, None, None], reg))
    return Mixture(counts / counts.sum(), mus, sigmas)


def log_joint(blocks: Sequence[np.ndarray], mix: Mixture,
              centred: Sequence[Centred] | None = None) -> np.ndarray:
    """log(prior_k * prod_p N(x_n^(p) | mu_k^(p), Sigma_k^(p))), shape (K, N) (eqs. 9-10).
    centred : ``Centred.of`` every block, if at hand (fit_em computes them once)."""
    out = np.log(mix.priors)[:, None]
    for X, mu, sigma, c in zip(blocks, mix.mu, mix.sigma, centred or [None] * len(blocks)):
        out = out + log_density(X, mu, sigma, c)
    return out


def e_step(blocks: Sequence[np.ndarray], mix: Mixture,
           centred: Sequence[Centred] | None = None) -> tuple[np.ndarray, float]:
    """Responsibilities, shape (K, N), and the average log-likelihood mean_n log sum_k L_k(n)."""
    log_l = log_joint(blocks, mix, centred)
    top = log_l.max(axis=0)                  # log-sum-exp over K (scipy's costs more than the step)
    resp = np.exp(log_l - top)
    total = resp.sum(axis=0)
    return resp / total, float((np.log(total) + top).mean())


def m_step(blocks: Sequence[np.ndarray], resp: np.ndarray, reg: float,
           centred: Sequence[Centred] | None = None) -> Mixture:
    """Priors, means and covariances weighted by the responsibilities, + reg I on every covariance."""
    totals = resp.sum(1)
    weights = resp / np.maximum(totals, np.finfo(float).tiny)[:, None]
    mus, sigmas = [], []
    for X, c in zip(blocks, centred or [None] * len(blocks)):
        mu = weights @ X                                                 # (P, K, d)
        mus.append(mu)
        sigmas.append(_regularise(_weighted_scatter(X, mu, weights, c), reg))
    return Mixture(totals / resp.shape[1], mus, sigmas)


def extend_by_regression(mu: np.ndarray, sigma: np.ndarray, X: np.ndarray, Y: np.ndarray,
                         resp: np.ndarray, reg: float) -> tuple[np.ndarray, np.ndarray]:
    """A block's Gaussians N(mu, sigma) on columns X extended by columns Y, without changing them.

    Per frame and component, Y is regressed on X over the points weighted by the responsibilities,
    Y = W X + c + e with e ~ N(0, S) (weighted least squares); the joint Gaussian of (X, Y) is the
    given N(mu, sigma) on X and that conditional: mu_Y = c + W mu, Sigma_YX = W sigma,
    Sigma_YY = W sigma W^T + S + reg I. It is positive definite whenever sigma is, its X marginal
    is exactly N(mu, sigma), and with mu, sigma the M-step's of the same responsibilities it is the
    M-step on (X, Y) itself.

    mu : (P, K, d);  sigma : (P, K, d, d);  X : (P, N, d);  Y : (P, N, e);  resp : (K, N)
    returns mu : (P, K, d + e), sigma : (P, K, d + e, d + e)
    """
    weights = resp / np.maximum(resp.sum(1), np.finfo(float).tiny)[:, None]
    d = X.shape[-1]
    Z = np.concatenate([X, Y], axis=-1)                                  # (P, N, d + e)
    mz = weights @ Z
    scatter = _weighted_scatter(Z, mz, weights)                          # (P, K, d + e, d + e)
    mx, my = mz[..., :d], mz[..., d:]
    cxx = _regularise(scatter[..., :d, :d], reg)
    cxy = scatter[..., :d, d:]                                           # (P, K, d, e)
    cyy = scatter[..., d:, d:]
    gain = np.swapaxes(np.linalg.solve(cxx, cxy), -1, -2)               # W : (P, K, e, d)
    residual = _regularise(cyy - gain @ cxy, reg)                      # S + reg I
    mu_y = my + np.einsum("pked,pkd->pke", gain, mu - mx)
    sigma_yx = gain @ sigma
    sigma_yy = sigma_yx @ np.swapaxes(gain, -1, -2) + residual
    top = np.concatenate([sigma, np.swapaxes(sigma_yx, -1, -2)], axis=-1)
    bottom = np.concatenate([sigma_yx, sigma_yy], axis=-1)
    return np.concatenate([mu, mu_y], axis=-1), np.concatenate([top, bottom], axis=-2)


def fit_em(blocks: Sequence[np.ndarray], t: np.ndarray, n_components: int, config: GMMConfig,
           progress: Progress | None = None) -> tuple[Mixture, FitReport]:
    """Time-based initialisation, then EM until the log-likelihood gain is below ``config.tol``.

    Stops at step n (from 1) when n > min_steps, n >= 2 (a gain needs two steps) and
    LL(n) - LL(n-1) < tol (converged), or at n = max_steps - 1 like PbDlib (not converged).
    """
    mix = init_time_based(blocks, t, n_components, config.reg)
    history: list[float] = []
    converged = False
    last = config.max_steps - 1
    centred = [Centred.of(X) for X in blocks]
    for step in range(1, last + 1):
        resp, ll = e_step(blocks, mix, centred)
        mix = m_step(blocks, resp, config.reg, centred)
        history.append(ll)
        if progress is not None:
            progress(step, last, f"EM K={n_components} step {step}: log-likelihood {ll:.6g}")
        if step > max(config.min_steps, 1) and history[-1] - history[-2] < config.tol:
            converged = True
            break
    return mix, FitReport(converged, len(history), np.asarray(history), n_components)


def n_parameters(mix: Mixture) -> int:
    """Free parameters: K-1 priors, and per frame and component a mean and a symmetric covariance."""
    k = mix.priors.size
    per_component = sum(m.shape[0] * (m.shape[-1] + m.shape[-1] * (m.shape[-1] + 1) // 2)
                        for m in mix.mu)
    return k - 1 + k * per_component


def bic(blocks: Sequence[np.ndarray], mix: Mixture) -> float:
    """Bayesian information criterion -2 log L + n_params log N of the fitted mixture."""
    n = blocks[0].shape[1]
    _, ll = e_step(blocks, mix)
    return -2.0 * ll * n + n_parameters(mix) * np.log(n)
