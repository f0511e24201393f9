"""Calibrate the camera from images of a ChArUco board: writes camera.json (a pinhole model).

    tplfd calibrate table.png view_*.png --board board.json --touched touched.csv --out camera.json
    tplfd calibrate table.png --intrinsics old_camera.json --board-origin 0.32,0.13,-0.14 --out camera.json
    tplfd sim calibration --out calib          # simulated board images to try it on

TABLE_IMAGE shows the board lying flat on the table; VIEWS show it held at several slants (for
the intrinsics: 3 or more images in all, unless --intrinsics gives them). The board's placement
on the table comes from corners the tool touched in teach mode (--touched: CSV corner,x,y,z with
the corner id and the tool point in the robot base frame, 3 or more corners not on one line) or
from its origin given (--board-origin x,y,theta: the board's outer corner, metres, and the angle
of its x axis, radians; --table-z the table's height). Prints the reprojection error (px) and the
table-point error over the board's corners (mm). A board not found, too few corners, a singular
pose or inconsistent touched points is an error naming the image or point; nothing is written.
"""

from __future__ import annotations

import argparse
import math


def _triple(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"needs x,y,theta (three numbers), got {text!r}")
    return values


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"needs a finite number (metres), got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("table_image", help="image of the board lying flat on the table")
    parser.add_argument("views", nargs="*", help="images of the board held at several slants (intrinsics)")
    parser.add_argument("--out", required=True, help="camera.json to write")
    parser.add_argument("--board", help="board.json (squares, square_m, marker_m, dictionary); default 9x7, "
                                        "40 mm squares, 30 mm markers, DICT_5X5_100")
    placement = parser.add_mutually_exclusive_group(required=True)
    placement.add_argument("--touched", metavar="CSV", help="touched corners: corner,x,y,z (base frame, m)")
    placement.add_argument("--board-origin", type=_triple, metavar="X,Y,THETA",
                           help="the board's origin on the table (m) and the angle of its x axis (rad)")
    parser.add_argument("--table-z", type=_finite, default=0.0,
                        help="height of the table in the base frame with --board-origin (default 0)")
    parser.add_argument("--intrinsics", metavar="CAMERA_JSON", help="keep K and dist of this pinhole camera.json")
    parser.add_argument("--fit-k3", action="store_true",
                        help="fit the distortion's k3 too (default k3 = 0, for lenses of mild distortion)")


def run(args: argparse.Namespace) -> int:
    from tplfd.calibration import calibrate_images
    from tplfd.vision.board import BoardSpec

    spec = BoardSpec.load(args.board) if args.board else BoardSpec()
    result = calibrate_images(args.table_image, args.views, spec, touched=args.touched,
                              board_origin=args.board_origin, table_z=args.table_z,
                              intrinsics_file=args.intrinsics, fit_k3=args.fit_k3)
    print("\n".join(result.lines()))
    result.camera.save(args.out)
    print(f"camera written to {args.out}")
    return 0
