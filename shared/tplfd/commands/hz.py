"""Measure the publishing rate on a key expression, one line per window, until Ctrl-C.

    tplfd hz tplfd/cell1/robot/state
    tplfd hz 'tplfd/**' --window 2 --windows 3
"""

from __future__ import annotations

import argparse
import time

from tplfd.bus.options import add_bus_arguments, bus_config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("keys", metavar="KEYEXPR", help="key expression to measure")
    parser.add_argument("--window", type=float, default=1.0, metavar="S", help="window length (default 1 s)")
    parser.add_argument("--windows", type=int, default=None, metavar="N", help="stop after N windows")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.bus.rate import RateMeter
    from tplfd.bus.session import Bus

    meter = RateMeter()
    with Bus(bus_config_from_args(args)) as bus:
        bus.subscribe(args.keys, lambda sample: meter.add(time.monotonic(), len(sample.payload)))
        done = 0
        while args.windows is None or done < args.windows:
            time.sleep(args.window)
            print(f"{args.keys}: {meter.window(args.window)}", flush=True)
            done += 1
    return 0
