"""Stop the robot: a RobotCommand "stop" on ``robot/stop``, then wait until the robot's state says
it is at rest (status "stopped", or "teaching" in teach mode: no longer "moving").

    tplfd stop
    tplfd stop --zenoh-config operator.json5      # on the secured router: the operator's identity

``robot/stop`` takes a stop and nothing else; on the secured router (deploy/router-network.json5)
the operator and the planner may put there, while only the planner may send ``robot/command``.
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.options import add_bus_arguments, bus_config_from_args
from tplfd.errors import BusError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--timeout", type=float, default=5.0, metavar="S",
                        help="how long to wait for the robot to report it stopped (default 5 s)")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from tplfd.bus import messages
    from tplfd.bus.session import Bus

    sent, at_rest = threading.Event(), threading.Event()
    with Bus(bus_config_from_args(args)) as bus:
        def on_state(sample) -> None:
            if sent.is_set() and messages.decode(sample.payload, messages.RobotState).status != "moving":
                at_rest.set()
        bus.subscribe(bus.keys.robot_state(), on_state)
        bus.wait_for_subscribers(bus.keys.robot_stop(), timeout_s=args.timeout)
        bus.publish(bus.keys.robot_stop(), messages.RobotCommand(command="stop"))
        sent.set()
        if not at_rest.wait(args.timeout):
            raise BusError(f"sent the stop on {bus.keys.robot_stop()}, but the robot did not report "
                           f"being at rest on robot/state within {args.timeout:g} s")
    print("robot stopped")
    return 0
