"""Service fixtures.

``taught_session`` (once per test session) launches every service of deploy/cell.toml, teaches
pick_place over the bus from simulated demonstrations, plans a new scene and executes it on the
simulated UR5, while a ``tplfd/test/**`` subscriber of the test keeps every sample it sees; then it
stops the cell, so that the recorder's file is complete.
"""

from __future__ import annotations

import dataclasses
import pathlib

import pytest

from tplfd.bus.session import Bus, RawSample
from tplfd.tools.simulated_cell import DemoResult, run_demo

from service_cells import N_DEMOS, SEED, TASK, TEACH_CONFIG, BusTap, launched_cell


@dataclasses.dataclass
class TaughtSession:
    """What the taught session left: the demo's result, what the test's subscriber saw, the
    recording (complete: the cell is stopped) and the models folder."""

    result: DemoResult
    seen: list[RawSample]
    recording: pathlib.Path
    models: pathlib.Path


@pytest.fixture(scope="session")
def taught_session(tmp_path_factory) -> TaughtSession:
    folder = tmp_path_factory.mktemp("taught")
    with launched_cell(folder) as cell, Bus(cell.bus_config) as bus:
        tap = BusTap(bus, cell.bus_config.keys.everything())
        result = run_demo(bus, TASK, N_DEMOS, SEED, TEACH_CONFIG, timeout_s=120.0)
        tap.close()
    return TaughtSession(result, list(tap.samples), cell.recording, cell.models)
