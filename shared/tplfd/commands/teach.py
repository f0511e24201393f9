"""Train a model from a folder of demonstrations (the training flow of the paper's Figure 4).

    tplfd sim pick_place --out demos/pick_place
    tplfd teach demos/pick_place --model pick_place.model.json --plot teach.png
    tplfd teach demos/glue --model glue.model.json --relevant auto --detector orb
    tplfd teach demos/bolt --model bolt.model.json --config my.toml --set grouping.eps=0.06

The folder holds camera.json, demo_01.png + demo_01.csv (t,x,y,z,g), ... (see tplfd.demos).
Config files are TOML with tables [teach], [vision], [gmm], [grouping], [relevance], [cut_in];
``--set table.field=value`` overrides one field (see tplfd.config).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

from tplfd import config as config_files
from tplfd.outputs import check_output_file


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """--config FILE and --set table.field=value, shared by the commands that train or plan."""
    parser.add_argument("--config", metavar="TOML", help="config file with one table per stage")
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.FIELD=VALUE",
                        help="override one config field (repeatable), e.g. relevance.seed=3")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("demo_dir", help="demonstration folder (camera.json, demo_NN.png, demo_NN.csv)")
    parser.add_argument("--model", required=True, help="model file to write (JSON)")
    parser.add_argument("--relevant", metavar="N|auto",
                        help="number of relevant frames nbRelev (default 2, the paper's), or auto")
    parser.add_argument("--detector", help="feature detector: sift (default), orb, akaze")
    parser.add_argument("--task", help="task name stored in the model (default: the folder's name)")
    parser.add_argument("--plot", metavar="PNG", help="draw features, groups, relevant frames and paths")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--force", action="store_true",
                        help="write the model even when it misses its held-out demonstrations (a warning)")
    add_config_arguments(parser)


def teach_config(args: argparse.Namespace):
    """The TeachConfig of a command line: file, then --set, then the dedicated options."""
    from tplfd.teach_config import TeachConfig

    assignments = list(args.set)
    if getattr(args, "relevant", None):
        value = args.relevant if args.relevant == "auto" else _int(args.relevant, "--relevant")
        assignments.append(f"teach.n_relevant={value!r}".replace("'", '"'))
    if getattr(args, "detector", None):
        assignments.append(f'vision.detector="{args.detector}"')
    return TeachConfig.from_tables(config_files.apply_overrides(config_files.load_toml(args.config), assignments))


def _int(text: str, option: str) -> int:
    from tplfd.errors import InputError

    try:
        return int(text)
    except ValueError:
        raise InputError(f"{option} takes a whole number or 'auto', got {text!r}") from None


def _progress(stage: str, step: int, total: int, message: str) -> None:
    if step == total or stage == "features":
        print(f"  [{stage}] {message}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from tplfd.demos import load_demo_folder
    from tplfd.teach_flow import teach

    check_output_file(args.model, "--model")
    check_output_file(args.plot, "--plot")
    config = teach_config(args)
    demos = load_demo_folder(args.demo_dir)
    task = args.task or pathlib.Path(args.demo_dir).resolve().name
    print(f"teaching {task!r} from {len(demos.images)} demonstrations in {args.demo_dir}", file=sys.stderr)
    start = time.perf_counter()
    model, report = teach(demos, config, task=task, progress=None if args.quiet else _progress, force=args.force)
    model.save(args.model)
    for line in report.lines():
        print(line)
    print(f"model written to {args.model} in {time.perf_counter() - start:.1f} s")
    if args.plot:
        _plot(args.plot, demos, model, report)
        print(f"plot written to {args.plot}")
    return 0


def _plot(png: str, demos, model, report) -> None:
    """The first demonstration with its features, groups, relevant frames, paths and reproduction."""
    import numpy as np

    from tplfd.model import LocatedFrames
    from tplfd.reproduce_flow import reproduce_from_poses
    from tplfd.plot import plot_teach

    diag, camera = report.diagnostics, demos.camera
    relevant = diag["relevant_pos"][0]
    located = LocatedFrames([f.name for f in model.frames], relevant, diag["relevant_ang"][0],
                            support=np.zeros(len(relevant), dtype=int))
    plot_teach(png, demos.images[0], camera, diag["features_uv"][0],
               camera.table_to_pixel(diag["frame_pos"][0]), diag["labels"],
               camera.table_to_pixel(relevant), demos.paths, reproduce_from_poses(model, located))
