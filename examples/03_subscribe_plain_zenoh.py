"""Subscribe from a plain Zenoh client: the robot's state read with zenoh and json alone, no tplfd.

    python examples/03_subscribe_plain_zenoh.py --connect tcp/127.0.0.1:7447 [--cell cell1] [--count 5]

Any language with a Zenoh binding reads the cell this way: every message is JSON with a ``schema``
field (docs/messages.md), on keys ``tplfd/<cell>/...`` (docs/architecture.md).
"""

import argparse
import json
import queue

import zenoh


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", default="tcp/127.0.0.1:7447", help="the router's endpoint")
    parser.add_argument("--cell", default="cell1")
    parser.add_argument("--count", type=int, default=5, help="states to print")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for each state")
    args = parser.parse_args(argv)

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    states: queue.Queue = queue.Queue()
    received = []
    with zenoh.open(config) as session:
        session.declare_subscriber(f"tplfd/{args.cell}/robot/state",
                                   lambda sample: states.put(json.loads(sample.payload.to_bytes())))
        while len(received) < args.count:
            state = states.get(timeout=args.timeout)
            print(f"{state['schema']} t={state['t']:.2f} s tool at {state['tool_position']} ({state['status']})")
            received.append(state)
    return received


if __name__ == "__main__":
    main()
