"""Record bus traffic to MCAP until Ctrl-C, or recover an unfinished recording.

    tplfd record --out recordings/teach.mcap               teach.mcap, or teach_1.mcap if it exists, ...
    tplfd record --keys 'tplfd/cell1/demo/**' --out demos.mcap
    tplfd record --out long.mcap --rotate-mb 256           long.mcap, long_1.mcap, long_2.mcap, ...
    tplfd record --recover recordings/cell1_3.mcap         rewrite a killed recorder's file, indexed
    tplfd record --recover cut.mcap --out whole.mcap       ... into a new file

A recording never overwrites a file: each file is the next free one of the series of --out.
"""

from __future__ import annotations

import argparse
import threading

from tplfd.bus.service import stop_on_signals
from tplfd.bus.options import add_bus_arguments, bus_config_from_args
from tplfd.errors import InputError
from tplfd.record.recorder import Recorder, add_record_arguments, record_config_from_args
from tplfd.record.recover import is_complete, recover


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_record_arguments(parser, out_required=False)
    parser.add_argument("--recover", metavar="FILE.mcap",
                        help="rewrite FILE (left unfinished by a killed recorder or a full disk) as a "
                             "complete, indexed MCAP file, in place or into --out, and exit")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if args.recover:
        return run_recover(args.recover, args.out)
    if not args.out:
        raise InputError("tplfd record needs --out FILE.mcap (or --recover FILE.mcap)")
    stop = threading.Event()
    stop_on_signals(stop)
    recorder = Recorder(bus_config_from_args(args), record_config_from_args(args), args.keys)
    where = recorder.writer.current or f"{args.out} once it can be written ({recorder.writer.failure})"
    print(f"recording {args.keys or recorder.service.keys.everything()} to {where} (Ctrl-C stops)", flush=True)
    recorder.run_forever(stop)
    print(f"{recorder.writer.message_count} samples in {', '.join(map(str, recorder.writer.files))}")
    return 0


def run_recover(source: str, out: str | None) -> int:
    was_complete = is_complete(source)
    try:
        recovery = recover(source, out)
    except OSError as error:
        raise InputError(f"cannot write the recovered file of {source}: {error.strerror or error}") from None
    ended = "it was complete" if was_complete else (f"it ended unfinished ({recovery.ended}), "
                                                    f"{recovery.unread_bytes} bytes unreadable")
    print(f"{recovery.path}: {recovery.messages} messages on {recovery.channels} channels, "
          f"{recovery.metadata} metadata, {recovery.attachments} attachments recovered from {source}; "
          f"{ended}")
    return 0
