"""GMR on time for every frame at once (section 3.7, eqs. 17-24), batched over frames and t."""

from __future__ import annotations

import numpy as np
from scipy.special import softmax

from tplfd.learn.gaussian import log_density_1d


def activations(priors: np.ndarray, mu: np.ndarray, sigma: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Mixture weights alpha_k(t) of eq. 23 for every frame.

    priors : (K,);  mu : (P, K, d);  sigma : (P, K, d, d), time first;  t : (T,)
    Returns array, shape (P, K, T), summing to 1 over K.
    """
    log_h = np.log(priors)[None, :, None] + log_density_1d(t, mu[..., 0], sigma[..., 0, 0])
    return softmax(log_h, axis=1)


def condition_on_time(priors: np.ndarray, mu: np.ndarray, sigma: np.ndarray, t: np.ndarray,
                      reg: float) -> tuple[np.ndarray, np.ndarray]:
    """GMR of the outputs (columns 1:) on time (column 0), per frame.

    priors : (K,);  mu : (P, K, d);  sigma : (P, K, d, d);  t : (T,)
    Returns mu_out : (P, T, d-1) = sum_k alpha_k(t) m_k(t)  (eqs. 19, 24) and
    sigma_out : (P, T, d-1, d-1) = sum_k alpha_k (cov_k + m_k m_k^T) - mu mu^T + reg I  (eq. 20 and
    the mixture's second moment), as PbDlib computes it.
    """
    h = activations(priors, mu, sigma, t)                              # (P, K, T)
    s_tt = sigma[..., 0, 0]                                           # (P, K)
    gain = sigma[..., 1:, 0] / s_tt[..., None]                        # (P, K, d-1)
    dt = t[None, None, :] - mu[..., 0, None]                          # (P, K, T)
    m = mu[..., None, 1:] + gain[..., None, :] * dt[..., None]        # eq. 19: (P, K, T, d-1)
    cov = sigma[..., 1:, 1:] - np.einsum("pki,pkj->pkij", gain, sigma[..., 0, 1:])   # eq. 20
    mu_out = np.einsum("pkt,pkti->pti", h, m)                         # eq. 24
    second = (np.einsum("pkt,pkij->ptij", h, cov)
              + np.einsum("pkt,pkti,pktj->ptij", h, m, m))
    sigma_out = second - np.einsum("pti,ptj->ptij", mu_out, mu_out) + reg * np.eye(mu.shape[-1] - 1)
    return mu_out, sigma_out
