"""Reading tplfd MCAP logs back as bus samples (the layout is in :mod:`tplfd.record.writer`).

    for sample in read_samples("recordings/teach.mcap", keys="tplfd/*/demo/**"):
        print(sample.key, len(sample.payload))

Files are read as a stream in write order, so a log whose recorder was killed (no summary, a cut
last record) reads up to its last complete chunk.
"""

from __future__ import annotations

import logging
import pathlib
from collections import Counter
from dataclasses import dataclass
from typing import Iterator

import zenoh
from mcap.exceptions import McapError
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from tplfd.errors import InputError
from tplfd.record import foxglove
from tplfd.record.writer import ATTACHMENT_SUFFIX

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RecordedSample:
    """One recorded bus sample.

    Parameters
    ----------
    key : str
        The Zenoh key it was published on.
    payload : bytes
        Its bytes (JSON or an image).
    encoding : str
        Its Zenoh encoding.
    attachment : bytes or None
        Its Zenoh attachment.
    log_time_ns, publish_time_ns : int
        When the recorder received it and when it was published, ns since the Unix epoch.
    """

    key: str
    payload: bytes
    encoding: str
    attachment: bytes | None
    log_time_ns: int
    publish_time_ns: int


def key_filter(keys: str | None):
    """A predicate telling whether a key matches a Zenoh key expression.

    Parameters
    ----------
    keys : str or None
        The key expression; None: every key.

    Returns
    -------
    callable(str) -> bool
        True for a key the expression intersects.

    Raises
    ------
    InputError
        If ``keys`` is not a Zenoh key expression.
    """
    if keys is None:
        return lambda key: True
    try:
        expression = zenoh.KeyExpr(keys)
    except zenoh.ZError as error:
        raise InputError(f"{keys!r} is not a Zenoh key expression: {error}") from None
    return lambda key: expression.intersects(key)


def _records(path: str | pathlib.Path) -> Iterator[tuple[Channel, Message]]:
    """(channel, message) of every message in file order; stops quietly at a truncated end."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise InputError(f"recording {str(path)!r} does not exist")
    channels: dict[int, Channel] = {}
    with open(path, "rb") as stream:
        reader = StreamReader(stream, skip_magic=False)
        try:
            for record in reader.records:
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    yield channels[record.channel_id], record
        except (McapError, EOFError, ValueError) as error:
            # a recorder killed mid-write leaves a partial last record: keep what came before
            log.info("%s ends early (%s): read up to the last complete record", path, error)


def read_samples(path: str | pathlib.Path, keys: str | None = None) -> Iterator[RecordedSample]:
    """The bus samples of a log in write (= receive) order.

    Foxglove views are skipped (but those that carry a sample's bytes: the sample); attachments
    are joined to their samples. A truncated end (a killed recorder) ends the samples quietly.

    Parameters
    ----------
    path : str or pathlib.Path
        The MCAP file.
    keys : str or None
        Only the samples whose key this expression intersects; None: all.

    Yields
    ------
    RecordedSample

    Raises
    ------
    InputError
        If the file does not exist or ``keys`` is not a key expression.
    """
    wanted = key_filter(keys)
    pending: tuple[int, bytes] | None = None   # (sequence, data) of the last attachment
    for channel, message in _records(path):
        topic, payload = channel.topic, message.data
        if topic.startswith("/"):
            if foxglove.KEY_METADATA not in channel.metadata:
                continue
            topic, payload = channel.metadata[foxglove.KEY_METADATA], foxglove.payload_of(payload)
        elif topic.endswith(ATTACHMENT_SUFFIX):
            pending = (message.sequence, message.data)
            continue
        attachment = pending[1] if pending is not None and pending[0] == message.sequence else None
        pending = None
        if wanted(topic):
            yield RecordedSample(key=topic, payload=payload,
                                 encoding=channel.metadata.get("zenoh_encoding", channel.message_encoding),
                                 attachment=attachment, log_time_ns=message.log_time,
                                 publish_time_ns=message.publish_time)


def topic_counts(path: str | pathlib.Path) -> Counter:
    """Number of messages per topic, Foxglove views and attachment channels included.

    Parameters
    ----------
    path : str or pathlib.Path
        The MCAP file.

    Returns
    -------
    collections.Counter
        Topic -> messages.

    Raises
    ------
    InputError
        If the file does not exist.
    """
    return Counter(channel.topic for channel, _ in _records(path))
