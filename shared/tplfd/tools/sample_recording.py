"""The sample log of a teach session (``recordings/sample_teach.mcap``), made reproducibly.

    python -m tplfd.tools.sample_recording                     # recordings/sample_teach.mcap
    python -m tplfd.tools.sample_recording --out /tmp/teach.mcap --task glue --endpoint tcp/127.0.0.1:7500

Starts a router on the endpoint unless one answers, launches the recorder, vision and learner of
``deploy/cell.toml`` (each its own process), teaches ``task`` from simulated demonstrations over the
bus (``tplfd.tools.simulated_cell.teach_over_bus``: images as JPEG to keep the log small,
demonstrations, train request) and stops them. The log then holds the demonstrations, images, features, the train
request and reply, the learner's progress and the model; replay it with ``tplfd replay``.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import tempfile

from tplfd.bus.session import Bus
from tplfd.tools.simulated_cell import teach_over_bus
from tplfd.errors import BusError, TplfdError
from tplfd.launch import Launcher, default_cell_file, load_cell_config, with_options

SAMPLE = pathlib.Path(__file__).resolve().parents[3] / "recordings" / "sample_teach.mcap"
TEACH_SERVICES = ("recorder", "vision", "learner")


def teach_cell(cell, out: pathlib.Path, models: pathlib.Path, hands: bool):
    """``cell`` (a CellConfig) with the recorder writing the one file ``out`` (no rotation), the
    learner and planner sharing the folder ``models`` (vision's store in ``models/vision``), vision
    with or without the hand detector."""
    return with_options(cell, {"recorder": {"out": str(out), "rotate-mb": False, "rotate-s": False},
                               "learner": {"models": str(models)}, "planner": {"models": str(models)},
                               "vision": {"no-hands": not hands, "store": str(models / "vision")}})


def record_teach_session(out: pathlib.Path, task: str = "pick_place", n_demos: int = 5, seed: int = 0,
                         endpoint: str | None = None, teach_config: dict | None = None,
                         cell_file: pathlib.Path | None = None):
    """Record one teach session of ``task`` into ``out``; the learner's TrainReply.

    teach_config : overrides sent with the train request (default: the paper's settings, no hand
        frame, as the hand detector's weights may be absent)
    """
    cell = load_cell_config(cell_file or default_cell_file())
    if endpoint:
        cell = dataclasses.replace(cell, bus=dataclasses.replace(cell.bus, endpoint=endpoint))
    with tempfile.TemporaryDirectory() as models:
        cell = teach_cell(cell, out, pathlib.Path(models), hands=False)
        with Launcher(cell, services=TEACH_SERVICES) as launcher:
            missing = sorted(set(TEACH_SERVICES) - set(launcher.wait_until_up(timeout_s=60.0)))
            if missing:
                raise BusError(f"services {missing} did not come up within 60 s (see their output above)")
            with Bus(cell.bus) as bus:
                reply, _ = teach_over_bus(bus, task, n_demos, seed,
                                          teach_config or {"teach": {"hands": "off"}}, encoding="image/jpeg")
    return reply


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=SAMPLE, help=f"the log (default {SAMPLE})")
    parser.add_argument("--task", default="pick_place", help="simulated task (default pick_place)")
    parser.add_argument("--demos", type=int, default=5, help="demonstrations (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated demonstrations")
    parser.add_argument("--endpoint", help="Zenoh router endpoint (default: deploy/cell.toml's)")
    args = parser.parse_args(argv)
    try:
        reply = record_teach_session(args.out, args.task, args.demos, args.seed, args.endpoint)
    except TplfdError as error:
        parser.exit(2, f"sample: error: {error}\n")
    print(f"{args.out}: teach session of {args.task}, {reply.n_demonstrations} demonstrations, "
          f"relevant frames {reply.summary.get('relevant')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
