"""A plain Zenoh client, no tplfd code on its side, reads tplfd traffic from the documented JSON."""

import json
import threading

import zenoh

from tplfd.bus.examples import example_messages, robot_state
from tplfd.bus.service import Publication, Service


def plain_client_config(endpoint: str) -> zenoh.Config:
    """What the README's ten-line client does: connect to the router, no scouting."""
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config


def test_plain_zenoh_client_decodes_robot_state_and_planner_path(bus_config):
    received: dict[str, dict] = {}
    encodings: dict[str, str] = {}
    both = threading.Event()

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        received[key] = json.loads(sample.payload.to_bytes())
        encodings[key] = str(sample.encoding)
        if len(received) == 2:
            both.set()

    path = next(x for x in example_messages() if type(x).__name__ == "Path")
    with zenoh.open(plain_client_config(bus_config.endpoint)) as session:
        session.declare_subscriber("tplfd/test/robot/state", on_sample)
        session.declare_subscriber("tplfd/test/planner/path", on_sample)
        with Service("robot", bus_config) as robot:
            robot.every(0.01, lambda _: [Publication(robot.keys.robot_state(), robot_state(t=0.5)),
                                         Publication(robot.keys.planner_path(), path)])
            assert both.wait(5)

    state = received["tplfd/test/robot/state"]
    assert state["schema"] == "tplfd.RobotState/1"
    assert encodings["tplfd/test/robot/state"] == "application/json;tplfd.RobotState/1"
    assert len(state["q"]) == 6 and len(state["tool_position"]) == 3 and len(state["tool_quaternion"]) == 4
    assert state["t"] == 0.5 and state["status"] == "idle"
    planned = received["tplfd/test/planner/path"]
    assert planned["schema"] == "tplfd.Path/1" and planned["columns"] == ["t", "x", "y", "z", "g"]
    assert planned["points"] == path.points
