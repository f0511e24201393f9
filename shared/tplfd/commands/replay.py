"""Publish an MCAP log back onto the bus with its recorded timing.

    tplfd replay recordings/teach.mcap
    tplfd replay teach.mcap --rate 4 --keys 'tplfd/*/demo/**'
    tplfd replay teach.mcap --fast            as fast as possible
    tplfd replay robot.mcap --loop            until Ctrl-C
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.options import add_bus_arguments, bus_config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE.mcap", help="the log to replay")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1.0)")
    parser.add_argument("--fast", action="store_true", help="ignore the timing, publish at once")
    parser.add_argument("--loop", action="store_true", help="start again at the end until Ctrl-C")
    parser.add_argument("--keys", default=None, metavar="EXPR", help="replay only these keys")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.bus.service import stop_on_signals
    from tplfd.bus.session import Bus
    from tplfd.record.replay import ReplayConfig, replay

    config = ReplayConfig(rate=None if args.fast else args.rate, loop=args.loop, keys=args.keys)
    stop = threading.Event()
    stop_on_signals(stop)
    with Bus(bus_config_from_args(args)) as bus:
        count = replay(bus, args.file, config, stop)
    print(f"replayed {count} samples from {args.file}")
    return 0
