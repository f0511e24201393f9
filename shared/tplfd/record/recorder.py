"""The recorder: a service that writes every sample of ``tplfd/<cell>/**`` to MCAP.

    with Recorder(BusConfig(), RecordConfig(out="recordings/run.mcap")) as recorder:
        ...                              # everything published meanwhile is in the file
    recorder.writer.files                # the file(s) written

Its liveliness token is ``tplfd/<cell>/alive/recorder``; a sample that cannot be written is
reported on ``tplfd/<cell>/recorder/error`` and recording goes on.
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.service import Service
from tplfd.bus.session import BusConfig, RawSample
from tplfd.record.reader import key_filter
from tplfd.record.writer import RecordConfig, RotatingWriter


def write_sample(sample: RawSample, writer: RotatingWriter) -> None:
    """The recorder's handler: one sample into the log."""
    writer.write(sample)


def flush_tick(writer: RotatingWriter) -> None:
    """The recorder's tick: flush what waited longer than the flush period."""
    writer.flush_if_due()


class Recorder:
    """Records ``keys`` (default: the whole cell) into ``record_config.out``; a context manager."""

    def __init__(self, bus_config: BusConfig, record_config: RecordConfig, keys: str | None = None,
                 name: str = "recorder") -> None:
        keys = keys or bus_config.keys.everything()
        key_filter(keys)  # a clear InputError for a bad expression, before anything opens
        self.writer = RotatingWriter(record_config)
        try:
            self.service = Service(name, bus_config, state=self.writer)
        except BaseException:
            self.writer.close()
            raise
        self.service.on_message(keys, RawSample, write_sample)
        self.service.every(record_config.flush_period_s / 2, flush_tick)

    def run_forever(self, stop: threading.Event | None = None) -> None:
        """Record until ``stop`` is set (None: until SIGINT / SIGTERM), then close the file with
        its summary."""
        try:
            self.service.run_forever(stop)
        finally:
            self.writer.close()

    def close(self) -> None:
        """Write what was received, close the session and the file."""
        self.service.close()
        self.writer.close()

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """The recording options shared by this service and ``tplfd record``."""
    parser.add_argument("--out", required=True, metavar="FILE.mcap", help="the MCAP file to write")
    parser.add_argument("--keys", default=None, metavar="EXPR",
                        help="key expression to record (default: tplfd/<cell>/**)")
    parser.add_argument("--rotate-mb", type=float, default=None, help="new file after this many MB")
    parser.add_argument("--rotate-s", type=float, default=None, help="new file after this many seconds")
    parser.add_argument("--flush-s", type=float, default=0.5, metavar="S",
                        help="flush to disk at least every S seconds (what a crash may lose; default 0.5)")
    parser.add_argument("--no-foxglove", action="store_true", help="skip the Foxglove views")


def record_config_from_args(args: argparse.Namespace) -> RecordConfig:
    return RecordConfig(out=args.out, foxglove=not args.no_foxglove, flush_period_s=args.flush_s,
                        rotate_bytes=None if args.rotate_mb is None else int(args.rotate_mb * 1e6),
                        rotate_s=args.rotate_s)
