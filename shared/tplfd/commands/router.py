"""Run the Zenoh router of the embedded default (every tplfd process connects to it).

    tplfd router                                    listens on tcp/127.0.0.1:7447
    tplfd router --listen tcp/127.0.0.1:7500        another port
    tplfd router --zenoh-config deploy/router-network.json5    several hosts: TLS, access control

Ctrl-C (or SIGTERM) stops it.
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.options import DEFAULT_ENDPOINT


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                        help=f"endpoint to listen on, repeatable (default {DEFAULT_ENDPOINT}, "
                             "or the config file's)")
    parser.add_argument("--zenoh-config", default=None, metavar="FILE.json5",
                        help="Zenoh config file (deploy/router.json5, deploy/router-network.json5)")


def run(args: argparse.Namespace) -> int:
    from tplfd.bus.service import stop_on_signals
    from tplfd.bus.session import BusConfig, open_session

    config = BusConfig(mode="router", listen=tuple(args.listen or ()), zenoh_config=args.zenoh_config)
    stop = threading.Event()
    stop_on_signals(stop)
    with open_session(config) as session:
        from_file = [f"(the endpoints of {args.zenoh_config})"]
        listening = args.listen or ([DEFAULT_ENDPOINT] if args.zenoh_config is None else from_file)
        print(f"tplfd router {session.zid()} listening on {', '.join(listening)}", flush=True)
        while not stop.wait(0.2):
            pass
    return 0
