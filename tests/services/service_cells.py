"""Helpers of the service tests: whole cells of real processes (the Launcher) on free loopback
ports, a subscriber that keeps every sample, fingerprints of samples to compare with logs.

The learning runs with a fixed small K (``TEACH_CONFIG``) to keep the suite fast: accuracy is then
worse than with the paper's K search.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import hashlib
import pathlib
import socket
import threading
from typing import Callable, Iterator

import pytest

from tplfd.bus.session import Bus, BusConfig, RawSample
from tplfd.launch import Launcher, load_cell_config, with_options
from tplfd.tools.sample_recording import teach_cell
from tplfd.tools.simulated_cell import SERVICES

CELL_FILE = pathlib.Path(__file__).resolve().parents[2] / "deploy" / "cell.toml"
CELL = "test"
TASK = "pick_place"
N_DEMOS = 5
SEED = 0
ALL_SERVICES = SERVICES          # of the cell file, all but the camera (the simulator feed publishes the images)
# a fixed small K instead of the K search (4..40): ~8 s of training instead of ~35 s; no hand frame
# (the hand detector's weights may be absent)
# The model check (teach refuses a model > 5 mm off its held-out demonstrations) is off here: with
# the fixed small K the held-out error is ~9 mm; tests/test_outline_teach.py tests the check itself.
TEACH_CONFIG = {"gmm": {"n_components": 12}, "teach": {"hands": "off", "max_held_out_mm": 0}}


def free_endpoint() -> str:
    """A Zenoh endpoint on a loopback port that nothing listens on right now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{sock.getsockname()[1]}"


def fingerprint(key: str, publish_time_ns: int | None, data: bytes) -> tuple[str, int | None, str]:
    """What identifies one sample in a log: key, publish time, digest of the bytes."""
    return key, publish_time_ns, hashlib.sha1(data).hexdigest()


class BusTap:
    """Every sample on ``keys`` while it is open, as RawSamples in arrival order."""

    def __init__(self, bus: Bus, keys: str) -> None:
        self.samples: list[RawSample] = []
        self._changed = threading.Condition()
        self._subscriber = bus.subscribe(keys, self._on_sample)

    def _on_sample(self, sample: RawSample) -> None:
        with self._changed:
            self.samples.append(sample)
            self._changed.notify_all()

    def close(self) -> None:
        self._subscriber.undeclare()

    def wait_for(self, condition: Callable[[list[RawSample]], bool], timeout_s: float = 30.0) -> bool:
        """Wait until ``condition(samples)`` holds; whether it did within ``timeout_s``."""
        with self._changed:
            return self._changed.wait_for(lambda: condition(self.samples), timeout_s)

    def on(self, key: str) -> list[RawSample]:
        """The samples received on ``key`` so far."""
        return [s for s in list(self.samples) if s.key == key]

    def key_counts(self) -> collections.Counter:
        return collections.Counter(s.key for s in list(self.samples))


@dataclasses.dataclass
class RunningCell:
    """A launched cell: its launcher, bus, recording, models folder and the launcher's output."""

    launcher: Launcher
    bus_config: BusConfig
    recording: pathlib.Path
    models: pathlib.Path
    output: pathlib.Path

    def output_tail(self, n: int = 3000) -> str:
        return self.output.read_text(errors="replace")[-n:]


@contextlib.contextmanager
def launched_cell(folder: pathlib.Path, services=ALL_SERVICES, models: pathlib.Path | None = None,
                  options: dict | None = None) -> Iterator[RunningCell]:
    """The services of deploy/cell.toml on a fresh router in cell ``test``, each its own process,
    recording to ``folder/cell.mcap``; vision without the hand detector; stopped at the end."""
    cell = load_cell_config(CELL_FILE)
    cell = dataclasses.replace(cell, bus=BusConfig(endpoint=free_endpoint(), cell=CELL))
    models = models or folder / "models"
    cell = with_options(teach_cell(cell, folder / "cell.mcap", models, hands=False), options or {})
    output = folder / "launch.log"
    with open(output, "w") as log, Launcher(cell, services=services, output=log) as launcher:
        running = RunningCell(launcher, cell.bus, folder / "cell.mcap", models, output)
        up = launcher.wait_until_up(timeout_s=60.0)
        if set(up) != set(services):
            pytest.fail(f"services {sorted(set(services) - set(up))} did not come up:\n{running.output_tail()}")
        yield running
