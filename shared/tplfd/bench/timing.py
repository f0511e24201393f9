"""Helpers shared by the ``tplfd bench`` benchmarks (timings live there, never in tests)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(function: Callable[[], object], repeats: int) -> float:
    """The smallest wall time, in seconds, of ``repeats`` calls of ``function()``."""
    return best_times(function, repeats)[0]


def best_times(function: Callable[[], object], repeats: int) -> tuple[float, float]:
    """The smallest wall time and the smallest CPU time of this process (s) of ``repeats`` calls
    of ``function()``: on a loaded machine the CPU time is the figure the load inflates less."""
    wall, cpu = float("inf"), float("inf")
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        wall = min(wall, time.perf_counter() - start)
        cpu = min(cpu, time.process_time() - start_cpu)
    return wall, cpu
