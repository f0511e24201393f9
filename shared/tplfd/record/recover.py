"""Rewrite an unfinished MCAP file (recorder killed, disk full) as a complete, indexed one.

    tplfd record --recover recordings/cell1_3.mcap            in place
    recover("cell1_3.mcap", out="cell1_3-recovered.mcap")

A recorder killed mid-write leaves no summary, no footer and perhaps a cut last record: our
stream reader reads it, but the official ``mcap`` reader's ``make_reader`` and ``NonSeekingReader``
do not. :func:`recover` reads every complete record in file order (schemas, channels, messages,
metadata, attachments) and writes them into a new file with chunk and message indexes, statistics
and summary, like ``mcap recover``; only a last record cut in the middle is lost. The new file is
written beside the target and renamed over it once complete, so a failure (full disk) leaves the
original as it was; a file damaged earlier than its last record (more than ``MAX_CUT_BYTES`` after
the last complete one) is kept, and recovered beside it as ``NAME.recovered.mcap``. The recorder runs this on the previous file of its series when it starts.
"""

from __future__ import annotations

import logging
import os
import pathlib
from dataclasses import dataclass

from mcap.records import Attachment, Channel, DataEnd, Header, Message, Metadata, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader
from mcap.writer import MCAP0_MAGIC as MAGIC, Writer

from tplfd.errors import InputError
from tplfd.record.series import in_use

log = logging.getLogger(__name__)
MAX_CUT_BYTES = 64 * 2**20   # a cut last chunk is at most this (a chunk of large images); more: damage


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` wrote: the file, its message / channel / metadata / attachment
    counts, why the source ended (``"complete"`` or the reader's error at the cut), the log
    time of its last message (ns since the epoch; 0 if none) and the bytes after the last complete
    record (the cut record, or more if the file is damaged before its end)."""

    path: pathlib.Path
    messages: int
    channels: int
    metadata: int
    attachments: int
    ended: str
    last_log_ns: int
    unread_bytes: int


def is_complete(path: str | pathlib.Path) -> bool:
    """Whether ``path`` ends with the MCAP footer's closing magic (a finished file)."""
    path = pathlib.Path(path)
    try:
        with open(path, "rb") as stream:
            if stream.seek(0, os.SEEK_END) < 2 * MAGIC_SIZE:
                return False
            stream.seek(-MAGIC_SIZE, os.SEEK_END)
            return stream.read(MAGIC_SIZE) == MAGIC
    except OSError as error:
        raise InputError(f"recording {str(path)!r} cannot be read: {error.strerror}") from None


def recover(source: str | pathlib.Path, out: str | pathlib.Path | None = None,
            chunk_size: int = 256 * 1024, max_cut_bytes: int = MAX_CUT_BYTES) -> Recovery:
    """Rewrite ``source`` as a complete MCAP file at ``out`` (default: in place); returns what it
    holds. Raises InputError if ``source`` is missing, not MCAP or being written by a live
    recorder, or ``out`` is another file that exists (never overwritten); OSError if the new file
    cannot be written."""
    source = pathlib.Path(source)
    target = pathlib.Path(out) if out is not None else source
    if not source.is_file():
        raise InputError(f"recording {str(source)!r} does not exist")
    if target != source and target.exists():
        raise InputError(f"{str(target)!r} exists: recover writes a new file, it never overwrites one")
    if in_use(source):
        raise InputError(f"{str(source)!r} is being written by a running recorder: not recovered")
    with open(source, "rb") as stream:
        if stream.read(MAGIC_SIZE) != MAGIC:
            raise InputError(f"{str(source)!r} is not an MCAP recording (no MCAP magic at its start): "
                             f"left as it is")
    temporary = target.with_name(f".{target.name}.recovering")
    try:
        with open(source, "rb") as raw, open(temporary, "wb") as writing:
            reading = _Counting(raw)
            counts = _copy_records(source, reading, Writer(writing, chunk_size=chunk_size))
            writing.flush()
            os.fsync(writing.fileno())
        unread = source.stat().st_size - reading.complete
        if target == source and unread > max_cut_bytes:
            # damaged before its end: more than a cut last record would be lost in place
            target = source.with_name(f"{source.stem}.recovered.mcap")
            if target.exists():
                raise InputError(f"{str(source)!r} is damaged {unread} bytes before its end and "
                                 f"{str(target)!r} exists: recover it with --out")
        os.replace(temporary, target)
    finally:
        temporary.unlink(missing_ok=True)
    return Recovery(target, *counts, unread)


class _Counting:
    """A reader that counts the bytes read (``complete``: up to the last complete record)."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.position = self.complete = 0

    def read(self, size: int = -1) -> bytes:
        data = self.stream.read(size)
        self.position += len(data)
        return data


def _copy_records(source: pathlib.Path, reading, writer: Writer) -> tuple[int, int, int, int, str, int]:
    """Every complete data record of ``reading`` into ``writer`` (finished); the counts."""
    schemas: dict[int, int] = {0: 0}
    channels: dict[int, int] = {}
    counts = {"messages": 0, "metadata": 0, "attachments": 0, "last_log": 0}
    started, ended = False, "complete"
    try:
        for record in StreamReader(reading, skip_magic=False).records:
            reading.complete = reading.position
            if isinstance(record, Header):
                writer.start(profile=record.profile, library=record.library)
                started = True
                continue
            if not started:
                writer.start()
                started = True
            if isinstance(record, DataEnd):   # the summary after it repeats what was copied
                break
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.id not in channels:
                channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                              schemas[record.schema_id], record.metadata)
            elif isinstance(record, Message):
                writer.add_message(channels[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
                counts["messages"] += 1
                counts["last_log"] = max(counts["last_log"], record.log_time)
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, record.metadata)
                counts["metadata"] += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name,
                                      record.media_type, record.data)
                counts["attachments"] += 1
    except OSError:   # the disk (the new file's, or the source's): abort, the original stays
        raise
    except Exception as error:  # any record that does not decode (McapError, zstd, EOF...): the cut
        ended = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
        log.info("%s ends early (%s): recovered what came before", source, ended)
    if not started:
        writer.start()
    writer.finish()
    return (counts["messages"], len(channels), counts["metadata"], counts["attachments"], ended,
            counts["last_log"])
