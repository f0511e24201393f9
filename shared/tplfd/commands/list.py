"""List the live services (liveliness tokens) and the keys published during a short window; or
print the message schemas.

    tplfd list                       services and keys of cell1, listening 1 s
    tplfd list --window 5
    tplfd list --schemas             JSON Schema of every message
    tplfd list --schemas --markdown > docs/messages.md
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter

from tplfd.bus.options import add_bus_arguments, bus_config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--window", type=float, default=1.0, metavar="S",
                        help="how long to watch for keys (default 1 s)")
    parser.add_argument("--schemas", action="store_true", help="print the message schemas instead")
    parser.add_argument("--markdown", action="store_true", help="with --schemas: the markdown reference")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.bus import messages
    from tplfd.bus.schema_docs import documentation
    from tplfd.bus.session import Bus

    if args.schemas:
        print(documentation() if args.markdown else json.dumps(messages.json_schemas(), indent=2))
        return 0
    seen: Counter = Counter()
    with Bus(bus_config_from_args(args)) as bus:
        bus.subscribe(bus.keys.everything(), lambda sample: seen.update([(sample.key, sample.encoding)]))
        services = bus.alive_services()
        time.sleep(args.window)
    print(f"services in cell {args.cell}: {', '.join(services) or '(none)'}")
    print(f"keys published in {args.window:g} s:" + ("" if seen else " (none)"))
    for (key, encoding), count in sorted(seen.items()):
        print(f"  {key}  {encoding}  {count} msgs")
    return 0
