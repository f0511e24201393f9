"""Replay a log onto the bus: every recorded sample republished with its encoding and attachment,
with the original timing (scaled by ``rate``), optionally looping and filtered by key expression.

    with Bus(BusConfig()) as bus:
        replay(bus, "recordings/teach.mcap", ReplayConfig(rate=2.0))
"""

from __future__ import annotations

import pathlib
import threading
import time
from dataclasses import dataclass
from typing import Callable

from tplfd.bus.session import Bus
from tplfd.errors import InputError
from tplfd.record.reader import RecordedSample, key_filter, read_samples


@dataclass(frozen=True)
class ReplayConfig:
    """How a log is replayed.

    Parameters
    ----------
    rate : float or None
        Speed factor on the recorded timing (2.0 = twice as fast), > 0; None: as fast as possible.
    loop : bool
        Start again at the end until stopped.
    keys : str or None
        Replay only the keys this expression intersects; None: all.

    Raises
    ------
    InputError
        If ``rate`` is not > 0 or ``keys`` is not a key expression.
    """

    rate: float | None = 1.0
    loop: bool = False
    keys: str | None = None

    def __post_init__(self) -> None:
        if self.rate is not None and not self.rate > 0:
            raise InputError(f"replay rate must be > 0 (or None for as fast as possible), got {self.rate!r}")
        key_filter(self.keys)


def replay(bus: Bus, path: str | pathlib.Path, config: ReplayConfig = ReplayConfig(),
           stop: threading.Event | None = None,
           on_sample: Callable[[RecordedSample], None] | None = None) -> int:
    """Publish the samples of a log with their recorded timing.

    Parameters
    ----------
    bus : Bus
        An open session.
    path : str or pathlib.Path
        The MCAP file.
    config : ReplayConfig
        Rate, loop and keys.
    stop : threading.Event or None
        Set it to end the replay early (needed with ``loop``).
    on_sample : callable(RecordedSample) or None
        Called after each sample is published (progress).

    Returns
    -------
    int
        Samples published.

    Raises
    ------
    InputError
        If the file does not exist.
    """
    stop = stop or threading.Event()
    published = 0
    while not stop.is_set():
        start_wall = time.monotonic()
        first_log: int | None = None
        before = published
        for sample in read_samples(path, config.keys):
            if config.rate is not None:
                first_log = sample.log_time_ns if first_log is None else first_log
                due = start_wall + (sample.log_time_ns - first_log) * 1e-9 / config.rate
                if stop.wait(max(0.0, due - time.monotonic())):
                    break
            bus.publish_bytes(sample.key, sample.payload, sample.encoding, sample.attachment)
            published += 1
            if on_sample is not None:
                on_sample(sample)
        if not config.loop or published == before:  # an empty log would loop for ever
            break
    return published
