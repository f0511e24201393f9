"""Render a simulated task: a demonstration folder with new scenes and their true paths.

    tplfd sim pick_place --out demos/pick_place --demos 5 --scenes 10 --seed 0
    tplfd teach demos/pick_place --model pick_place.model

Tasks: glue, pick_place, sort_boards, handover, battery_holder, battery_in_holder,
battery_contact, bolt. The same seed writes the same files.
"""

from __future__ import annotations

import argparse

from tplfd.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("task", help="task name (see above)")
    parser.add_argument("--out", required=True, help="folder to write (created if missing)")
    parser.add_argument("--demos", type=int, default=5, help="number of demonstrations (default 5)")
    parser.add_argument("--scenes", type=int, default=10,
                        help="number of new scenes with their true paths (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def run(args: argparse.Namespace) -> int:
    from tplfd.sim import simulate

    if args.demos < 1:
        raise InputError(f"--demos must be at least 1, got {args.demos}")
    if args.scenes < 0:
        raise InputError(f"--scenes must be >= 0, got {args.scenes}")
    print(simulate(args.task, args.out, n_demos=args.demos, n_scenes=args.scenes, seed=args.seed))
    return 0
