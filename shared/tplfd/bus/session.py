"""Zenoh sessions of tplfd: configuration, opening, and typed publish / subscribe / query.

    from tplfd.bus.session import Bus, BusConfig
    with Bus(BusConfig(endpoint="tcp/127.0.0.1:7447")) as bus:
        bus.publish(bus.keys.robot_state(), state)

Embedded default: one router listening on ``tcp/127.0.0.1:7447`` (``tplfd router``), every
process a client connected to it, multicast scouting off. A client that finds no router fails at
once with a BusError, instead of waiting forever. Deployment specifics (TLS, user/password, access
control) come from a Zenoh JSON5 file (``deploy/*.json5``) given as ``zenoh_config``; the fields of
:class:`BusConfig` are applied on top of it.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, TypeVar

import zenoh

from tplfd import limits
from tplfd.bus import messages
from tplfd.bus.keys import DEFAULT_CELL, Keys, check_segment
from tplfd.bus.options import DEFAULT_ENDPOINT
from tplfd.errors import BusError, InputError

MODES = ("client", "peer", "router")

M = TypeVar("M", bound=messages.Message)


@dataclass(frozen=True)
class BusConfig:
    """How a process joins the bus.

    Parameters
    ----------
    endpoint : str
        The router's endpoint, e.g. "tcp/127.0.0.1:7447": what clients and peers connect to
        (unless ``connect`` is given) and what a router listens on (unless ``listen`` is given).
    mode : {"client", "peer", "router"}
        "client" needs a router; a "peer" connects and may also listen.
    listen, connect : tuple of str
        Explicit Zenoh endpoints, e.g. ("tcp/127.0.0.1:7448",).
    multicast_scouting : bool
        Off unless asked; it does not work on machines like CI's.
    connect_timeout_s : float
        s to try the router before raising BusError, > 0.
    cell : str
        The work cell, the second segment of every key.
    zenoh_config : str or None
        A Zenoh JSON5 file (TLS, authentication, access control); when given, an empty
        ``listen`` / ``connect`` keeps the file's endpoints.

    Raises
    ------
    InputError
        For an unknown mode, an endpoint that is not ``proto/address``, a timeout <= 0 or a bad
        cell name.
    """

    endpoint: str = DEFAULT_ENDPOINT
    mode: str = "client"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    connect_timeout_s: float = 2.0
    cell: str = DEFAULT_CELL
    zenoh_config: str | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"bus mode {self.mode!r} is not one of {', '.join(MODES)}")
        for endpoint in (self.endpoint, *self.listen, *self.connect):
            if not isinstance(endpoint, str) or "/" not in endpoint:
                raise InputError(f"Zenoh endpoint {endpoint!r} must look like 'tcp/127.0.0.1:7447'")
        if not self.connect_timeout_s > 0:
            raise InputError(f"connect_timeout_s must be > 0, got {self.connect_timeout_s!r}")
        check_segment(self.cell, "cell")

    @property
    def keys(self) -> Keys:
        """The key space of this cell."""
        return Keys(self.cell)

    def zenoh(self) -> zenoh.Config:
        """The zenoh.Config of this bus configuration.

        Returns
        -------
        zenoh.Config
            The file's (if any), with the mode, endpoints, scouting, timeout and message-size
            limit set.

        Raises
        ------
        InputError
            If the ``zenoh_config`` file cannot be read.
        """
        try:
            config = zenoh.Config.from_file(self.zenoh_config) if self.zenoh_config else zenoh.Config()
        except zenoh.ZError as error:
            raise InputError(f"Zenoh config file {self.zenoh_config!r} cannot be read: {error}") from None
        from_file = self.zenoh_config is not None
        listen = self.listen or (() if from_file or self.mode != "router" else (self.endpoint,))
        connect = self.connect or (() if from_file or self.mode == "router" else (self.endpoint,))
        settings = {"mode": self.mode,
                    "scouting/multicast/enabled": self.multicast_scouting,
                    # open() returns at once instead of waiting 500 ms for scouting answers
                    "scouting/delay": 0,
                    # a message over this is dropped by Zenoh (at the router already) before any
                    # process allocates it; under it, messages over their type's limit are refused
                    # by name (tplfd.limits)
                    "transport/link/rx/max_message_size": limits.ZENOH_MAX_MESSAGE_BYTES}
        if listen or not from_file:
            settings["listen/endpoints"] = list(listen)
        if connect or not from_file:
            settings["connect/endpoints"] = list(connect)
        if self.mode != "router":
            settings["connect/timeout_ms"] = int(self.connect_timeout_s * 1000)
            settings["connect/exit_on_failure"] = True
        for key, value in settings.items():
            config.insert_json5(key, json.dumps(value))
        return config


    def where(self) -> str:
        """Where this process joins the bus, read from the Zenoh config it opens.

        Returns
        -------
        str
            E.g. "client connecting to tls/host:7447 (deploy/service.json5)": the file's endpoints
            when a ``zenoh_config`` file gives them.
        """
        config = self.zenoh()
        ends = {verb: _endpoint_list(config.get_json(f"{key}/endpoints"), self.mode)
                for verb, key in (("connecting to", "connect"), ("listening on", "listen"))}
        text = " and ".join(f"{verb} {', '.join(found)}" for verb, found in ends.items() if found)
        source = f" ({self.zenoh_config})" if self.zenoh_config else ""
        return f"{self.mode} {text or 'with no endpoint'}{source}"


def _endpoint_list(text: str, mode: str) -> list[str]:
    """Endpoints of a Zenoh ``*/endpoints`` value in ``mode``: a list, or a list per mode."""
    value = json.loads(text)
    if isinstance(value, dict):
        value = value.get(mode)
    return [str(e) for e in value or []]


def open_session(config: BusConfig) -> zenoh.Session:
    """Open a Zenoh session (a context manager); BusError if no router answers or the endpoint
    cannot be listened on."""
    zenoh_config = config.zenoh()
    try:
        return zenoh.open(zenoh_config)
    except zenoh.ZError as error:
        if config.mode == "router":
            raise BusError(f"cannot start a Zenoh router listening on {config.listen or config.endpoint}:"
                           f" {error} (is another router already running there?)") from None
        target = ", ".join(config.connect) or config.endpoint
        raise BusError(f"no Zenoh router answers on {target} within {config.connect_timeout_s} s: "
                       f"start one with `tplfd router --listen {config.endpoint}` ({error})") from None


def router_answers(endpoint: str = DEFAULT_ENDPOINT, timeout_s: float = 0.5) -> bool:
    """Whether a Zenoh router (or listening peer) answers on ``endpoint``."""
    try:
        open_session(BusConfig(endpoint=endpoint, connect_timeout_s=timeout_s)).close()
    except BusError:
        return False
    return True


@dataclass(frozen=True)
class RawSample:
    """A received sample as plain Python values (what handlers of raw keys, e.g. images, get).

    publish_time_ns : the sample's Zenoh timestamp, nanoseconds since the Unix epoch, or None
    received_ns : when this process received it, nanoseconds since the Unix epoch (0: unknown)
    """

    key: str
    payload: bytes
    encoding: str
    attachment: bytes | None
    publish_time_ns: int | None
    received_ns: int = 0

    @classmethod
    def from_zenoh(cls, sample: zenoh.Sample) -> "RawSample":
        attachment = sample.attachment
        stamp = sample.timestamp
        return cls(key=str(sample.key_expr), payload=sample.payload.to_bytes(),
                   encoding=str(sample.encoding),
                   attachment=None if attachment is None else attachment.to_bytes(),
                   publish_time_ns=None if stamp is None else ntp64_to_ns(stamp),
                   received_ns=time.time_ns())

    @property
    def size(self) -> int:
        """Bytes of payload and attachment."""
        return len(self.payload) + len(self.attachment or b"")

    @property
    def time_ns(self) -> int:
        """Its publish time if it has one, else when it was received (ns since the Unix epoch)."""
        return self.received_ns if self.publish_time_ns is None else self.publish_time_ns

    def summary(self, limit: int = 160) -> str:
        """A short printable summary of the payload, for error messages and ``tplfd echo``."""
        text = self.payload[:limit].decode("utf-8", errors="replace")
        return text + ("..." if len(self.payload) > limit else "")


def ntp64_to_ns(stamp: zenoh.Timestamp) -> int:
    """Nanoseconds since the Unix epoch of a Zenoh timestamp."""
    return stamp.get_time_as_ntp64().as_nanos()


def image_sample(sample: RawSample) -> tuple[messages.CameraImage, bytes]:
    """The metadata and encoded bytes of a ``camera/image`` sample; InputError if either is wrong."""
    if sample.attachment is None:
        raise InputError(f"image sample on {sample.key} has no CameraImage attachment")
    meta = messages.decode(sample.attachment, messages.CameraImage)
    if sample.encoding.split(";")[0] != meta.encoding:
        raise InputError(f"image sample on {sample.key} has Zenoh encoding {sample.encoding!r} "
                         f"but its metadata says {meta.encoding!r}")
    return meta, sample.payload


def image_to_keep(sample: RawSample) -> bool:
    """Whether an image sample must not be shed (its CameraImage says ``keep``); one that does
    not decode is kept, so that its error is reported."""
    try:
        return image_sample(sample)[0].keep
    except InputError:
        return True


class Bus:
    """An open session with typed helpers; a context manager.

    Every put carries a timestamp of this session, so recorders log the true publish time, and is
    reliable with congestion control BLOCK: a fast publisher waits rather than drops samples.

    Parameters
    ----------
    config : BusConfig
        Where the bus is.

    Raises
    ------
    BusError
        If no router answers or the endpoint cannot be listened on.
    """

    def __init__(self, config: BusConfig = BusConfig()) -> None:
        self.config = config
        self.keys = config.keys
        self.session = open_session(config)
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._lock = threading.Lock()

    def __enter__(self) -> "Bus":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the session (idempotent)."""
        if not self.session.is_closed():
            self.session.close()

    def _publisher(self, key: str) -> zenoh.Publisher:
        with self._lock:
            publisher = self._publishers.get(key)
            if publisher is None:
                # BLOCK, not Zenoh's default DROP: a burst must not lose demonstrations or log data
                publisher = self._publishers[key] = self.session.declare_publisher(
                    key, congestion_control=zenoh.CongestionControl.BLOCK)
            return publisher

    def wait_for_subscribers(self, key: str, timeout_s: float = 5.0) -> None:
        """Block until some subscriber matches ``key``, so that a first put is not lost.

        Parameters
        ----------
        key : str
            The key about to be published.
        timeout_s : float
            s.

        Raises
        ------
        BusError
            If nothing subscribes within ``timeout_s``.
        """
        deadline = time.monotonic() + timeout_s
        while not self._publisher(key).matching_status.matching:
            if time.monotonic() > deadline:
                raise BusError(f"nothing subscribes to {key} after {timeout_s} s")
            time.sleep(0.005)

    def publish(self, key: str, message: messages.Message,
                attachment: messages.Message | bytes | None = None) -> None:
        """Publish a message as JSON with its schema in the Zenoh encoding.

        Parameters
        ----------
        key : str
            Where.
        message : messages.Message
            What.
        attachment : messages.Message or bytes or None
            Sent as the Zenoh attachment.
        """
        self.publish_bytes(key, messages.encode(message), messages.encoding_of(message), attachment)

    def publish_bytes(self, key: str, payload: bytes, encoding: str,
                      attachment: messages.Message | bytes | None = None) -> None:
        """Publish raw bytes (e.g. an encoded image) with their encoding and attachment.

        Parameters
        ----------
        key : str
            Where.
        payload : bytes
            What.
        encoding : str
            Its Zenoh encoding, e.g. "image/png".
        attachment : messages.Message or bytes or None
            Sent as the Zenoh attachment (a message JSON-encoded).
        """
        if isinstance(attachment, messages.Message):
            attachment = messages.encode(attachment)
        self._publisher(key).put(payload, encoding=encoding, attachment=attachment,
                                 timestamp=self.session.new_timestamp())

    def publish_image(self, image: bytes, meta: messages.CameraImage) -> None:
        """Publish an encoded camera image on ``camera/image`` with its metadata as attachment.

        Parameters
        ----------
        image : bytes
            PNG or JPEG.
        meta : messages.CameraImage
            Its id, size, encoding (the Zenoh encoding) and camera model.
        """
        self.publish_bytes(self.keys.camera_image(), image, meta.encoding, meta)

    def subscribe(self, key: str, callback: Callable[[RawSample], None]) -> zenoh.Subscriber:
        """Call ``callback(RawSample)`` for every sample on ``key`` (on a Zenoh thread).

        Parameters
        ----------
        key : str
            A key or key expression.
        callback : callable(RawSample)
            Must be quick: it runs on Zenoh's thread.

        Returns
        -------
        zenoh.Subscriber
            ``undeclare()`` it to stop.
        """
        return self.session.declare_subscriber(key, lambda sample: callback(RawSample.from_zenoh(sample)))

    def query(self, key: str, request: messages.Message, reply_type: type[M],
              timeout_s: float = 30.0) -> M:
        """Send ``request`` to the queryable on ``key`` and return its reply.

        Waits (within ``timeout_s``) for a queryable on ``key`` to be known, so a service that has
        just started is not missed.

        Parameters
        ----------
        key : str
            The queryable's key.
        request : messages.Message
            The request.
        reply_type : type of messages.Message
            The reply expected.
        timeout_s : float
            s.

        Returns
        -------
        messages.Message
            The reply, of ``reply_type``.

        Raises
        ------
        BusError
            If nothing answers within ``timeout_s`` or the service answers with an error (its
            reason is in the message).
        InputError
            If the reply does not decode.
        """
        deadline = time.monotonic() + timeout_s
        with self.session.declare_querier(key, timeout=timeout_s) as querier:
            while not querier.matching_status.matching and time.monotonic() < deadline:
                time.sleep(0.005)
            replies = list(querier.get(payload=messages.encode(request),
                                       encoding=messages.encoding_of(request)))
        for reply in replies:
            if reply.ok is not None:
                return messages.decode(reply.ok.payload.to_bytes(), reply_type)
            error = reply.err.payload.to_bytes()
            try:
                reason = messages.decode(error, messages.Error).reason
            except InputError:
                reason = error.decode("utf-8", errors="replace")
            raise BusError(f"the service behind {key} answered with an error: {reason}")
        raise BusError(f"no answer on {key} within {timeout_s} s: is its service running? "
                       f"(`tplfd list` shows the live services)")

    def alive_services(self, timeout_s: float = 1.0) -> list[str]:
        """Names of the services whose liveliness tokens are up in this cell.

        Parameters
        ----------
        timeout_s : float
            s to wait for the tokens' answers.

        Returns
        -------
        list of str
            Sorted.
        """
        replies = self.session.liveliness().get(self.keys.alive_all(), timeout=timeout_s)
        return sorted({self.keys.service_of_alive(str(r.ok.key_expr)) for r in replies if r.ok})


def wait_for_services(bus: Bus, services: Iterable[str], timeout_s: float = 10.0) -> None:
    """Block until every named service has its liveliness token up; BusError after ``timeout_s``."""
    wanted = set(services)
    event = threading.Event()
    seen: set[str] = set()

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            seen.add(bus.keys.service_of_alive(str(sample.key_expr)))
            if wanted <= seen:
                event.set()

    with bus.session.liveliness().declare_subscriber(bus.keys.alive_all(), on_token, history=True):
        if not event.wait(timeout_s):
            raise BusError(f"services {sorted(wanted - seen)} did not come up within {timeout_s} s")
