"""`tplfd view` (tplfd.live_view) on a real router: a plain WebSocket client (the `websockets` package,
Foxglove's protocol) connects while the cell publishes, gets the advertised channels, subscribes,
and decodes what arrives: the UR5's links (FrameTransforms) and model, the camera image, the path,
the teach progress."""

import json
import pathlib
import socket
import struct
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
import websockets.sync.client
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from tplfd.bus import messages as m
from tplfd.bus.client import publish_image
from tplfd.bus.examples import robot_state
from tplfd.bus.session import Bus
from tplfd.errors import InputError
from tplfd.live_view import LiveView
from tplfd.motion.links import link_names

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01     # binary opcode: subscription id (uint32), log time (uint64), payload


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture
def view_port(bus_config):
    port = free_port()
    view = subprocess.Popen([sys.executable, "-m", "tplfd.cli", "view", "--port", str(port), "--seconds", "60",
                             "--endpoint", bus_config.endpoint, "--cell", bus_config.cell],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30.0
    try:
        while True:
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert view.poll() is None, view.stderr.read()
            assert time.monotonic() < deadline, "tplfd view did not listen within 30 s"
            time.sleep(0.1)
        yield port
    finally:
        view.terminate()
        view.wait(10)


def publish_round(bus: Bus, image: np.ndarray) -> None:
    bus.publish(bus.keys.robot_state(), robot_state())
    publish_image(bus, "scene-1", image, camera={})
    bus.publish(bus.keys.planner_path(), m.Path(task="glue", points=[[0, 0.4, 0.0, 0.2, 0], [1, 0.5, 0.1, 0.1, 1]]))
    bus.publish(bus.keys.progress("learner"), m.Progress(service="learner", task="glue", stage="tpgmm",
                                                         step=3, total=10))


def test_a_websocket_client_receives_the_cell_live(bus_config, view_port):
    image = np.zeros((24, 32, 3), np.uint8)
    image[4:12, 6:20] = (0, 200, 255)
    wanted = {"/foxglove/tplfd/test/robot/state/links", "/foxglove/robot/model", "/robot_description",
              "/foxglove/tplfd/test/camera/image", "/foxglove/tplfd/test/planner/path",
              "tplfd/test/learner/progress"}
    with Bus(bus_config) as bus, \
            websockets.sync.client.connect(f"ws://127.0.0.1:{view_port}", subprotocols=[SUBPROTOCOL]) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels: dict[int, dict] = {}       # advertised, of the wanted topics
        subscribed: set[int] = set()
        received: dict[str, bytes] = {}
        deadline, next_round = time.monotonic() + 30.0, 0.0
        while set(received) < wanted:
            assert time.monotonic() < deadline, f"nothing received on {sorted(wanted - set(received))}"
            if time.monotonic() > next_round:   # a round every 0.3 s: channels appear with their first sample
                next_round = time.monotonic() + 0.3
                publish_round(bus, image)
                # a subscription sent right after the advertisement can come too early for the server
                # ("Unknown channel ID"): it is sent again
                new = sorted(set(channels) - subscribed)
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": c, "channelId": c} for c in new]}))
                subscribed.update(new)
            try:
                frame = ws.recv(timeout=0.3)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "advertise":
                    channels.update({c["id"]: c for c in message["channels"] if c["topic"] in wanted})
                elif message["op"] == "status" and message["message"].startswith("Unknown channel ID"):
                    subscribed.discard(int(message["message"].rsplit(" ", 1)[1]))
                continue
            opcode, subscription, _ = struct.unpack_from("<BIQ", frame)
            if opcode == MESSAGE_DATA and subscription in channels:
                received[channels[subscription]["topic"]] = frame[13:]

    schemas = {c["topic"]: c["schemaName"] for c in channels.values()}
    assert schemas["/foxglove/tplfd/test/robot/state/links"] == "foxglove.FrameTransforms"
    assert schemas["tplfd/test/learner/progress"] == "tplfd.Progress/1"
    links = FrameTransforms.FromString(received["/foxglove/tplfd/test/robot/state/links"])
    assert sorted(t.child_frame_id for t in links.transforms) == sorted(link_names())
    model = SceneUpdate.FromString(received["/foxglove/robot/model"])
    assert {e.frame_id for e in model.entities} <= set(link_names()) and len(model.entities) == 7
    assert "<robot" in json.loads(received["/robot_description"])["data"]
    picture = CompressedImage.FromString(received["/foxglove/tplfd/test/camera/image"])
    decoded = cv2.imdecode(np.frombuffer(picture.data, np.uint8), cv2.IMREAD_COLOR)
    assert picture.format == "png" and np.array_equal(decoded, image)
    path = SceneUpdate.FromString(received["/foxglove/tplfd/test/planner/path"])
    assert [(p.x, p.y, p.z) for p in path.entities[0].lines[0].points] == [(0.4, 0.0, 0.2), (0.5, 0.1, 0.1)]
    progress = m.decode(received["tplfd/test/learner/progress"], m.Progress)
    assert (progress.stage, progress.step, progress.total) == ("tpgmm", 3, 10)


def test_a_bad_port_is_refused(bus_config):
    with pytest.raises(InputError, match="port must be in 0..65535"):
        LiveView(bus_config, port=70000)


def test_the_shipped_layout_is_the_generated_one():
    from tplfd.tools.foxglove_layout import layout_json

    shipped = pathlib.Path(__file__).resolve().parents[2] / "deploy" / "foxglove-layout.json"
    assert shipped.read_text(encoding="utf-8") == layout_json("cell1")
    panels = [item["content"]["panelType"] for item in json.loads(layout_json("cell1"))["content"]["items"]]
    assert panels == ["ThreeDee", "Image", "RawMessages"]


@pytest.mark.parametrize("command", ["launch", "demo"])
def test_launch_and_demo_serve_the_live_view_with_view(bus_config, command):
    """``tplfd launch --view`` and ``tplfd demo --view`` (issue 14): their parsed options start the
    live view on --view-port (a Foxglove client connects); without --view nothing listens."""
    import argparse
    import importlib

    from tplfd.live_view import view_if_asked

    parser = argparse.ArgumentParser()
    importlib.import_module(f"tplfd.commands.{command}").add_arguments(parser)
    port = free_port()
    with view_if_asked(parser.parse_args(["--view", "--view-port", str(port)]), bus_config):
        with websockets.sync.client.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
            assert ws.subprotocol == SUBPROTOCOL
    unused = free_port()
    with view_if_asked(parser.parse_args(["--view-port", str(unused)]), bus_config), socket.socket() as probe:
        assert probe.connect_ex(("127.0.0.1", unused)) != 0
