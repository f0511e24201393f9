"""Watch the cell live in Foxglove: a Foxglove WebSocket server fed from the bus.

    tplfd view                         # ws://127.0.0.1:8765: in Foxglove, Open connection
    tplfd view --port 8800 --host 0.0.0.0
    tplfd view --seconds 30            # stop after 30 s (default: until Ctrl-C)

Shows the camera images, located frames, demonstrated and reproduced paths, the trajectory and
teach progress (as messages), the tool pose and the UR5 in 3D (tplfd.live_view). The layout
deploy/foxglove-layout.json arranges them: in Foxglove, Layouts, Import from file.
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.options import add_bus_arguments, bus_config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765, Foxglove's)")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    parser.add_argument("--seconds", type=float, default=None, help="stop after this long (default: run until stopped)")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.bus.service import stop_on_signals
    from tplfd.live_view import LiveView

    stop = threading.Event()
    stop_on_signals(stop)
    with LiveView(bus_config_from_args(args), host=args.host, port=args.port):
        stop.wait(args.seconds)
    return 0
