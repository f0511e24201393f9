"""Print benchmark figures; timings live here, never in the test suite.

    tplfd bench learn        EM fit, TP-GMR, grouping, relevance; side by side with gmr / scikit-learn
    tplfd bench vision       features + matching per image, teach and reproduce time, by detector
    tplfd bench motion       IK per point, trajectory generation, Ruckig cycle, simulated UR5 speed
    tplfd bench bus          per-hop latency, image-to-trajectory time, recorder throughput
    tplfd bench soak         1 kHz state + 30 Hz images through the whole cell for --minutes
"""

from __future__ import annotations

import argparse
import importlib

AREAS = {
    "learn": "tplfd.bench.learn",
    "vision": "tplfd.bench.vision",
    "motion": "tplfd.bench.motion",
    "bus": "tplfd.bench.bus",
    "sim": "tplfd.bench.sim",
    "soak": "tplfd.bench.soak",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("area", choices=sorted(AREAS), nargs="+", help="what to benchmark")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    parser.add_argument("--minutes", type=float, default=1.0, help="how long the soak runs (default 1)")


def run(args: argparse.Namespace) -> int:
    for area in args.area:
        print(f"== tplfd bench {area}")
        options = {"minutes": args.minutes} if area == "soak" else {}
        importlib.import_module(AREAS[area]).main(quick=args.quick, **options)
    return 0
