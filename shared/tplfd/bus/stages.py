"""Where a request's time goes inside a service: wall and CPU time per named stage.

    stages = Stages()
    with stages("features"):
        ...
    reply = LocaliseReply(..., stages=stages.as_dict())

The CPU time is the calling thread's (:func:`time.thread_time`): what the stage cost the machine,
which the load of other processes inflates far less than the wall time. It leaves out the threads
a library starts for itself (OpenCV's, OpenBLAS's), so a service that wants the figure honest runs
those libraries on one thread (the vision service does). ``tplfd bench bus`` prints the split.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator


class Stages:
    """Named stages in the order they ran, each (wall s, CPU s); a stage run twice adds up."""

    def __init__(self) -> None:
        self._times: dict[str, list[float]] = {}

    @contextlib.contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        wall, cpu = time.perf_counter(), time.thread_time()
        try:
            yield
        finally:
            spent = self._times.setdefault(name, [0.0, 0.0])
            spent[0] += time.perf_counter() - wall
            spent[1] += time.thread_time() - cpu

    def add(self, stages: dict[str, list[float]], prefix: str) -> None:
        """Another service's stages (e.g. vision's in the planner's reply), named ``prefix + name``."""
        for name, (wall, cpu) in stages.items():
            self._times[prefix + name] = [float(wall), float(cpu)]

    def as_dict(self) -> dict[str, list[float]]:
        """{stage: [wall s, CPU s]}, as the replies carry it."""
        return {name: list(spent) for name, spent in self._times.items()}
