"""The recorder: a service that writes every sample of ``tplfd/<cell>/**`` to MCAP.

    with Recorder(BusConfig(), RecordConfig(out="recordings/run.mcap")) as recorder:
        ...                              # everything published meanwhile is in the file(s)
    recorder.writer.files                # the files written (a series: run.mcap, run_1.mcap, ...)

Its liveliness token is ``tplfd/<cell>/alive/recorder``; it publishes a
:class:`~tplfd.bus.messages.RecorderStatus` every second on ``tplfd/<cell>/recorder/status``.
Problems go to ``tplfd/<cell>/recorder/error``, one message each, and the recorder stays up: a
write failure (full disk, read-only folder; retried with a bounded backoff, recording again in a
new file of the series), a gap it could not record (:mod:`tplfd.record.gaps`; also a ``tplfd.gap``
metadata record in the file), a previous file of the series that it could not recover. On start
it recovers the previous file of its series if that was left unfinished (a killed recorder).

Its memory is bounded: at most ``RecordConfig.backlog_bytes`` of samples wait to be written. Under a
stream faster than its disk or CPU, what comes beyond is not recorded (it would only be lost later,
with the process); each such run is a gap, with the number of samples and bytes, and the status
says the backlog and how many samples were shed.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import threading
import time

import zenoh

from tplfd.bus import messages
from tplfd.bus.service import Publication, QueuePolicy, Service, stop_on_signals
from tplfd.bus.session import BusConfig, RawSample
from tplfd.errors import InputError
from tplfd.record.gaps import Gap, GapDetector
from tplfd.record.reader import key_filter
from tplfd.record.writer import RecordConfig, SeriesWriter

log = logging.getLogger(__name__)
STATUS_PERIOD_S = 1.0
REPORT_WAIT_S = 5.0
BACKLOG_TIMEOUT_S = 50.0   # within the launcher's drain_timeout_s (60 s)
QUIET_S = 0.3              # on stop: written until no sample of others came for this long


@dataclasses.dataclass
class RecorderState:
    """What the recorder's handlers share."""

    writer: SeriesWriter
    gaps: GapDetector
    session: zenoh.Session
    status_key: str
    own_keys: tuple[str, ...]                             # its status and error keys
    service: Service                                      # its backlog: Service.backlog, overflows
    keys: str                                             # what it records
    last_status: float = 0.0
    last_foreign_ns: int = 0                              # receive time of the last sample of others
    last_foreign_published_ns: int = 0                    # and its publish time
    unreported: list[Gap] = dataclasses.field(default_factory=list)


def write_sample(sample: RawSample, state: RecorderState) -> None:
    """The recorder's handler: one sample into the log (but its own status, which says nothing
    that the file does not show)."""
    if sample.key == state.status_key:
        return
    if sample.key not in state.own_keys:
        state.last_foreign_ns = sample.received_ns
        state.last_foreign_published_ns = sample.publish_time_ns or sample.received_ns
    state.gaps.on_sample(sample.key, sample.publish_time_ns)
    state.writer.write(sample)


def recorder_tick(state: RecorderState) -> list[Publication]:
    """The recorder's tick: flush (or retry after a failure), report new gaps, and the status
    every ``STATUS_PERIOD_S``."""
    state.writer.flush_if_due()
    info = state.session.info
    connected = bool(info.routers_zid() or info.peers_zid())
    shed = overflow_gaps(state)
    for gap in state.gaps.on_tick(time.time_ns(), time.monotonic_ns(), connected, shed):
        state.writer.add_gap(gap)
        state.unreported.append(gap)
    # reported once samples of others published after the gap arrive (the session is back: a
    # report published while it is still re-establishing is lost, and so would be one sent on the
    # strength of samples that were waiting in the socket while the recorder was stopped), or after
    # REPORT_WAIT_S whatever comes
    due = [gap for gap in state.unreported if state.last_foreign_published_ns > gap.end_ns
           or time.time_ns() - gap.end_ns > REPORT_WAIT_S * 1e9]
    for gap in due:
        state.unreported.remove(gap)
        state.writer.report(gap.reason())
    if time.monotonic() - state.last_status < STATUS_PERIOD_S:
        return []
    state.last_status = time.monotonic()
    writer = state.writer
    backlog, peak, shed_count = state.service.backlog(state.keys)
    status = messages.RecorderStatus(recording=writer.recording, file=str(writer.current or ""),
                                     messages=writer.message_count, not_recorded=writer.not_recorded,
                                     gaps=writer.gap_count, problem=writer.failure, stamp=time.time(),
                                     backlog_bytes=backlog, backlog_peak_bytes=peak, shed=shed_count)
    return [Publication(state.service.keys.status(state.service.name), status)]


def overflow_gaps(state: RecorderState, ended_only: bool = True) -> list[Gap]:
    """The runs of samples shed since the last call because the backlog was full, as gaps."""
    limit = state.writer.config.backlog_bytes
    return [Gap(run.start_ns, run.end_ns, key=state.keys, cause=(
        f"the recorder's backlog was full ({limit / 1e6:g} MB waiting to be written: its disk or CPU is "
        f"slower than the stream): {run.count} samples ({run.n_bytes / 1e6:.1f} MB) not recorded"))
        for run in state.service.overflows(state.keys, ended_only)]


class Recorder:
    """Records bus samples into the series of files of ``record_config.out``; a context manager.

    Parameters
    ----------
    bus_config : BusConfig
        Where the bus is.
    record_config : RecordConfig
        How to write.
    keys : str or None
        The key expression recorded; None: the whole cell (``tplfd/<cell>/**``).
    name : str
        The service name it runs as (its status and error keys).
    streams : tuple of str or None
        Keys of periodic streams whose silences are gaps; None: ``robot/state``.

    Raises
    ------
    InputError
        If ``keys`` is not a key expression.
    BusError
        If no router answers.
    """

    def __init__(self, bus_config: BusConfig, record_config: RecordConfig, keys: str | None = None,
                 name: str = "recorder", streams: tuple[str, ...] | None = None) -> None:
        keys = keys or bus_config.keys.everything()
        key_filter(keys)  # a clear InputError for a bad expression, before anything opens
        self.service = Service(name, bus_config)
        try:
            self.writer = SeriesWriter(record_config, report=self._report)
        except BaseException:
            self.service.close()
            raise
        streams = (bus_config.keys.robot_state(),) if streams is None else streams
        self.service.state = RecorderState(self.writer, GapDetector(record_config.gap_s, streams),
                                           self.service.bus.session, bus_config.keys.status(name),
                                           own_keys=(bus_config.keys.status(name), self.service.error_key),
                                           service=self.service, keys=keys)
        self.service.on_message(keys, RawSample, write_sample, QueuePolicy(max_bytes=record_config.backlog_bytes))
        self.service.every(min(record_config.flush_period_s, record_config.gap_s) / 4, recorder_tick)

    def _report(self, reason: str) -> None:
        try:
            self.service.publish_error(self.service.name, reason)
        except Exception:   # the session is closing: the log line is all there is
            log.warning("%s (not published: the session is closed)", reason)

    def run_forever(self, stop: threading.Event | None = None) -> None:
        """Record until stopped, then write the backlog and close the file with its summary.

        After the stop it writes what was received and what still arrives, until ``QUIET_S``
        without a sample of others (at most ``BACKLOG_TIMEOUT_S`` in all).

        Parameters
        ----------
        stop : threading.Event or None
            Set to stop; None: until SIGINT / SIGTERM.
        """
        if stop is None:
            stop = threading.Event()
            stop_on_signals(stop)
        drained = threading.Event()

        def drain_then_stop() -> None:
            stop.wait()
            deadline = time.monotonic() + BACKLOG_TIMEOUT_S
            # the backlog, and what still arrives (samples a busy recorder has not yet read off
            # its link), until nothing of others came for QUIET_S
            while True:
                self.service.drain(max(0.0, deadline - time.monotonic()))
                quiet = time.time_ns() - self.service.state.last_foreign_ns > QUIET_S * 1e9
                if quiet or time.monotonic() >= deadline:
                    break
                time.sleep(0.05)
            drained.set()
        threading.Thread(target=drain_then_stop, name="recorder-drain", daemon=True).start()
        try:
            self.service.run_forever(drained)
        finally:
            self._close_writer()

    def close(self) -> None:
        """Write what was received, close the session and the file."""
        self.service.close()
        self._close_writer()

    def _close_writer(self) -> None:
        """Close the file, with the gap of a backlog still full at the end."""
        for gap in overflow_gaps(self.service.state, ended_only=False):
            self.writer.add_gap(gap)
            log.warning("%s (not published: the session is closed)", gap.reason())
        self.writer.close()

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def add_record_arguments(parser: argparse.ArgumentParser, out_required: bool = True) -> None:
    """The recording options shared by this service and ``tplfd record``."""
    parser.add_argument("--out", required=out_required, metavar="FILE.mcap",
                        help="the first file of the recording's series; never overwritten: if it "
                             "exists, the next free FILE_1.mcap, FILE_2.mcap, ...")
    parser.add_argument("--keys", default=None, metavar="EXPR",
                        help="key expression to record (default: tplfd/<cell>/**)")
    parser.add_argument("--rotate-mb", type=float, default=None,
                        help="next file of the series after this many MB")
    parser.add_argument("--rotate-s", type=float, default=None,
                        help="next file of the series after this many seconds")
    parser.add_argument("--flush-s", type=float, default=0.5, metavar="S",
                        help="flush to disk at least every S seconds (what a crash may lose; default 0.5)")
    parser.add_argument("--gap-s", type=float, default=1.0, metavar="S",
                        help="report a gap when robot/state or the recorder itself stalls longer (default 1)")
    parser.add_argument("--backlog-mb", type=float, default=256.0, metavar="MB",
                        help="at most this many MB of samples wait to be written; what comes beyond "
                             "is not recorded and said as a gap (default 256)")
    parser.add_argument("--no-foxglove", action="store_true", help="skip the Foxglove views")


def record_config_from_args(args: argparse.Namespace) -> RecordConfig:
    if not args.backlog_mb * 1e6 >= 1:
        raise InputError(f"--backlog-mb must be > 0 (at least a byte), got {args.backlog_mb!r}")
    return RecordConfig(out=args.out, foxglove=not args.no_foxglove, flush_period_s=args.flush_s,
                        rotate_bytes=None if args.rotate_mb is None else int(args.rotate_mb * 1e6),
                        rotate_s=args.rotate_s, gap_s=args.gap_s,
                        backlog_bytes=int(args.backlog_mb * 1e6))
