"""Turn a path into a jerk-limited UR5 trajectory at the control rate.

    tplfd plan PATH.csv --out TRAJ.csv
    tplfd plan PATH.csv --out TRAJ.csv --tool-offset 0,0,0 --plot traj.png

PATH.csv has the header t,x,y,z,g (robot base frame, m; the tool point, pointing down; g 0 open,
1 closed). TRAJ.csv gets t,q1..q6,x,y,z,g sampled at the control rate, and TRAJ.json beside it
the limits used, the duration, its lower bound and the maximum path deviation. A path the UR5
cannot follow, or one that leaves the cell's workspace (the ``[workspace]`` table of
``--cell-config``, default the simulated cell's: above the table, within reach), exits with
status 2, naming the path row and the reason, and writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses

from tplfd.errors import InputError
from tplfd.motion.config import MotionConfig
from tplfd.outputs import check_output_file


def _offset(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"needs x,y,z in metres, got {text!r}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    defaults = MotionConfig()
    parser.add_argument("path", help="PATH.csv with the header t,x,y,z,g")
    parser.add_argument("--out", required=True, help="TRAJ.csv to write (TRAJ.json beside it)")
    parser.add_argument("--tool-offset", type=_offset, default=defaults.tool_offset,
                        metavar="X,Y,Z", help="tool point in the flange frame tool0, m "
                        f"(default {','.join(map(str, defaults.tool_offset))}; 0,0,0: the flange)")
    parser.add_argument("--rate", type=float, default=defaults.rate, help="control rate, Hz")
    parser.add_argument("--tolerance", type=float, default=defaults.path_tolerance * 1e3,
                        help="path tolerance, mm")
    parser.add_argument("--plot", metavar="PNG", help="also draw joints and tool path")
    parser.add_argument("--cell-config", metavar="CELL.toml",
                        help="the cell file whose [workspace] the path must stay in (default: the "
                             "simulated cell's workspace)")


def run(args: argparse.Namespace) -> int:
    # Kinematics, SciPy and OpenCV only once the command runs (tplfd plan --help stays fast).
    from tplfd.demos import load_path_csv
    from tplfd.hw.safety import check_path_in_workspace
    from tplfd.hw.cell import load_workspace
    from tplfd.motion.files import save_trajectory
    from tplfd.motion.trajectory import plan_trajectory

    check_output_file(args.out, "--out", create_folder=True)   # TRAJ.csv may go to a new folder
    check_output_file(args.plot, "--plot")
    path = load_path_csv(args.path)
    try:
        config = dataclasses.replace(MotionConfig(), tool_offset=args.tool_offset,
                                     rate=args.rate, path_tolerance=args.tolerance / 1e3)
    except InputError as error:
        raise InputError(f"bad option: {error}") from None
    check_path_in_workspace(path[:, 1:4], load_workspace(args.cell_config), what=f"{args.path}: path")
    trajectory = plan_trajectory(path, config)
    csv_path, json_path = save_trajectory(trajectory, args.out)
    if args.plot:
        from tplfd.motion.plot import plot_trajectory

        plot_trajectory(trajectory, path, args.plot)
    print(f"{csv_path}: {len(trajectory.t)} samples at {config.rate:g} Hz, duration "
          f"{trajectory.duration:.3f} s (lower bound {trajectory.lower_bound:.3f} s), max path "
          f"deviation {trajectory.max_deviation * 1e3:.3f} mm; limits in {json_path}")
    return 0
