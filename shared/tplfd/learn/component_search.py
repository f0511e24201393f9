"""Choosing the number of Gaussians K: the smallest score (BIC) over an integer range, few fits.

A fit at large K costs most, and the pipeline searches K in (4, 40), so K is not tried one at a
time. First a coarse, roughly geometric grid from the largest K down (40, 29, 21, 15, 11, 8, 6, 4
for (4, 40)), stopped once the score got worse at ``patience`` grid points in a row; then a
bisection between the best grid point's neighbours, each probe halving the larger of the two gaps
around the best K so far, down to neighbouring integers. Deterministic. It finds the minimum
whenever the score has one minimum over K (the same assumption as a search that stops early);
7 to 11 scores for (4, 40) instead of up to 37 one K at a time.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from tplfd.errors import InputError

GRID_RATIO = 1.4          # neighbouring points of the coarse grid differ by about this factor


def coarse_grid(lo: int, hi: int, ratio: float = GRID_RATIO) -> list[int]:
    """Distinct integers from ``hi`` down to ``lo``, both included, spaced by about ``ratio``."""
    if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo <= hi):
        raise InputError(f"need integers 1 <= lo <= hi, got lo={lo!r}, hi={hi!r}")
    if ratio <= 1:
        raise InputError(f"ratio must be > 1, got {ratio!r}")
    n = math.ceil(math.log(hi / lo) / math.log(ratio)) + 1
    return sorted({int(k) for k in np.round(np.geomspace(lo, hi, n))}, reverse=True)


def search_minimum(score: Callable[[int], float | None], lo: int, hi: int,
                   patience: int = 2) -> tuple[int, dict[int, float]]:
    """The K in [lo, hi] with the smallest ``score(K)``, and every score computed.

    score : callable(K) -> float, or None where K cannot be fitted (too large for the data; such K
        are skipped on the grid, count as worse in the bisection and are left out of the scores)
    patience : coarse grid points with a worse score, in a row, that end the coarse pass
    Returns (best K, {K: score}) ; InputError if no K in the range could be scored.
    """
    if not (isinstance(patience, int) and patience >= 1):
        raise InputError(f"patience must be an int >= 1, got {patience!r}")
    values: dict[int, float] = {}

    def value(k: int) -> float:
        if k not in values:
            s = score(k)
            values[k] = math.inf if s is None else float(s)
        return values[k]

    grid = coarse_grid(lo, hi)
    best, worse = None, 0
    for k in grid:                                   # coarse pass, from the largest K down
        v = value(k)
        if v == math.inf and best is None:
            continue
        if best is None or v < values[best]:
            best, worse = k, 0
        else:
            worse += 1
            if worse == patience:
                break
    if best is None:
        raise InputError(f"no K in [{lo}, {hi}] could be fitted")

    i = grid.index(best)
    a, m, c = grid[min(i + 1, len(grid) - 1)], best, grid[max(i - 1, 0)]   # a <= m <= c
    while max(m - a, c - m) > 1:                     # bisection of the larger gap around m
        x = (m + c) // 2 if c - m >= m - a else (a + m) // 2
        if value(x) < values[m]:
            a, m, c = (m, x, c) if x > m else (a, x, m)
        else:
            a, c = (a, x) if x > m else (x, c)
    return m, {k: v for k, v in values.items() if v != math.inf}
