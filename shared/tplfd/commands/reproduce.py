"""Reproduce a path for a new scene image with a trained model (the reproduction flow, Figure 4).

    tplfd reproduce pick_place.model.json demos/pick_place/scene_01.png --out path.csv
    tplfd reproduce pick_place.model.json scene.png --start 0.40,0.00,0.30 --out path.csv \\
        --frames-out frames.json --plot path.png

Localises the model's relevant frames in IMAGE, runs TP-GMR, and with ``--start`` (the robot's
current tool point, metres) joins it to the path by the B-spline cut-in, never past the first
gripper event or the first approach to a part. Writes PATH.csv with the header t,x,y,z,g.
A relevant frame that cannot be found exits with status 2, naming it.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time


def _point(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(map(math.isfinite, values)):
        raise argparse.ArgumentTypeError(f"needs x,y,z in metres, got {text!r}")
    return values


def _check_start(start: tuple[float, ...], cell_config: str | None) -> None:
    """InputError unless the --start tool point lies in the cell's workspace (a start out of reach
    would cut in from nowhere the robot can be)."""
    import numpy as np

    from tplfd.errors import InputError
    from tplfd.hw.cell import load_workspace

    found = load_workspace(cell_config).first_outside(np.asarray([start[:3]], dtype=float))
    if found is not None:
        raise InputError(f"--start {','.join(f'{v:g}' for v in start)}: the tool point {found[1]} "
                         f"(the cell's workspace: --cell-config)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="model file written by `tplfd teach`")
    parser.add_argument("image", help="top-view image of the new scene")
    parser.add_argument("--camera", help="camera.json of the new image (default: the model's camera)")
    parser.add_argument("--start", type=_point, metavar="X,Y,Z", help="cut in from this tool point, m")
    parser.add_argument("--out", required=True, help="path CSV to write (t,x,y,z,g)")
    parser.add_argument("--frames-out", metavar="JSON", help="write the localised frames")
    parser.add_argument("--truth", metavar="CSV", help="true path of the scene: print the errors")
    parser.add_argument("--plot", metavar="PNG", help="draw the scene, the frames and the path")
    parser.add_argument("--cell-config", metavar="CELL.toml",
                        help="the cell file whose [workspace] --start must lie in (default: the "
                             "simulated cell's workspace)")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from tplfd.demos import load_path_csv, read_image, write_path_csv
    from tplfd.model import TaskModel
    from tplfd.outputs import check_output_file
    from tplfd.reproduce_flow import reproduce
    from tplfd.vision.camera import Camera

    for path, option in ((args.out, "--out"), (args.frames_out, "--frames-out"), (args.plot, "--plot")):
        check_output_file(path, option)
    if args.start is not None:
        _check_start(args.start, args.cell_config)
    model = TaskModel.load(args.model)
    image = read_image(pathlib.Path(args.image))
    camera = Camera.load(args.camera) if args.camera else model.camera
    start = time.perf_counter()
    path, located = reproduce(model, image, start=args.start, camera=camera, source=args.image)
    elapsed = time.perf_counter() - start
    write_path_csv(args.out, path)
    for name, (x, y), ang, n in zip(located.names, located.pos, located.ang, located.support):
        print(f"{name}: x {x:.4f} m, y {y:.4f} m, angle {np.degrees(ang):.1f} deg ({n} features agree)")
    print(f"{args.out}: {len(path)} points over {path[-1, 0] - path[0, 0]:.2f} s "
          f"({'cut in from ' + ','.join(f'{v:g}' for v in args.start) if args.start else 'no cut-in'}), "
          f"reproduced in {elapsed:.2f} s")
    if args.frames_out:
        pathlib.Path(args.frames_out).write_text(json.dumps(located.to_dict(), indent=2) + "\n")
    truth = load_path_csv(args.truth) if args.truth else None
    if truth is not None:
        from tplfd.evaluate import compare_to_truth

        errors = compare_to_truth(path, truth, camera.table_z)
        print("errors against the truth (mm): " + ", ".join(f"{k} {v * 1e3:.1f}" for k, v in errors.items()))
    if args.plot:
        from tplfd.plot import plot_reproduction

        plot_reproduction(args.plot, image, camera, located.pos, located.names, path, truth)
    return 0

