"""Accuracy of the whole pipeline on simulated tasks (issue 3): teach, reproduce new scenes, compare.

    tplfd evaluate pick_place
    tplfd evaluate all --seeds 0,1,2 --demos 5 --scenes 5 --markdown accuracy.md
    tplfd evaluate all --seeds 0,1,2,3,4,5,6 --jobs 2 --json numbers.json    # docs/accuracy.md
    tplfd evaluate glue bolt --relevant auto --detector orb --set gmm.auto_range=[4,20]
    tplfd evaluate sort_boards bolt --look plain --table stone       # parts of one matte colour each
    tplfd evaluate battery_in_holder --look plain --side-light 1     # walls lit from the side
    tplfd evaluate glue --camera-file calib/camera.json         # a calibrated camera (the pinhole's)
    tplfd evaluate glue --projection top_view                     # the ideal camera
    tplfd evaluate all --camera calibrated --seeds 0,1 --scenes 3  # calibrated vs true camera (issue 9)

For each task and seed the demonstrations and the new scenes are simulated in memory (the seeds of
``tplfd sim``), a model is taught with the default TeachConfig (changed only by the options given),
each new scene is reproduced without cut-in and compared with its true path on their key events.
Prints, per task, how many scenes were reproduced, whether the chosen frames ride on the task's
parts, the errors at the parts and at grasp/release (mean / worst), and the same errors on the
demonstrations with all lead frames vs the relevant ones (the paper's Table 2). For a task that
carries a part (issue 11): the yaw error at grasp/release and the task outcome after the executed
trajectory (the path cut in from home, planned for the simulated UR5, the part carried on the tool
poses of every sample: tplfd.evaluate.executed_outcome), with the reproduced path's own beside it.

``--camera calibrated`` (tplfd.calibrated): per seed, the cell's ChArUco board scene is rendered and
calibrated from its files as ``tplfd calibrate`` does (``--board-placement touched``: from the
touched corners, default; ``origin``: the board's origin given), and every task-seed is evaluated
with the true camera model and with the written camera.json; prints the calibration's figures and
the per-scene difference at the parts (calibrated - true) beside the usual tables of both runs.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import pathlib
import sys
import tempfile

from tplfd.commands.teach import add_config_arguments, teach_config
from tplfd.errors import InputError


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        seeds = []
    if not seeds:
        raise argparse.ArgumentTypeError(f"needs comma-separated whole numbers, got {text!r}")
    return seeds


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("task", nargs="+", help="task name(s), or 'all' (see `tplfd sim --help`)")
    parser.add_argument("--seeds", type=_seeds, default=[0, 1, 2], help="seeds, e.g. 0,1,2 (default)")
    parser.add_argument("--demos", type=int, default=5, help="demonstrations per seed (default 5)")
    parser.add_argument("--scenes", type=int, default=5, help="new scenes per seed (default 5)")
    parser.add_argument("--relevant", metavar="N|auto", help="nbRelev (default: the TeachConfig's)")
    parser.add_argument("--detector", help="feature detector: sift (default), orb, akaze")
    parser.add_argument("--markdown", metavar="FILE", help="write the tables to this Markdown file")
    parser.add_argument("--json", metavar="FILE", help="write every seed's numbers to this JSON file")
    parser.add_argument("--jobs", type=int, default=1,
                        help="task-seeds evaluated at once, each in its own process (default 1)")
    parser.add_argument("--look", choices=("textured", "plain", "mixed"), default="textured",
                        help="the simulated parts' look (default textured; plain: one matte colour each)")
    parser.add_argument("--table", choices=("wood", "stone", "brick"), default="wood",
                        help="the simulated table top (default wood)")
    parser.add_argument("--side-light", type=float, default=0.0, metavar="S",
                        help="a lamp from the side at an azimuth drawn per scene (CellConfig.side_light, "
                             "0..2; default 0: none): the walls facing it lit up to brighter than the top")
    parser.add_argument("--projection", choices=("pinhole", "top_view"),
                        help="the simulated camera (default pinhole, tplfd.sim.CellConfig; top_view: the ideal camera)")
    parser.add_argument("--camera-file", metavar="CAMERA_JSON",
                        help="teach and reproduce with this camera model (e.g. from `tplfd calibrate` on "
                             "`tplfd sim calibration` images) instead of the cell's true one")
    parser.add_argument("--camera", choices=("true", "calibrated"), default="true",
                        help="calibrated: also calibrate the cell's camera from its board images (`tplfd sim "
                             "calibration` + `tplfd calibrate`, per seed) and compare with the true model, "
                             "scene by scene (default true: the true model only)")
    parser.add_argument("--board-placement", choices=("touched", "origin"), default="touched",
                        help="with --camera calibrated: the board placed by touched corners (default) or by "
                             "its origin given")
    parser.add_argument("--calibration-dir", metavar="DIR",
                        help="with --camera calibrated: keep the board images and camera.json files here "
                             "(DIR/seed_S; default a temporary folder)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    add_config_arguments(parser)


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _evaluate(job: tuple):
    """One task-seed (a module-level function, so that a process pool can run it)."""
    from tplfd.evaluate import evaluate_seed

    task, seed, n_demos, n_scenes, config, cell, camera, label, quiet = job
    say = None if quiet else (lambda message: _say(f"[{label}] {message}")) if label else _say
    return evaluate_seed(task, seed, n_demos, n_scenes, config, say, cell, camera)


def _calibrations(args: argparse.Namespace, cell, folder: pathlib.Path) -> tuple[dict, dict]:
    """{seed: calibrated Camera} and {seed: its figures}, each seed's board scene calibrated in folder/seed_S."""
    from tplfd.calibrated import calibrated_camera, calibration_figures

    cameras, figures = {}, {}
    for seed in args.seeds:
        result, camera = calibrated_camera(seed, folder / f"seed_{seed}", cell, args.board_placement)
        cameras[seed], figures[seed] = camera, calibration_figures(result, camera, cell.camera)
        if not args.quiet:
            _say(f"calibration seed {seed}: " + "; ".join(result.lines()))
    return cameras, figures


def run(args: argparse.Namespace) -> int:
    from tplfd.evaluate import summarise_task, table_lines
    from tplfd.sim import TASKS, CellConfig
    from tplfd.vision.camera import Camera

    tasks = list(TASKS) if args.task == ["all"] else args.task
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise InputError(f"unknown task(s) {unknown}; known: {', '.join(TASKS)} (or 'all')")
    if args.demos < 2:
        raise InputError(f"--demos must be at least 2, got {args.demos}")
    if args.scenes < 1:
        raise InputError(f"--scenes must be at least 1, got {args.scenes}")
    if args.jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {args.jobs}")
    config = teach_config(args)
    cell = CellConfig(look=args.look, table=args.table, side_light=args.side_light,
                      **({"projection": args.projection} if args.projection else {}))
    if args.camera == "calibrated" and args.camera_file:
        raise InputError("--camera calibrated calibrates the cell's camera itself: leave out --camera-file")
    camera = Camera.load(args.camera_file) if args.camera_file else None
    runs = [(None, "")]
    if args.camera == "calibrated":
        with tempfile.TemporaryDirectory(prefix="tplfd-calibration-") as scratch:
            cameras, figures = _calibrations(args, cell, pathlib.Path(args.calibration_dir or scratch))
        runs = [(None, "true"), ("calibrated", "calibrated")]
    jobs = [(task, seed, args.demos, args.scenes, config, cell,
             cameras[seed] if kind == "calibrated" else camera, label, args.quiet)
            for task in tasks for seed in args.seeds for kind, label in runs]
    if args.jobs == 1:
        done = [_evaluate(job) for job in jobs]
    else:
        # spawn, not fork: a forked child would inherit the parent's threads (BLAS, torch) mid-state
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(args.jobs, mp_context=context) as pool:
            done = list(pool.map(_evaluate, jobs))
    by_run = {label: [r for r, job in zip(done, jobs) if job[7] == label] for _, label in runs}
    lines, data = [], {}
    for label, run_results in by_run.items():
        results = {task: [r for r in run_results if r.task == task] for task in tasks}
        lines += ([f"## {label} camera", ""] if label else []) + table_lines([summarise_task(r) for r in results.values()])
        lines.append("")
        data[label or "results"] = {task: [r.to_dict() for r in seeds] for task, seeds in results.items()}
    if args.camera == "calibrated":
        from tplfd.calibrated import comparison_lines, scene_differences

        pairs = {task: list(zip(*(([r for r in by_run[label] if r.task == task]) for label in ("true", "calibrated"))))
                 for task in tasks}
        lines = ["## calibrated vs true camera", ""] + comparison_lines(figures, args.board_placement, pairs) + [""] + lines
        data = {"calibration": {str(seed): f for seed, f in figures.items()}, **data,
                "differences": {task: [scene_differences(t, c) for t, c in runs_] for task, runs_ in pairs.items()}}
    else:
        data = data["results"]
    print("\n".join(lines).rstrip())
    if args.markdown:
        pathlib.Path(args.markdown).write_text("\n".join(lines).rstrip() + "\n")
        print(f"tables written to {args.markdown}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(data, indent=1, default=float) + "\n")
        print(f"numbers written to {args.json}")
    return 0
