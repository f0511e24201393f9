"""Publishing rates over a window of samples (``tplfd hz``, the bus benchmark)."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RateStats:
    """Statistics of the samples of one window.

    rate_hz : samples per second over the window; interval_* : seconds between receptions
    """

    count: int
    rate_hz: float
    interval_mean: float
    interval_min: float
    interval_max: float
    interval_std: float
    mean_bytes: float

    def __str__(self) -> str:
        return (f"{self.count} msgs  rate {self.rate_hz:.2f} Hz  "
                f"interval mean {self.interval_mean * 1e3:.2f} ms min {self.interval_min * 1e3:.2f} "
                f"max {self.interval_max * 1e3:.2f} std {self.interval_std * 1e3:.2f}  {self.mean_bytes:.0f} B/msg")


class RateMeter:
    """Collects reception times and sizes (thread-safe); :meth:`window` reports and restarts."""

    def __init__(self) -> None:
        self._times: list[float] = []
        self._sizes: list[int] = []
        self._lock = threading.Lock()

    def add(self, time_s: float, size: int) -> None:
        with self._lock:
            self._times.append(time_s)
            self._sizes.append(size)

    def window(self, duration_s: float) -> RateStats:
        """Stats of the samples since the last call, over a window of ``duration_s`` seconds."""
        with self._lock:
            times, sizes = np.asarray(self._times), np.asarray(self._sizes, dtype=float)
            self._times, self._sizes = [], []
        intervals = np.diff(times) if len(times) > 1 else np.zeros(1)
        return RateStats(count=len(times), rate_hz=len(times) / duration_s,
                         interval_mean=float(intervals.mean()), interval_min=float(intervals.min()),
                         interval_max=float(intervals.max()), interval_std=float(intervals.std()),
                         mean_bytes=float(sizes.mean()) if len(sizes) else 0.0)
