"""Ring Gaussians for orientation-less frames (section 3.5, ref. [33] El Zaatari et al.).

Formulation implemented here.  A frame without an orientation (a hand: its detector gives a box,
not a direction) says where the path is only by *how far* it is from the frame, not in which
direction. Seen from such a frame, a path point (t, x, y, z, g, ...) is modelled by

    (t, r, z, g, ...)   with   r = ||(x, y)||,  (x, y) = the table-plane part of A^-1 (p - b),

so the frame's Gaussians are rings in the table plane (a Gaussian over the radius r, rotated about
the frame's origin) and ordinary Gaussians in time, height and gripper. EM treats these D columns
like an oriented frame's 1+D columns (em.py), so the mixture stays one model with shared
responsibilities. Besides, each component keeps the circular mean direction phi_k of its
points around the frame (weighted by the responsibilities); it is not used in EM.

Before TP-GMR (section 3.7) the ring is turned into a normal Gaussian. GMR on t gives, per t, a
Gaussian over (r, z, g, ...) with mean (r_hat, q) and covariance S. The ring is cut at the direction
u (unit vector in the frame's table plane) where the other frames put the path:

    u = direction of A_s^-1 (m_o(t) - b_s) in the plane, m_o(t) the product of the *oriented* frames'
        Gaussians at t (when the frames used include oriented ones and m_o is off the origin);
    u = (cos phi(t), sin phi(t)) otherwise, phi(t) the GMR-weighted circular mean of the phi_k.

With v the unit vector perpendicular to u, the normal Gaussian in the frame's coordinates is

    mean  = (r_hat u, q)
    cov   = S_rr u u^T + (r_hat^2 + S_rr) v v^T     in the plane,
            u S_rq                                  between the plane and (z, g, ...),
            S_qq                                    for (z, g, ...),

a local, linear approximation of the ring around the point nearest to where the other frames want
the path: tight across the ring (the learnt spread of the distance), loose along it (one radius),
so the ring frame corrects the distance to the hand but lets the other frames choose the
direction. It is then moved by the frame's (A, b) like any other frame's Gaussian.
"""

from __future__ import annotations

import numpy as np


def component_bearings(bearings: np.ndarray, resp: np.ndarray) -> np.ndarray:
    """Circular mean direction of each component's points around each ring frame.

    bearings : array, shape (R, N), radians;  resp : array, shape (K, N)
    Returns array, shape (R, K), radians.
    """
    c = np.einsum("kn,rn->rk", resp, np.cos(bearings))
    s = np.einsum("kn,rn->rk", resp, np.sin(bearings))
    return np.arctan2(s, c)


def mixed_bearing(h: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """GMR-weighted circular mean direction.  h : (R, K, T), phi : (R, K) -> array, shape (R, T)."""
    c = np.einsum("rkt,rk->rt", h, np.cos(phi))
    s = np.einsum("rkt,rk->rt", h, np.sin(phi))
    return np.arctan2(s, c)


def to_normal(mu: np.ndarray, sigma: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cut the ring at direction u and return a normal Gaussian in the frame's coordinates.

    mu : array, shape (R, T, D-1), columns (r, z, g, ...);  sigma : array, shape (R, T, D-1, D-1)
    u : array, shape (R, T, 2), unit vectors in the frame's table plane.
    Returns (mu (R, T, D), sigma (R, T, D, D)), columns (x, y, z, g, ...).
    """
    r_hat, q = mu[..., 0], mu[..., 1:]
    s_rr, s_rq, s_qq = sigma[..., 0, 0], sigma[..., 0, 1:], sigma[..., 1:, 1:]
    v = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    d = mu.shape[-1] + 1
    out_mu = np.concatenate([r_hat[..., None] * u, q], axis=-1)
    out_sigma = np.empty((*mu.shape[:-1], d, d))
    out_sigma[..., :2, :2] = (s_rr[..., None, None] * np.einsum("...i,...j->...ij", u, u)
                              + (r_hat**2 + s_rr)[..., None, None] * np.einsum("...i,...j->...ij", v, v))
    out_sigma[..., :2, 2:] = np.einsum("...i,...j->...ij", u, s_rq)
    out_sigma[..., 2:, :2] = np.swapaxes(out_sigma[..., :2, 2:], -1, -2)
    out_sigma[..., 2:, 2:] = s_qq
    return out_mu, out_sigma
