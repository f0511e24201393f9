"""Task parameters (frames): planar frames from poses, and data seen from every frame.

A frame is an affine map (A, b) on the 1+D columns (t, x, y, z, g, ...) of a path; a point seen from
the frame is A^-1 (x - b) (section 3.5). A may scale or reflect, so A^-1 and not A^T.
"""

from __future__ import annotations

import numpy as np

from tplfd.errors import InputError
from tplfd.learn import checks


def frames_from_poses(pos, ang, n_dims: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Planar frames for table paths whose columns are (t, x, y, z, g, ...).

    Only x and y are moved; time, height and the gripper are not.

    Parameters
    ----------
    pos : ndarray, shape (..., 2)
        Frame origins on the table, x and y in metres.
    ang : ndarray, shape (...)
        Frame orientations in radians (0 for orientation-less frames).
    n_dims : int
        D, the number of task columns after time (>= 2; x and y are the first two).

    Returns
    -------
    A : ndarray, shape (..., 1+D, 1+D)
        blockdiag(1, R(ang), 1, ...).
    b : ndarray, shape (..., 1+D)
        (0, x, y, 0, ...).

    Raises
    ------
    InputError
        If the shapes disagree, a value is not finite or ``n_dims`` < 2.
    """
    pos = checks.finite_array("pos", pos)
    ang = checks.finite_array("ang", ang)
    if pos.shape[-1:] != (2,) or pos.shape[:-1] != ang.shape:
        raise InputError(f"pos must have shape (..., 2) and ang the shape (...) before it, "
                         f"got pos {pos.shape} and ang {ang.shape}")
    if not isinstance(n_dims, int) or n_dims < 2:
        raise InputError(f"n_dims must be an int >= 2, got {n_dims!r}")
    dim = 1 + n_dims
    A = np.zeros((*ang.shape, dim, dim))
    A[..., range(dim), range(dim)] = 1.0
    c, s = np.cos(ang), np.sin(ang)
    A[..., 1, 1], A[..., 1, 2], A[..., 2, 1], A[..., 2, 2] = c, -s, s, c
    b = np.zeros((*ang.shape, dim))
    b[..., 1:3] = pos
    return A, b


def seen_from_frames(data: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Data of every demonstration seen from each of its frames.

    data : array, shape (M, T, 1+D);  A : array, shape (M, P, 1+D, 1+D);  b : array, shape (M, P, 1+D)
    Returns X : array, shape (P, M*T, 1+D), X[p, m*T + t] = A[m, p]^-1 (data[m, t] - b[m, p]).
    """
    A_inv = np.linalg.inv(A)                                          # (M, P, 1+D, 1+D)
    X = np.einsum("mpij,mptj->pmti", A_inv, data[:, None] - b[:, :, None])
    return X.reshape(X.shape[0], -1, X.shape[-1])


def ring_features(X: np.ndarray) -> np.ndarray:
    """Ring coordinates of data seen from orientation-less frames.

    X : array, shape (..., 1+D), columns (t, x, y, rest...) in the frame.
    Returns shape (..., D): (t, r, rest...) with r = ||(x, y)|| the distance to the frame's origin
    in the table plane (ring Gaussian, section 3.5).
    """
    r = np.hypot(X[..., 1], X[..., 2])
    return np.concatenate([X[..., :1], r[..., None], X[..., 3:]], axis=-1)


def bearing(X: np.ndarray) -> np.ndarray:
    """Direction of the data in the table plane as seen from the frame, radians, shape (...)."""
    return np.arctan2(X[..., 2], X[..., 1])
