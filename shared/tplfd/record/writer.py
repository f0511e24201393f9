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
  (:mod:`tplfd.record.foxglove`); replay skips topics starting with ``/``.

Small chunks, flushed at least every ``flush_period_s``, so a recorder killed with SIGKILL leaves a
file that the ``mcap`` reader reads up to its last flush (the default 1 MiB chunk loses everything).
"""

from __future__ import annotations

import json
import pathlib
import threading
import time
from dataclasses import dataclass
from typing import BinaryIO

from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from tplfd.bus import messages
from tplfd.bus.session import RawSample
from tplfd.errors import InputError
from tplfd.record import foxglove

ATTACHMENT_SUFFIX = "#attachment"
PROFILE = "tplfd"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


@dataclass(frozen=True)
class RecordConfig:
    """How the recorder writes.

    out : the file, e.g. ``recordings/teach.mcap``; with rotation the files are
        ``teach-0000.mcap``, ``teach-0001.mcap``, ...
    chunk_size : bytes of messages per MCAP chunk (small: a killed recorder loses at most one)
    flush_period_s : the longest time data stays in memory
    rotate_bytes, rotate_s : start a new file after this many bytes / seconds (None: never)
    foxglove : also write the Foxglove views (images, paths, poses)
    compression : "zstd", "lz4" or "none"
    """

    out: str
    chunk_size: int = 32 * 1024
    flush_period_s: float = 0.5
    rotate_bytes: int | None = None
    rotate_s: float | None = None
    foxglove: bool = True
    compression: str = "zstd"

    def __post_init__(self) -> None:
        if not str(self.out).endswith(".mcap"):
            raise InputError(f"recording file {self.out!r} must end in .mcap")
        if self.chunk_size < 1:
            raise InputError(f"chunk_size must be >= 1 byte, got {self.chunk_size}")
        if not self.flush_period_s > 0:
            raise InputError(f"flush_period_s must be > 0, got {self.flush_period_s}")
        for name in ("rotate_bytes", "rotate_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise InputError(f"{name} must be > 0 or None, got {value!r}")
        if self.compression not in COMPRESSIONS:
            raise InputError(f"compression {self.compression!r} is not one of {', '.join(COMPRESSIONS)}")

    def file(self, index: int | None) -> pathlib.Path:
        """The path of file ``index`` of a rotating recording (None: no rotation)."""
        out = pathlib.Path(self.out)
        return out if index is None else out.with_name(f"{out.stem}-{index:04d}.mcap")

    @property
    def rotates(self) -> bool:
        return self.rotate_bytes is not None or self.rotate_s is not None


class McapSampleWriter:
    """Writes bus samples into one MCAP file (see the module doc for the layout)."""

    def __init__(self, path: str | pathlib.Path, config: RecordConfig) -> None:
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream: BinaryIO = open(self.path, "wb")
        self._writer = Writer(self._stream, chunk_size=config.chunk_size,
                              compression=COMPRESSIONS[config.compression])
        self._writer.start(profile=PROFILE, library="tplfd")
        self._foxglove = config.foxglove
        self._channels: dict[tuple[str, str], int] = {}
        self._schemas: dict[str, int] = {}
        self._sequence = 0
        self.message_count = 0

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
        channel = self._channel(sample.key, sample.encoding)
        self._writer.add_message(channel, log_time, sample.payload, publish_time, self._sequence)
        self.message_count += 1
        if self._foxglove:
            for topic, proto in foxglove.views(sample):
                self._writer.add_message(self._proto_channel(topic, proto), log_time,
                                         proto.SerializeToString(), publish_time, self._sequence)

    def flush(self) -> None:
        """Finish the chunk in progress and push everything to the operating system."""
        self._writer.flush()

    def close(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if not self._stream.closed:
            self._writer.finish()
            self._stream.close()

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

    def _proto_channel(self, topic: str, proto) -> int:
        key = (topic, proto.DESCRIPTOR.full_name)
        channel = self._channels.get(key)
        if channel is None:
            name = proto.DESCRIPTOR.full_name
            if name not in self._schemas:
                self._schemas[name] = register_schema(self._writer, type(proto))
            channel = self._writer.register_channel(topic, "protobuf", self._schemas[name])
            self._channels[key] = channel
        return channel


def _attachment_encoding(attachment: bytes) -> str:
    """The encoding of an attachment: a tplfd message's JSON encoding if it is one, else bytes."""
    try:
        return messages.encoding_of(messages.decode(attachment))
    except InputError:
        return "application/octet-stream"


class RotatingWriter:
    """A recording of one or more files (rotated by size or time), flushed regularly; thread-safe.

    files : the paths written so far, in order
    """

    def __init__(self, config: RecordConfig) -> None:
        self.config = config
        self.files: list[pathlib.Path] = []
        self.message_count = 0
        self._lock = threading.Lock()
        self._last_flush = time.monotonic()
        self._open()

    def _open(self) -> None:
        self._file = McapSampleWriter(self.config.file(len(self.files) if self.config.rotates else None),
                                      self.config)
        self._opened = time.monotonic()
        self.files.append(self._file.path)

    def write(self, sample: RawSample) -> None:
        with self._lock:
            self._file.write(sample)
            self.message_count += 1
            if self._rotation_due():
                self._file.close()
                self._open()
            elif time.monotonic() - self._last_flush >= self.config.flush_period_s:
                self._flush()

    def flush_if_due(self) -> None:
        """Flush if the last flush is older than ``flush_period_s`` (call it from a timer)."""
        with self._lock:
            if time.monotonic() - self._last_flush >= self.config.flush_period_s:
                self._flush()

    def _flush(self) -> None:
        self._file.flush()
        self._last_flush = time.monotonic()

    def _rotation_due(self) -> bool:
        config = self.config
        return ((config.rotate_bytes is not None and self._file.bytes_written >= config.rotate_bytes)
                or (config.rotate_s is not None and time.monotonic() - self._opened >= config.rotate_s))

    def close(self) -> None:
        with self._lock:
            self._file.close()
