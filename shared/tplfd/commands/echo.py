"""Print the samples on a key expression, decoded (JSON messages) or summarised (images).

    tplfd echo 'tplfd/cell1/robot/state' --count 1
    tplfd echo 'tplfd/**'
"""

from __future__ import annotations

import argparse
import queue

from tplfd.bus.options import add_bus_arguments, bus_config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("keys", metavar="KEYEXPR", help="key expression, e.g. 'tplfd/cell1/robot/state'")
    parser.add_argument("--count", type=int, default=None, help="stop after N samples")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="stop after S seconds without a sample")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.bus.describe import describe
    from tplfd.bus.session import Bus

    samples: queue.Queue = queue.Queue()
    printed = 0
    with Bus(bus_config_from_args(args)) as bus:
        bus.subscribe(args.keys, samples.put)
        while args.count is None or printed < args.count:
            try:
                sample = samples.get(timeout=args.timeout)
            except queue.Empty:
                break
            print(describe(sample), flush=True)
            printed += 1
    return 0 if args.count is None or printed == args.count else 1
