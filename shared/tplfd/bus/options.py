"""The bus options of the command line (--endpoint, --mode, --connect, --listen, --cell,
--zenoh-config), without Zenoh: a command's ``--help`` imports this, its ``run`` the session."""

from __future__ import annotations

import argparse

from tplfd.bus.keys import DEFAULT_CELL

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """The bus options every command shares: --endpoint, --mode, --connect, --listen, --cell,
    --zenoh-config."""
    group = parser.add_argument_group("bus")
    group.add_argument("--endpoint", default=DEFAULT_ENDPOINT,
                       help=f"Zenoh router endpoint (default {DEFAULT_ENDPOINT})")
    group.add_argument("--mode", choices=("client", "peer"), default="client",
                       help="join as a client of the router (default) or as a peer")
    group.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                       help="Zenoh endpoint to connect to instead of --endpoint, repeatable")
    group.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                       help="Zenoh endpoint to listen on (peers), repeatable")
    group.add_argument("--cell", default=DEFAULT_CELL, help=f"work cell (default {DEFAULT_CELL})")
    group.add_argument("--zenoh-config", default=None, metavar="FILE.json5",
                       help="Zenoh config file for TLS, authentication, access control")


def bus_config_from_args(args: argparse.Namespace):
    """The :class:`tplfd.bus.session.BusConfig` of the parsed bus options."""
    from tplfd.bus.session import BusConfig

    return BusConfig(endpoint=args.endpoint, mode=args.mode, cell=args.cell, zenoh_config=args.zenoh_config,
                     connect=tuple(getattr(args, "connect", ())), listen=tuple(getattr(args, "listen", ())))
