"""Print benchmark figures; timings live here, never in the test suite.

    tplfd bench learn        EM fit, TP-GMR, grouping, relevance; side by side with gmr / scikit-learn
    tplfd bench vision       features + matching per image, teach and reproduce time, by detector
    tplfd bench motion       IK per point, trajectory generation, Ruckig cycle, simulated UR5 speed
    tplfd bench bus          per-hop latency, image-to-trajectory time, recorder throughput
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
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("area", choices=sorted(AREAS), nargs="+", help="what to benchmark")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")


def run(args: argparse.Namespace) -> int:
    for area in args.area:
        print(f"== tplfd bench {area}")
        importlib.import_module(AREAS[area]).main(quick=args.quick)
    return 0
