"""Record bus traffic to MCAP until Ctrl-C.

    tplfd record --out recordings/teach.mcap
    tplfd record --keys 'tplfd/cell1/demo/**' --out demos.mcap
    tplfd record --out long.mcap --rotate-mb 256          long-0000.mcap, long-0001.mcap, ...
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.service import stop_on_signals
from tplfd.bus.session import add_bus_arguments, bus_config_from_args
from tplfd.record.recorder import Recorder, add_record_arguments, record_config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_record_arguments(parser)
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    stop = threading.Event()
    stop_on_signals(stop)
    recorder = Recorder(bus_config_from_args(args), record_config_from_args(args), args.keys)
    print(f"recording {args.keys or recorder.service.keys.everything()} to {args.out} (Ctrl-C stops)",
          flush=True)
    recorder.run_forever(stop)
    print(f"{recorder.writer.message_count} samples in {', '.join(map(str, recorder.writer.files))}")
    return 0
