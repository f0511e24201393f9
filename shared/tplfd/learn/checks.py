"""Input checks shared by the learning core; each raises InputError naming the argument."""

from __future__ import annotations

import numpy as np

from tplfd.errors import InputError


def finite_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    """``value`` as a float array; InputError if it has NaN/inf or not ``ndim`` dimensions."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric array: {exc}") from None
    if ndim is not None and arr.ndim != ndim:
        raise InputError(f"{name} must have {ndim} dimensions, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise InputError(f"{name} has a NaN or infinite value at index {bad}")
    return arr


def frames(A, b, lead_shape: tuple[int, ...], dim: int, names=("A", "b")) -> tuple[np.ndarray, np.ndarray]:
    """Check task parameters: A (*lead_shape, dim, dim), b (*lead_shape, dim).

    Frames move space only: A's time row and column must be (1, 0, ..., 0) and b's time entry 0.
    Every A must be invertible (well conditioned enough to project data into the frame).
    """
    name_a, name_b = names
    A = finite_array(name_a, A)
    b = finite_array(name_b, b)
    if A.shape != (*lead_shape, dim, dim):
        raise InputError(f"{name_a} must have shape {(*lead_shape, dim, dim)}, got {A.shape}")
    if b.shape != (*lead_shape, dim):
        raise InputError(f"{name_b} must have shape {(*lead_shape, dim)}, got {b.shape}")
    time_row = np.zeros(dim)
    time_row[0] = 1.0
    if not (np.allclose(A[..., 0, :], time_row) and np.allclose(A[..., :, 0], time_row)
            and np.allclose(b[..., 0], 0.0)):
        raise InputError(f"{name_a}/{name_b}: frames must not move time "
                         "(A[..., 0, :] = A[..., :, 0] = (1, 0, ...), b[..., 0] = 0)")
    cond = np.linalg.cond(A.reshape(-1, dim, dim))
    if np.any(~np.isfinite(cond) | (cond > 1e12)):
        index = np.unravel_index(int(np.argmax(np.nan_to_num(cond, nan=np.inf))), lead_shape)
        raise InputError(f"{name_a}{list(index)} is singular (condition number "
                         f"{float(cond.max()):.3g}): the frame cannot be inverted")
    return A, b
