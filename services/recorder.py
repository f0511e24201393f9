"""The recorder service: every sample of the cell into MCAP files, rotated by size or time.

    python -m tplfd_services.recorder --out recordings/cell1.mcap --rotate-mb 256

Thin over :mod:`tplfd.record`; ``tplfd record`` is the same with the command-line defaults.
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.service import run_service, stop_on_signals
from tplfd.bus.session import BusConfig
from tplfd.record.recorder import Recorder, add_record_arguments, record_config_from_args
from tplfd.record.writer import RecordConfig


def main(bus_config: BusConfig, record_config: RecordConfig, keys: str | None = None) -> None:
    """Record the bus into MCAP files until SIGINT / SIGTERM.

    Parameters
    ----------
    bus_config : BusConfig
        Where the bus is (endpoint, mode, cell).
    record_config : RecordConfig
        Where and how to record (the first file, chunking, rotation, Foxglove views, backlog).
    keys : str or None
        The key expression recorded; None: everything of the cell (``tplfd/<cell>/**``).
    """
    stop = threading.Event()
    stop_on_signals(stop)
    Recorder(bus_config, record_config, keys).run_forever(stop)


def _serve(config: BusConfig, args: argparse.Namespace) -> None:
    main(config, record_config_from_args(args), args.keys)


if __name__ == "__main__":
    run_service("recorder", __doc__, _serve, add_record_arguments)
