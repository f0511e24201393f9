"""The cell live in Foxglove: a Foxglove WebSocket server (PyPI ``foxglove-sdk``) fed from the bus.

    with LiveView(BusConfig(), port=8765) as view:     # Foxglove: Open connection, ws://localhost:8765
        stop.wait()

Every sample of ``tplfd/<cell>/**`` is shown as it is recorded (:mod:`tplfd.record.foxglove`): camera
images (``foxglove.CompressedImage``), demonstrations and the reproduced path (``SceneUpdate`` lines),
located frames (``PosesInFrame``), the tool pose and every UR5 link (``FrameTransform(s)``), and
each tplfd JSON message on its key with its JSON Schema (teach progress, trajectories, replies), so
the Raw Messages and Plot panels read them. The UR5's model (:mod:`tplfd.record.robot_model`: the
URDF on ``/robot_description``, the meshes on ``/foxglove/robot/model``) is sent again every
``model_period_s``, for clients that connect later; the URDF's ``package://example-robot-data/...``
meshes are served by the server's asset handler (Foxglove's URDF layer fetches them from it).
"""

from __future__ import annotations

import contextlib
import json
import logging
import sys
import threading
import time

import foxglove
from foxglove.websocket import WebSocketServer
from google.protobuf.timestamp_pb2 import Timestamp
from mcap_protobuf.schema import build_file_descriptor_set

from tplfd.bus import messages
from tplfd.bus.session import Bus, BusConfig, RawSample
from tplfd.errors import InputError
from tplfd.motion.links import mesh_path
from tplfd.record import robot_model
from tplfd.record.foxglove import views as sample_views

log = logging.getLogger(__name__)
DEFAULT_PORT = 8765


class LiveView:
    """A Foxglove WebSocket server showing the bus; started on ``with``, stopped on exit.

    Parameters
    ----------
    config : BusConfig
        The bus shown (every key of its cell).
    host : str
        The address it listens on.
    port : int
        In 0..65535; 0: any free port (see :attr:`port`).
    model_period_s : float
        s between sends of the UR5's model (so that a client connecting later gets it), > 0.

    Raises
    ------
    InputError
        If ``port`` or ``model_period_s`` is out of range.
    """

    def __init__(self, config: BusConfig, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 model_period_s: float = 2.0) -> None:
        if not 0 <= port <= 65535:
            raise InputError(f"port must be in 0..65535, got {port}")
        if not model_period_s > 0:
            raise InputError(f"model_period_s must be > 0, got {model_period_s}")
        self._config, self._host, self._requested_port = config, host, port
        self._model_period_s = model_period_s
        self._context = foxglove.Context()
        self._channels: dict[tuple[str, str], foxglove.Channel] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._server: WebSocketServer | None = None
        self._bus: Bus | None = None
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port the server listens on."""
        if self._server is None:
            raise InputError("the live view is not started")
        return self._server.port

    def __enter__(self) -> "LiveView":
        self._server = foxglove.start_server(name="tplfd", host=self._host, port=self._requested_port,
                                             asset_handler=_asset, context=self._context)
        try:
            self._bus = Bus(self._config)
            self._bus.subscribe(self._config.keys.everything(), self.show)
        except Exception:
            self._server.stop()
            raise
        self._thread = threading.Thread(target=self._send_model_periodically, name="live-view-model", daemon=True)
        self._thread.start()
        log.info("live view on ws://%s:%d for %s", self._host, self.port, self._config.keys.everything())
        print(f"[view] Foxglove live view on ws://{self._host}:{self.port} (Open connection in Foxglove)",
              file=sys.stderr, flush=True)
        return self

    def __exit__(self, *_exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        if self._bus is not None:
            self._bus.close()
        if self._server is not None:
            self._server.stop()

    def show(self, sample: RawSample) -> None:
        """Send one bus sample to the connected clients.

        Parameters
        ----------
        sample : RawSample
            Sent as its Foxglove views, and as the message itself if it is a tplfd JSON message.
        """
        log_time = sample.publish_time_ns or sample.received_ns or time.time_ns()
        for topic, proto in sample_views(sample):
            self._protobuf_channel(topic, proto).log(proto.SerializeToString(), log_time=log_time)
        mime, _, schema_name = sample.encoding.partition(";")
        schema_type = messages.BY_NAME.get(schema_name.split("/")[0])
        if mime == messages.JSON_ENCODING and schema_type is not None and schema_type.schema_name() == schema_name:
            self._json_channel(sample.key, schema_name, messages.json_schema(schema_type)).log(
                sample.payload, log_time=log_time)

    def send_model(self) -> None:
        """Send the UR5's URDF and meshes (see the module doc)."""
        now = time.time_ns()
        stamp = Timestamp()
        stamp.FromNanoseconds(now)
        description = self._json_channel(robot_model.DESCRIPTION_TOPIC, robot_model.DESCRIPTION_SCHEMA,
                                         robot_model.DESCRIPTION_JSON_SCHEMA)
        description.log(robot_model.description_payload(), log_time=now)
        for topic, proto in robot_model.model_views(stamp):
            self._protobuf_channel(topic, proto).log(proto.SerializeToString(), log_time=now)

    def _send_model_periodically(self) -> None:
        while True:
            try:
                self.send_model()
            except Exception:  # the view goes on without the model rather than stop
                log.exception("could not send the UR5 model")
            if self._stop.wait(self._model_period_s):
                return

    def _protobuf_channel(self, topic: str, proto) -> foxglove.Channel:
        name = proto.DESCRIPTOR.full_name
        with self._lock:
            channel = self._channels.get((topic, name))
            if channel is None:
                schema = foxglove.Schema(name=name, encoding="protobuf",
                                         data=build_file_descriptor_set(type(proto)).SerializeToString())
                channel = foxglove.Channel(topic, schema=schema, message_encoding="protobuf", context=self._context)
                self._channels[(topic, name)] = channel
            return channel

    def _json_channel(self, topic: str, name: str, json_schema: dict) -> foxglove.Channel:
        with self._lock:
            channel = self._channels.get((topic, name))
            if channel is None:
                schema = foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(json_schema).encode())
                channel = foxglove.Channel(topic, schema=schema, message_encoding="json", context=self._context)
                self._channels[(topic, name)] = channel
            return channel


def _asset(uri: str) -> bytes | None:
    """The server's asset handler: the bytes of a UR5 mesh named by the URDF, None for anything else."""
    try:
        return mesh_path(uri).read_bytes()
    except InputError:
        return None


def add_view_arguments(parser) -> None:
    """``--view`` and ``--view-port`` of the commands that can start the live view beside the cell."""
    parser.add_argument("--view", action="store_true",
                        help=f"also serve the live view to Foxglove (tplfd view; ws://127.0.0.1:{DEFAULT_PORT})")
    parser.add_argument("--view-port", type=int, default=DEFAULT_PORT, metavar="PORT",
                        help=f"the live view's WebSocket port (default {DEFAULT_PORT})")


def view_if_asked(args, config: BusConfig) -> contextlib.AbstractContextManager:
    """A started :class:`LiveView` of ``config`` if ``args.view`` (see :func:`add_view_arguments`),
    else a context that does nothing."""
    if not args.view:
        return contextlib.nullcontext()
    return LiveView(config, port=args.view_port)
