"""Which frames the teach flow keeps: one lead frame per moving part (Algorithm 1 on the fitted poses)
and the relevant frames (Algorithm 2 with nbRelev fixed or chosen, or the exact search).

Arrays as in :mod:`tplfd.learn.relevance`: data (M, T, 1+D) the aligned demonstrations, A (M, P, 5, 5)
and b (M, P, 5) the frames of the P candidate frames, mask (T,) or (M, T) bool where the cost counts
(None: everywhere).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from tplfd.learn.config import GroupingConfig, RelevanceConfig
from tplfd.learn.grouping import group_redundant
from tplfd.learn.relevance import (MAX_EXACT_COMBINATIONS, reproduction_cost, select_relevant,
                                   select_relevant_exact)
from tplfd.learn.tpgmm import TPGMM


def one_lead_per_moving_part(pos: np.ndarray, ang: np.ndarray, sizes: np.ndarray, grouping: GroupingConfig,
                             still: float = 0.005) -> np.ndarray:
    """Indices of the lead frames to keep: Algorithm 1 again, on the poses fitted to whole objects.

    Noisy keypoint angles can split one rigid part into two groups; on the fitted poses (0.1 mm,
    0.1 deg) the test of eq. 7 merges them, and the lead whose object model has the most features
    stays. Frames that do not move (spread < ``still`` metres: the table, a fixed plate) are all
    one frame for the TP-GMM and are left as they are.

    Parameters
    ----------
    pos : array, shape (M, P, 2)
        the lead frames' table positions in each demonstration, metres
    ang : array, shape (M, P)
        their orientations, radians
    sizes : array, shape (P,)
        the number of features of each lead frame's object model (the confidence of eq. 7)
    grouping : GroupingConfig
        Algorithm 1's thresholds
    still : float
        a frame whose position spreads less than this (metres) does not move

    Returns
    -------
    array, shape (P',)
        the sorted indices of the frames kept
    """
    moving = np.flatnonzero(pos.std(axis=0).max(axis=1) > still)
    if moving.size < 2:
        return np.arange(pos.shape[1])
    moving_sizes = np.asarray(sizes, dtype=float)[moving]
    _, leads = group_redundant(pos[:, moving], ang[:, moving], moving_sizes, config=grouping)
    static = np.setdiff1d(np.arange(pos.shape[1]), moving)
    return np.sort(np.r_[static, moving[leads]]).astype(int)


def mean_cost(model: TPGMM, data, A, b, frames, mask=None) -> float:
    """Eq. 14's reproduction cost with the frames ``frames`` (Q,), averaged over the demonstrations."""
    return float(np.mean([reproduction_cost(model, data, A, b, m, frames, mask) for m in range(len(data))]))


def relevant_frames(model: TPGMM, data, A, b, mask, n_relevant: int | str, relevance: RelevanceConfig,
                    method: str = "auto", auto_max: int = 4, auto_tolerance: float = 0.1,
                    progress: Callable[[int, int, str], None] | None = None) -> np.ndarray:
    """Algorithm 2 with nbRelev fixed, or the smallest nbRelev that is nearly as good as more.

    n_relevant : nbRelev, or "auto": the smallest number of frames (1..``auto_max``) whose
        :func:`mean_cost` is within ``auto_tolerance`` (relative) of the best
    method : "rl", "exact" or "auto" (see :func:`select_frames`)
    returns : array, shape (Q,), the sorted indices of the relevant frames among P
    """
    n_frames = A.shape[1]
    if n_relevant != "auto":
        return select_frames(model, data, A, b, mask, n_relevant, relevance, method, progress)
    best: list[tuple[float, np.ndarray]] = []
    for n in range(1, min(auto_max, n_frames) + 1):
        chosen = select_frames(model, data, A, b, mask, n, relevance, method, progress)
        best.append((mean_cost(model, data, A, b, chosen, mask), chosen))
    floor = min(cost for cost, _ in best)
    return next(chosen for cost, chosen in best if cost <= floor * (1 + auto_tolerance) + 1e-4)


#: The most reproductions (eq. 14 on one demonstration) that ``method="auto"`` spends on the
#: exact search: a few seconds of CPU at most. Beyond it Algorithm 2 searches.
EXACT_REPRODUCTIONS = 1000


def select_frames(model: TPGMM, data, A, b, mask, n_relevant: int, relevance: RelevanceConfig,
                  method: str = "auto", progress: Callable[[int, int, str], None] | None = None) -> np.ndarray:
    """``n_relevant`` frames by Algorithm 2 (``method`` "rl") or by scoring every combination
    ("exact"); "auto": exact when its C(P, nbRelev) * M reproductions are within Algorithm 2's
    iterTot or ``EXACT_REPRODUCTIONS``, else Algorithm 2. Returns the sorted indices (n_relevant,)."""
    relevance = dataclasses.replace(relevance, n_relevant=n_relevant)
    n_frames = A.shape[1]
    combinations = math.comb(n_frames, n_relevant)
    _, iter_tot = relevance.resolved(n_frames)
    exact = method == "exact" or (
        method == "auto" and combinations <= MAX_EXACT_COMBINATIONS
        and combinations * len(data) <= max(iter_tot, EXACT_REPRODUCTIONS))
    if exact:
        return np.sort(select_relevant_exact(model, data, A, b, n_relevant, mask))
    return np.sort(select_relevant(model, data, A, b, config=relevance, progress=progress, mask=mask))
