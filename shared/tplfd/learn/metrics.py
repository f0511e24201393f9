"""Path metrics of Table 2: d_all, d_start, d_end (Euclidean distances between paths).

Pass the columns to compare (e.g. x, y, z without time): arrays of shape (T, K).
"""

from __future__ import annotations

import numpy as np

from tplfd.errors import InputError
from tplfd.learn import checks


def _pair(reproduced, demonstrated, same_length: bool) -> tuple[np.ndarray, np.ndarray]:
    rep = checks.finite_array("reproduced", reproduced, ndim=2)
    demo = checks.finite_array("demonstrated", demonstrated, ndim=2)
    if rep.shape[1] != demo.shape[1] or (same_length and rep.shape != demo.shape) or min(len(rep), len(demo)) == 0:
        need = "the same shape" if same_length else "the same number of columns"
        raise InputError(f"reproduced and demonstrated must be non-empty (T, K) arrays of {need}, "
                         f"got {rep.shape} and {demo.shape}")
    return rep, demo


def d_all(reproduced, demonstrated) -> float:
    """Mean distance between corresponding points.

    Parameters
    ----------
    reproduced : ndarray, shape (T, K)
        The reproduced path's compared columns (e.g. x, y, z in m).
    demonstrated : ndarray, shape (T, K)
        The demonstrated path's, the same columns.

    Returns
    -------
    float
        The mean of the T distances.

    Raises
    ------
    InputError
        If the arrays are empty, not finite or not of the same shape.
    """
    rep, demo = _pair(reproduced, demonstrated, same_length=True)
    return float(np.linalg.norm(rep - demo, axis=1).mean())


def d_start(reproduced, demonstrated) -> float:
    """Distance between the start points.

    Parameters
    ----------
    reproduced : ndarray, shape (T, K)
        The reproduced path's compared columns (e.g. x, y, z in m).
    demonstrated : ndarray, shape (T', K)
        The demonstrated path's, the same columns.

    Returns
    -------
    float
        The distance between the first rows.

    Raises
    ------
    InputError
        If the arrays are empty, not finite or not of the same number of columns.
    """
    rep, demo = _pair(reproduced, demonstrated, same_length=False)
    return float(np.linalg.norm(rep[0] - demo[0]))


def d_end(reproduced, demonstrated) -> float:
    """Distance between the end points.

    Parameters
    ----------
    reproduced, demonstrated : ndarray, shapes (T, K) and (T', K)
        As in :func:`d_start`.

    Returns
    -------
    float
        The distance between the last rows.

    Raises
    ------
    InputError
        If the arrays are empty, not finite or not of the same number of columns.
    """
    rep, demo = _pair(reproduced, demonstrated, same_length=False)
    return float(np.linalg.norm(rep[-1] - demo[-1]))
