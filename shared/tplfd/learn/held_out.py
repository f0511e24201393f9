"""The number of Gaussians by held-out demonstrations (leave one out), for the model that reproduces.

The BIC counts every path point as an independent sample, which a smooth path is not, and it
weighs the whole path alike; on the simulated tasks it chose too few Gaussians for the corners at
the grasp (the figures: docs/accuracy.md). Here each candidate K is
scored by what matters: every demonstration m is reproduced (TP-GMR, section 3.7) from a TP-GMM
fitted on the other M - 1 demonstrations, with m's own frames, and the error is measured where
``mask`` says the path matters (the tool working at the parts), averaged over m. K is searched with
:func:`tplfd.learn.component_search.search_minimum` (coarse grid, then bisection). This costs M fits
per K, so it is meant for the few relevant frames, not for all lead frames.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from tplfd.errors import InputError
from tplfd.learn.component_search import search_minimum
from tplfd.learn.config import GMMConfig
from tplfd.learn.tpgmm import TPGMM


def held_out_error(data: np.ndarray, A: np.ndarray, b: np.ndarray, oriented: np.ndarray, mask: np.ndarray,
                   config: GMMConfig, windows: dict[int, tuple[float, float]] | None = None,
                   n_yaw: int = 0) -> float:
    """Mean leave-one-out reproduction error (x, y, z) over the masked points, metres.

    data : (M, T, 1+D);  A : (M, P, 1+D, 1+D);  b : (M, P, 1+D);  oriented : (P,) bool
    mask : (M, T) bool, the points scored (all points of a demonstration whose mask is empty)
    config : with an int ``n_components``
    windows : {frame: (start, end)}, the frames that act only over a time window (TPGMM.set_window)
    n_yaw : TPGMM.fit's: 2 when the last two columns are the yaw's (tplfd.learn.yaw)
    """
    def fold_error(m: int) -> float:
        rest = np.arange(len(data)) != m
        model = TPGMM(config=config).fit(data[rest], A[rest], b[rest], oriented, n_yaw=n_yaw)
        for frame, (start, end) in (windows or {}).items():
            model.set_window(frame, start, end)
        mu, _ = model.reproduce(A[m], b[m], data[m, :, 0])
        err = np.linalg.norm(mu[:, :3] - data[m, :, 1:4], axis=1)
        return float(err[mask[m]].mean() if mask[m].any() else err.mean())

    # The folds are independent and numpy releases the GIL in its kernels: one thread per core.
    with ThreadPoolExecutor(max_workers=min(len(data), os.cpu_count() or 1)) as pool:
        return float(np.mean(list(pool.map(fold_error, range(len(data))))))


def held_out_components(data: np.ndarray, A: np.ndarray, b: np.ndarray, oriented: np.ndarray,
                        mask: np.ndarray, config: GMMConfig,
                        windows: dict[int, tuple[float, float]] | None = None,
                        n_yaw: int = 0) -> tuple[int, dict[int, float]]:
    """K in ``config.auto_range`` with the smallest :func:`held_out_error`; (K, {K: error}).

    Needs at least 3 demonstrations (2 to fit, 1 held out).
    """
    if len(data) < 3:
        raise InputError(f"held-out choice of K needs at least 3 demonstrations, got {len(data)}")
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != data.shape[:2]:
        raise InputError(f"mask must have shape {data.shape[:2]} (M, T), got {mask.shape}")

    def score(k: int) -> float | None:
        try:
            return held_out_error(data, A, b, oriented, mask, dataclasses.replace(config, n_components=k),
                                  windows, n_yaw)
        except InputError:          # too few points per time bin for this K
            return None

    lo, hi = config.auto_range
    return search_minimum(score, lo, hi)
