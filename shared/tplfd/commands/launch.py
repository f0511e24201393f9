"""Start the router (unless one answers) and every service of a cell, supervised; Ctrl-C stops all.

    tplfd launch                                   every service of deploy/cell.toml
    tplfd launch --only robot --only recorder      a subset
    tplfd launch --config my_cell.toml
    tplfd launch --view                            and the live view for Foxglove (tplfd view)

A service that exits is reported (a line here and an Error on tplfd/<cell>/launch/error) and
restarted after a short backoff, at most [supervisor] max_restarts_per_minute times a minute.
Each child's output is prefixed with its name.
"""

from __future__ import annotations

import argparse
import threading
import time

from tplfd.bus.service import stop_on_signals
from tplfd.launch import Launcher, load_cell_config
from tplfd.live_view import add_view_arguments, view_if_asked

DEFAULT_CONFIG = "deploy/cell.toml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=DEFAULT_CONFIG, metavar="CELL.toml",
                        help=f"the cell file (default {DEFAULT_CONFIG})")
    parser.add_argument("--only", action="append", default=None, metavar="SERVICE",
                        help="run only this service of the cell, repeatable (default: all)")
    parser.add_argument("--up-timeout", type=float, default=30.0, metavar="S",
                        help="how long to wait for every service's liveliness token (default 30)")
    add_view_arguments(parser)


def run(args: argparse.Namespace) -> int:
    stop = threading.Event()
    stop_on_signals(stop)
    cell = load_cell_config(args.config)
    with Launcher(cell, services=args.only) as launcher, view_if_asked(args, cell.bus):
        wanted = [spec.name for spec in launcher.specs]
        deadline = time.monotonic() + args.up_timeout
        up = launcher.up()
        while not stop.is_set() and time.monotonic() < deadline and set(up) < set(wanted):
            up = launcher.wait_until_up(min(0.2, max(0.0, deadline - time.monotonic())))
        missing = sorted(set(wanted) - set(up))
        launcher.report(f"up: {', '.join(up) or 'none'}"
                        + (f"; not up after {args.up_timeout:g} s: {', '.join(missing)}" if missing else "")
                        + " (Ctrl-C stops all)")
        stop.wait()
        launcher.report("stopping")
    return 0
