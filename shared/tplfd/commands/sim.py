"""Render a simulated task: a demonstration folder with new scenes and their true paths.

    tplfd sim pick_place --out demos/pick_place --demos 5 --scenes 10 --seed 0
    tplfd sim glue --out demos/glue --set cell.noise_sigma=4 --set demonstrator.start_spread=0.05
    tplfd sim sort_boards --out demos/plain --look plain --table stone    # parts of one colour each
    tplfd teach demos/pick_place --model pick_place.model
    tplfd sim pick_place --out demos/pp_ideal --projection top_view   # the ideal camera, not the pinhole
    tplfd sim calibration --out calib --views 12     # ChArUco board images for `tplfd calibrate`

Tasks: glue, pick_place, sort_boards, handover, battery_holder, battery_in_holder,
battery_contact, bolt; "calibration" renders the ChArUco board scene instead
(tplfd.sim.board: slanted views, the board on the table, touched corners). The same seed
writes the same files. The camera is a pinhole 1 m above the table, tilted 8 degrees, with mild
lens distortion (camera.json holds its true model); --projection top_view is the ideal camera. A
config file (--config) may hold the tables [cell] (tplfd.sim.CellConfig) and [demonstrator]
(tplfd.sim.DemonstratorConfig).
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
    parser.add_argument("--look", choices=("textured", "plain", "mixed"),
                        help="the parts' look (default textured; plain: one matte colour per part)")
    parser.add_argument("--table", choices=("wood", "stone", "brick"), help="the table top (default wood)")
    parser.add_argument("--projection", choices=("pinhole", "top_view"),
                        help="the camera (default pinhole; top_view: the ideal camera)")
    parser.add_argument("--views", type=int, default=12,
                        help="calibration: slanted views of the board (default 12)")
    parser.add_argument("--config", help="TOML file with [cell] and [demonstrator] tables")
    parser.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=VALUE",
                        help="override one config value, e.g. cell.noise_sigma=3 (repeatable)")


def look_overrides(args: argparse.Namespace) -> list[str]:
    """``--look``, ``--table`` and ``--projection`` as ``cell.`` overrides (they win over the config file)."""
    return [f'cell.{name}="{value}"' for name in ("look", "table", "projection")
            if (value := getattr(args, name, None)) is not None]


def run(args: argparse.Namespace) -> int:
    from tplfd.config import apply_overrides, build, load_toml
    from tplfd.sim import CellConfig, DemonstratorConfig, simulate

    if args.demos < 1:
        raise InputError(f"--demos must be at least 1, got {args.demos}")
    if args.scenes < 0:
        raise InputError(f"--scenes must be >= 0, got {args.scenes}")
    tables = apply_overrides(load_toml(args.config), args.set + look_overrides(args))
    unknown = sorted(set(tables) - {"cell", "demonstrator"})
    if unknown:
        raise InputError(f"tplfd sim knows the config tables [cell] and [demonstrator], not {unknown}")
    cell = build(CellConfig(), tables.get("cell"), "cell")
    demonstrator = build(DemonstratorConfig(), tables.get("demonstrator"), "demonstrator")
    if args.task == "calibration":
        from tplfd.sim.board import simulate_calibration

        print(simulate_calibration(args.out, n_views=args.views, seed=args.seed, config=cell))
        return 0
    print(simulate(args.task, args.out, n_demos=args.demos, n_scenes=args.scenes, seed=args.seed,
                   cell=cell, demonstrator=demonstrator))
    return 0
