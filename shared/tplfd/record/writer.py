"""MCAP writer of bus samples: one channel per key expression, every sample, crash-tolerant.

Layout of a tplfd log:

* channel topic = the Zenoh key (``tplfd/cell1/robot/state``); one channel per (key, Zenoh
  encoding); channel metadata ``zenoh_encoding`` holds the sample's encoding;
* JSON messages (encoding ``application/json;tplfd.X/1``): message encoding ``json``, schema
  ``tplfd.X/1`` embedded as JSON Schema (encoding ``jsonschema``), so Foxglove shows their fields;
* anything else (images, plain bytes, unknown JSON): message encoding = the Zenoh encoding
  (``image/png``), no schema;
* the Zenoh attachment of a sample, if any, is the message right before it on the companion
  channel ``<key>#attachment`` (``#`` cannot occur in a key), with the same sequence number;
* log time = when the recorder received the sample, publish time = the sample's Zenoh timestamp;
* derived views for Foxglove (pictures, 3D paths, poses) on topics ``/foxglove/<key>``
  (:mod:`tplfd.record.foxglove`); replay skips topics starting with ``/``, except
* images are stored once: with the Foxglove views on, a PNG/JPEG sample is only the
  ``foxglove.CompressedImage`` on ``/foxglove/<key>`` carrying its bytes as they came, on a channel
  whose metadata ``zenoh_key`` / ``zenoh_encoding`` name the sample's key and encoding (the reader
  and replay give back the sample); its attachment stays on ``<key>#attachment``;
* with the Foxglove views on, each file starts with the UR5 (:mod:`tplfd.record.robot_model`): its
  URDF as the attachment ``ur5.urdf`` and on ``/robot_description``, its meshes on
  ``/foxglove/robot/model``; a robot/state has its views (tool, links' FrameTransforms)
  at most once per 10 ms of the robot's time (:class:`tplfd.record.foxglove.RecordedViews`);
* gaps the recorder noticed (:mod:`tplfd.record.gaps`) are MCAP metadata records named
  ``tplfd.gap`` (start_ns, end_ns, duration_s, key, cause).

Files are never overwritten: each one is the next of the series of ``out``
(:mod:`tplfd.record.series`). A write that fails (full disk, read-only folder) stops the recording
with one report; it starts again in a new file of the series when a retry (backoff doubling from
``retry_s`` to ``max_retry_s``) can write, and the unfinished file is recovered
(:mod:`tplfd.record.recover`).

Small chunks, flushed at least every ``flush_period_s``, so a recorder killed with SIGKILL leaves a
file that the ``mcap`` reader reads up to its last flush (the default 1 MiB chunk loses everything).
"""

from __future__ import annotations

import json
import logging
import pathlib
import threading
import time
from dataclasses import dataclass
from typing import Callable

from mcap.writer import CompressionType, Writer
from google.protobuf.timestamp_pb2 import Timestamp
from mcap_protobuf.schema import register_schema

from tplfd.bus import messages
from tplfd.bus.session import RawSample
from tplfd.errors import InputError
from tplfd.motion.links import viewer_urdf
from tplfd.record import foxglove, robot_model, series
from tplfd.record.gaps import GAP_METADATA, Gap
from tplfd.record.recover import is_complete, recover

log = logging.getLogger(__name__)

ATTACHMENT_SUFFIX = "#attachment"
PROFILE = "tplfd"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


@dataclass(frozen=True)
class RecordConfig:
    """How the recorder writes.

    Parameters
    ----------
    out : str
        The first file of the series, e.g. ``recordings/teach.mcap``; the next ones (restart,
        rotation, after a write failure) are ``teach_1.mcap``, ``teach_2.mcap``, ...
    chunk_size : int
        Bytes of messages per MCAP chunk (small: a killed recorder loses at most one).
    flush_period_s : float
        s, the longest time data stays in memory.
    rotate_bytes, rotate_s : int or None, float or None
        Start a new file after this many bytes / seconds; None: never.
    foxglove : bool
        Also write the Foxglove views (images, paths, poses, the UR5).
    compression : {"zstd", "lz4", "none"}
        The chunks' compression.
    retry_s, max_retry_s : float
        s; after a write failure, the first retry after ``retry_s``, doubling up to
        ``max_retry_s``.
    gap_s : float
        s; a silence of a periodic stream, or a delay of the recorder itself, longer than this is
        reported as a gap (:mod:`tplfd.record.gaps`).
    backlog_bytes : int
        The most bytes of samples that may wait to be written (the recorder's memory under a
        stream faster than its disk or CPU); what comes beyond is not recorded, and said as a gap
        (:class:`tplfd.bus.service.QueuePolicy` ``max_bytes``).

    Raises
    ------
    InputError
        Naming the field, if one is out of range (``out`` must end in .mcap).
    """

    out: str
    chunk_size: int = 32 * 1024
    flush_period_s: float = 0.5
    rotate_bytes: int | None = None
    rotate_s: float | None = None
    foxglove: bool = True
    compression: str = "zstd"
    retry_s: float = 1.0
    max_retry_s: float = 30.0
    gap_s: float = 1.0
    backlog_bytes: int = 256 * 10**6

    def __post_init__(self) -> None:
        if not str(self.out).endswith(".mcap"):
            raise InputError(f"recording file {self.out!r} must end in .mcap")
        if self.chunk_size < 1:
            raise InputError(f"chunk_size must be >= 1 byte, got {self.chunk_size}")
        for name in ("flush_period_s", "retry_s", "max_retry_s", "gap_s"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not (isinstance(self.backlog_bytes, int) and self.backlog_bytes >= 1):
            raise InputError(f"backlog_bytes must be a whole number >= 1, got {self.backlog_bytes!r}")
        for name in ("rotate_bytes", "rotate_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise InputError(f"{name} must be > 0 or None, got {value!r}")
        if self.compression not in COMPRESSIONS:
            raise InputError(f"compression {self.compression!r} is not one of {', '.join(COMPRESSIONS)}")


class McapSampleWriter:
    """Writes bus samples into one new MCAP file, the next of the series of ``config.out`` (see
    the module doc for the layout). Raises OSError if it cannot be created and started."""

    def __init__(self, config: RecordConfig) -> None:
        self.path, self._stream = series.create_next(config.out)
        try:
            self._writer = Writer(self._stream, chunk_size=config.chunk_size,
                                  compression=COMPRESSIONS[config.compression])
            self._writer.start(profile=PROFILE, library="tplfd")
            self._stream.flush()   # a folder or disk that takes nothing fails here, not later
        except OSError:
            self.abandon()
            self.path.unlink(missing_ok=True)
            raise
        self._foxglove = config.foxglove
        self._views = foxglove.RecordedViews()
        self._channels: dict[tuple, int] = {}
        self._schemas: dict[str, int] = {}
        self._sequence = 0
        self.message_count = 0
        if self._foxglove:
            self._write_robot_model()

    @property
    def bytes_written(self) -> int:
        return self._stream.tell()

    def write(self, sample: RawSample) -> None:
        """Write one sample (and its attachment and Foxglove views) with its log/publish times."""
        log_time = sample.received_ns or time.time_ns()
        publish_time = sample.publish_time_ns or log_time
        self._sequence += 1
        if sample.attachment is not None:
            channel = self._channel(sample.key + ATTACHMENT_SUFFIX, _attachment_encoding(sample.attachment))
            self._writer.add_message(channel, log_time, sample.attachment, publish_time, self._sequence)
        carried = self._foxglove and foxglove.carries_payload(sample)
        if not carried:
            channel = self._channel(sample.key, sample.encoding)
            self._writer.add_message(channel, log_time, sample.payload, publish_time, self._sequence)
        self.message_count += 1
        if self._foxglove:
            for topic, proto in self._views(sample):
                channel = self._proto_channel(topic, proto, sample if carried else None)
                self._writer.add_message(channel, log_time, proto.SerializeToString(), publish_time,
                                         self._sequence)

    def _write_robot_model(self) -> None:
        """The UR5 at the start of the file (:mod:`tplfd.record.robot_model`): its URDF as an
        attachment and on ``/robot_description``, its meshes on ``/foxglove/robot/model``."""
        now = time.time_ns()
        name, media_type = robot_model.URDF_ATTACHMENT
        self._writer.add_attachment(now, now, name, media_type, viewer_urdf().encode())
        schema = self._writer.register_schema(robot_model.DESCRIPTION_SCHEMA, "jsonschema",
                                              json.dumps(robot_model.DESCRIPTION_JSON_SCHEMA).encode())
        channel = self._writer.register_channel(robot_model.DESCRIPTION_TOPIC, "json", schema)
        self._writer.add_message(channel, now, robot_model.description_payload(), now)
        stamp = Timestamp()
        stamp.FromNanoseconds(now)
        for topic, proto in robot_model.model_views(stamp):
            self._writer.add_message(self._proto_channel(topic, proto, None), now, proto.SerializeToString(), now)

    def add_gap(self, gap: Gap) -> None:
        """A ``tplfd.gap`` metadata record (written at once)."""
        self._writer.add_metadata(GAP_METADATA, gap.metadata())
        self._stream.flush()

    def flush(self) -> None:
        """Finish the chunk in progress and push everything to the operating system."""
        self._writer.flush()

    def close(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if not self._stream.closed:
            self._writer.finish()
            self._stream.close()

    def abandon(self) -> None:
        """Close the file as it is, after a write failed (it is left unfinished, to recover)."""
        try:
            self._stream.close()
        except OSError:   # the buffered rest cannot be written either
            pass

    def _channel(self, topic: str, encoding: str) -> int:
        channel = self._channels.get((topic, encoding))
        if channel is None:
            mime, _, schema_name = encoding.partition(";")
            schema_type = messages.BY_NAME.get(schema_name.split("/")[0])
            known = schema_type is not None and schema_type.schema_name() == schema_name
            if mime == messages.JSON_ENCODING and known:
                schema_id = self._json_schema(schema_type)
                message_encoding = "json"
            else:
                schema_id, message_encoding = 0, "json" if mime == messages.JSON_ENCODING else encoding
            channel = self._writer.register_channel(topic, message_encoding, schema_id,
                                                    metadata={"zenoh_encoding": encoding})
            self._channels[(topic, encoding)] = channel
        return channel

    def _json_schema(self, schema_type: type[messages.Message]) -> int:
        name = schema_type.schema_name()
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(
                name, "jsonschema", json.dumps(messages.json_schema(schema_type)).encode())
        return self._schemas[name]

    def _proto_channel(self, topic: str, proto, carried: RawSample | None) -> int:
        """The channel of a Foxglove view; one that carries the sample's bytes names its key and
        encoding in the channel metadata."""
        metadata = {} if carried is None else {foxglove.KEY_METADATA: carried.key,
                                                 foxglove.ENCODING_METADATA: carried.encoding}
        key = (topic, proto.DESCRIPTOR.full_name, tuple(sorted(metadata.items())))
        channel = self._channels.get(key)
        if channel is None:
            name = proto.DESCRIPTOR.full_name
            if name not in self._schemas:
                self._schemas[name] = register_schema(self._writer, type(proto))
            channel = self._writer.register_channel(topic, "protobuf", self._schemas[name], metadata)
            self._channels[key] = channel
        return channel


def _attachment_encoding(attachment: bytes) -> str:
    """The encoding of an attachment: a tplfd message's JSON encoding if it is one, else bytes."""
    try:
        return messages.encoding_of(messages.decode(attachment))
    except InputError:
        return "application/octet-stream"


Report = Callable[[str], None]
FIRST_SAMPLE_WAIT_S = 5.0


class SeriesWriter:
    """A recording as a series of files (:mod:`tplfd.record.series`): rotated by size or time,
    flushed regularly, stopped by a write failure and started again by a retry; thread-safe.

    report : called with a sentence for each problem and recovery (the recorder publishes it on
        its error key); called with the writer's lock held, so it must not call back into it
    files : the paths written so far, in order
    message_count : samples written; not_recorded : samples that arrived while it could not write
    gap_count : gaps recorded (:meth:`add_gap` and its own write failures)
    failure : why it is not recording now ("" while it records)
    """

    def __init__(self, config: RecordConfig, report: Report = log.warning) -> None:
        self.config = config
        self.report = report
        self.files: list[pathlib.Path] = []
        self.message_count = 0
        self.not_recorded = 0
        self.gap_count = 0
        self.failure = ""
        self.recoveries: list[threading.Thread] = []
        self._lock = threading.Lock()
        self._file: McapSampleWriter | None = None
        self._pending_gaps: list[Gap] = []
        self._unfinished: list[pathlib.Path] = []
        self._first_log_ns = 0
        self._first_written = threading.Event()
        self._failed_at_ns = 0
        self._flushed_ns = 0                 # wall time up to which the file is on disk
        self._retry_delay = config.retry_s
        self._retry_at = 0.0
        previous = series.series_files(config.out)
        with self._lock:
            self._open()
        try:
            unfinished = previous and not series.in_use(previous[-1]) and not is_complete(previous[-1])
        except (OSError, InputError) as error:
            unfinished = False
            report(f"the previous file {previous[-1]} of the series cannot be checked: {error}")
        if unfinished:
            self._recover_in_background(previous[-1], gap_since_its_end=True)

    @property
    def recording(self) -> bool:
        return self._file is not None

    @property
    def current(self) -> pathlib.Path | None:
        """The file being written (None while it cannot write)."""
        return None if self._file is None else self._file.path

    def write(self, sample: RawSample) -> None:
        with self._lock:
            if self._file is None:
                self.not_recorded += 1
                return
            try:
                self._file.write(sample)
                if not self._first_log_ns:
                    self._first_log_ns = sample.received_ns or time.time_ns()
                    self._first_written.set()
                self.message_count += 1
                if self._rotation_due():
                    self._file.close()
                    self._file = None
                    self._open()
                elif time.monotonic() - self._last_flush >= self.config.flush_period_s:
                    self._flush()
            except OSError as error:
                self.not_recorded += 1
                self._fail(error)

    def add_gap(self, gap: Gap) -> None:
        """Record a gap in the current file (or the next one, while it cannot write)."""
        with self._lock:
            self._pending_gaps.append(gap)
            self.gap_count += 1
            if self._file is not None:
                self._write_gaps()

    def flush_if_due(self) -> None:
        """Flush if the last flush is older than ``flush_period_s``, or retry after a failure
        when the retry is due (call it from a timer)."""
        with self._lock:
            if self._file is None:
                if time.monotonic() >= self._retry_at:
                    self._open()
            elif time.monotonic() - self._last_flush >= self.config.flush_period_s:
                try:
                    self._flush()
                except OSError as error:
                    self._fail(error)

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                try:
                    self._file.close()
                except OSError as error:
                    self._fail(error)
            self._file = None
        for thread in self.recoveries:
            thread.join()

    # -- internals (the lock held) --------------------------------------------------------------
    def _open(self) -> None:
        """Open the next file of the series; after a failure, report it back or retry later."""
        try:
            self._file = McapSampleWriter(self.config)
        except OSError as error:
            if not self.failure:
                self._fail(error)
            else:
                self._retry_delay = min(2 * self._retry_delay, self.config.max_retry_s)
                self._retry_at = time.monotonic() + self._retry_delay
            return
        self._opened = self._last_flush = time.monotonic()
        self._flushed_ns = time.time_ns()
        self.files.append(self._file.path)
        if self.failure:
            unrecorded = self.not_recorded - self._not_recorded_at_failure
            gap = Gap(self._failed_at_ns, time.time_ns(), cause=(
                f"the recorder could not write ({self.failure}): {unrecorded} samples came while it "
                f"could not, and those since its last flush before it are lost with the end of the "
                f"unfinished file"))
            self.report(f"recording again in {self._file.path} after {gap.duration_s:.1f} s; "
                        f"{unrecorded} samples were not recorded meanwhile")
            self._pending_gaps.append(gap)
            self.gap_count += 1
            self.failure = ""
            self._retry_delay = self.config.retry_s
            for path in self._unfinished:
                self._recover_in_background(path)
            self._unfinished = []
        self._write_gaps()

    def _write_gaps(self) -> None:
        try:
            while self._pending_gaps:
                self._file.add_gap(self._pending_gaps[0])
                self._pending_gaps.pop(0)
        except OSError as error:
            self._fail(error)

    def _fail(self, error: OSError) -> None:
        """Stop writing after ``error``: one report, then retries until a file can be written."""
        where = error.filename or (self._file.path if self._file is not None else self.config.out)
        if self._file is not None:
            self._unfinished.append(self._file.path)
            self._file.abandon()
            self._file = None
        self.failure = f"cannot write {where}: {error.strerror or error}"
        self._failed_at_ns = self._flushed_ns   # what came since the last flush is lost with the file's end
        self._not_recorded_at_failure = self.not_recorded
        self._retry_at = time.monotonic() + self._retry_delay
        self.report(f"recording stopped: {self.failure}; samples are not recorded until a new file "
                    f"of the series can be written (retrying every {self.config.retry_s:g} to "
                    f"{self.config.max_retry_s:g} s)")

    def _recover_in_background(self, path: pathlib.Path, gap_since_its_end: bool = False) -> None:
        """Rewrite the unfinished ``path`` as a complete file, without holding up the recording.

        gap_since_its_end : ``path`` was left by a recorder that stopped unexpectedly before this
            one started: record the time between its last message and now as a gap
        """
        def run() -> None:
            try:
                recovery = recover(path)
            except (OSError, InputError) as error:
                self.report(f"{path} is unfinished and could not be recovered ({error}): run "
                            f"`tplfd record --recover {path}` when there is room")
                return
            log.info("recovered %s: %d messages (%s)", path, recovery.messages, recovery.ended)
            if gap_since_its_end and recovery.last_log_ns:
                self._first_written.wait(FIRST_SAMPLE_WAIT_S)   # the gap ends where this file begins
                gap = Gap(recovery.last_log_ns, self._first_log_ns or time.time_ns(), cause=(
                    f"no recorder ran: the previous one stopped unexpectedly, leaving {path.name} "
                    f"unfinished (recovered: {recovery.messages} messages)"))
                self.report(gap.reason())
                self.add_gap(gap)
        thread = threading.Thread(target=run, name=f"recover-{path.name}", daemon=True)
        self.recoveries.append(thread)
        thread.start()

    def _flush(self) -> None:
        now_ns = time.time_ns()
        self._file.flush()
        self._last_flush = time.monotonic()
        self._flushed_ns = now_ns

    def _rotation_due(self) -> bool:
        config = self.config
        return ((config.rotate_bytes is not None and self._file.bytes_written >= config.rotate_bytes)
                or (config.rotate_s is not None and time.monotonic() - self._opened >= config.rotate_s))
