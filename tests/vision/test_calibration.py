"""tplfd calibrate on simulated ChArUco images: the goals (reprojection < 0.3 px, table < 0.5 mm) and
the errors that name the image or the touched point, with nothing written."""

import json
import re

import cv2
import numpy as np
import pytest

from tplfd.calibrated import calibrated_camera
from tplfd.calibration import board_from_touches, board_on_table, read_touched
from tplfd.cli import main
from tplfd.errors import InputError
from tplfd.sim import CellConfig
from tplfd.vision.board import BoardSpec
from tplfd.vision.camera import Camera, PinholeCamera

CELL = CellConfig(projection="pinhole")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The board scene of seed 3 (6 views), calibrated from its files as `tplfd evaluate --camera
    calibrated` does: the folder also holds calibrated.json."""
    out = tmp_path_factory.mktemp("calibration")
    calibrated_camera(3, out, CELL, "touched", n_views=6)
    return out


def _table_error(calibrated: Camera, truth: Camera, xy_range) -> float:
    """Worst distance (m) between the two cameras' table points over pixels that see ``xy_range``."""
    grid = np.stack(np.meshgrid(np.linspace(*xy_range[0], 15), np.linspace(*xy_range[1], 15)), -1).reshape(-1, 2)
    uv = truth.table_to_pixel(grid)
    return float(np.linalg.norm(calibrated.pixel_to_table(uv) - grid, axis=1).max())


def _run(folder, *args, capsys):
    code = main(["calibrate", str(folder / "table.png"), *args, "--board", str(folder / "board.json")])
    return code, capsys.readouterr()


def _figure(text: str, label: str) -> float:
    line = next(line for line in text.splitlines() if line.startswith(label))
    return float(line.split("reprojection ")[1].split()[0]) if "reprojection" in line else \
        float(line.split(": ")[1].split()[0])


def test_calibration_from_views_and_touched_corners_meets_the_goals(folder, capsys):
    out = folder / "calibrated.json"
    code, printed = _run(folder, *sorted(map(str, folder.glob("view_*.png"))), "--touched",
                         str(folder / "touched.csv"), "--out", str(out), capsys=capsys)
    assert code == 0, printed.err
    assert _figure(printed.out, "intrinsics") < 0.3
    assert _figure(printed.out, "pose over the table") < 0.3
    assert _figure(printed.out, "table points") < 0.5
    calibrated, truth = Camera.load(out), Camera.load(folder / "camera.json")
    assert isinstance(calibrated, PinholeCamera) and calibrated.image_size == (960, 720)
    assert abs(calibrated.K[0, 0] - truth.K[0, 0]) < 3.0
    assert _table_error(calibrated, truth, [(0.3, 0.65), (-0.2, 0.2)]) < 0.5e-3


def test_the_evaluations_calibrated_camera_is_the_written_file_and_close_to_the_truth(folder, tmp_path):
    written, truth = Camera.load(folder / "calibrated.json"), Camera.load(folder / "camera.json")
    assert isinstance(written, PinholeCamera) and written.K[0, 0] != truth.K[0, 0]
    assert _table_error(written, truth, [(0.3, 0.65), (-0.2, 0.2)]) < 0.5e-3
    result, camera = calibrated_camera(4, tmp_path, CELL, "origin", n_views=3)
    assert len(result.touch_residuals) == 0 and result.rms_table < 0.3
    assert _table_error(camera, truth, [(0.3, 0.65), (-0.2, 0.2)]) < 0.5e-3
    with pytest.raises(InputError, match="pinhole cell"):
        calibrated_camera(0, tmp_path, CellConfig(projection="top_view"))
    with pytest.raises(InputError, match="placement must be one of"):
        calibrated_camera(0, tmp_path, CELL, "guessed")


def test_calibration_with_fixed_intrinsics_and_a_given_origin(folder, capsys):
    placement = json.loads((folder / "placement.json").read_text())
    out = folder / "fixed.json"
    x, y = placement["origin_xy"]
    code, printed = _run(folder, "--intrinsics", str(folder / "camera.json"), "--out", str(out),
                         f"--board-origin={x},{y},{placement['theta']}", capsys=capsys)
    assert code == 0, printed.err
    assert "intrinsics:" not in printed.out
    assert _table_error(Camera.load(out), Camera.load(folder / "camera.json"), [(0.25, 0.7), (-0.3, 0.3)]) < 0.3e-3


def test_a_board_not_found_or_cut_off_is_named_and_nothing_written(folder, tmp_path, capsys):
    blank = cv2.imread(str(folder / "table.png"))
    blank[:] = 128
    cv2.imwrite(str(tmp_path / "blank.png"), blank)
    table = cv2.imread(str(folder / "table.png"))
    placement = json.loads((folder / "placement.json").read_text())
    near_origin = board_on_table(placement["origin_xy"], placement["theta"], 0.0) @ [0.06, 0.06, 0.0, 1.0]
    u, v = np.round(Camera.load(folder / "camera.json").table_to_pixel(near_origin[None, :2])[0]).astype(int)
    cut = np.full_like(table, 128)                     # only the board's first squares left in view
    cut[v - 80:v + 80, u - 80:u + 80] = table[v - 80:v + 80, u - 80:u + 80]
    cv2.imwrite(str(tmp_path / "cut.png"), cut)
    for image, message in (("blank.png", "no ChArUco board"), ("cut.png", "board corners found")):
        out = tmp_path / "camera.json"
        code = main(["calibrate", str(tmp_path / image), "--intrinsics", str(folder / "camera.json"),
                     "--board-origin", "0.3,0.1,0", "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and image in err and message in err
        assert not out.exists()


def test_a_board_seen_along_one_row_of_corners_is_a_singular_pose_named_and_nothing_written(folder, tmp_path, capsys):
    spec, table = BoardSpec(), cv2.imread(str(folder / "table.png"))
    placement = json.loads((folder / "placement.json").read_text())
    board_to_base = board_on_table(placement["origin_xy"], placement["theta"], 0.0)
    # a band around the first row of inner corners: whole markers either side, no other row's corners
    x = np.linspace(-0.01, spec.size[0] + 0.01, 40)
    band = np.array([*zip(x, np.full(40, spec.square_m - 0.036)), *zip(x[::-1], np.full(40, spec.square_m + 0.036))])
    on_table = (np.column_stack([band, np.zeros(80), np.ones(80)]) @ board_to_base.T)[:, :2]
    mask = np.zeros(table.shape[:2], np.uint8)
    cv2.fillPoly(mask, [Camera.load(folder / "camera.json").table_to_pixel(on_table).astype(np.int32)], 255)
    strip = np.full_like(table, 128)
    strip[mask > 0] = table[mask > 0]
    cv2.imwrite(str(tmp_path / "strip.png"), strip)
    out = tmp_path / "camera.json"
    code = main(["calibrate", str(tmp_path / "strip.png"), "--intrinsics", str(folder / "camera.json"),
                 "--board-origin", "0.3,0.1,0", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "strip.png: the board corners found lie on one line: the pose is singular" in err
    assert not out.exists()


@pytest.mark.parametrize("argv, message", [
    (["--board-origin", "0.3,0.1", "--table-z", "0"], "needs x,y,theta"),
    (["--board-origin", "0.3,0.1,0", "--table-z", "nan"], "--table-z: needs a finite number"),
])
def test_a_bad_board_origin_or_table_height_is_named_before_any_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["calibrate", str(tmp_path / "table.png"), "--out", str(tmp_path / "camera.json"), *argv])
    assert message in capsys.readouterr().err and not (tmp_path / "camera.json").exists()


def test_intrinsics_need_three_views(folder, tmp_path, capsys):
    code = main(["calibrate", str(folder / "table.png"), str(folder / "view_01.png"), "--board-origin", "0.3,0.1,0",
                 "--out", str(tmp_path / "camera.json")])
    assert code == 2 and "at least 3 views" in capsys.readouterr().err
    assert not (tmp_path / "camera.json").exists()


def test_inconsistent_touched_points_are_named(folder, tmp_path, capsys):
    ids, points = read_touched(folder / "touched.csv")
    spec = BoardSpec()
    _, residuals = board_from_touches(spec, ids, points)
    assert residuals.max() < 1e-3
    moved = points.copy()
    moved[2, 0] += 0.005
    with pytest.raises(InputError, match=f"touched point 3 \\(corner {ids[2]}\\) lies"):
        board_from_touches(spec, ids, moved)
    with pytest.raises(InputError, match="lie on one line"):
        board_from_touches(spec, np.array([0, 1, 2]), points[:3])
    with pytest.raises(InputError, match="do not exist"):
        board_from_touches(spec, np.array([0, 7, 999]), points[:3])
    with pytest.raises(InputError, match=re.escape(f"{tmp_path / 'none.csv'}: cannot read the touched points: "
                                                   "No such file or directory") + "$"):    # the path named once
        read_touched(tmp_path / "none.csv")
    (tmp_path / "moved.csv").write_text("corner,x,y,z\n" + "".join(f"{i},{p[0]},{p[1]},{p[2]}\n" for i, p in zip(ids, moved)))
    code = main(["calibrate", str(folder / "table.png"), "--intrinsics", str(folder / "camera.json"),
                 "--touched", str(tmp_path / "moved.csv"), "--out", str(tmp_path / "camera.json")])
    assert code == 2 and f"touched point 3 (corner {ids[2]})" in capsys.readouterr().err
    assert not (tmp_path / "camera.json").exists()
    lines = (folder / "touched.csv").read_text().splitlines()
    (tmp_path / "bad.csv").write_text("\n".join(lines[:2] + ["5,0.3,nan,0.0"]) + "\n")
    code = main(["calibrate", str(folder / "table.png"), "--intrinsics", str(folder / "camera.json"),
                 "--touched", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "camera.json")])
    assert code == 2 and "bad.csv: row 3" in capsys.readouterr().err
    assert not (tmp_path / "camera.json").exists()


def test_a_file_calibrate_cannot_read_or_write_is_named_and_nothing_written(folder, tmp_path, capsys):
    (tmp_path / "a_file").write_text("")
    (tmp_path / "junk.png").write_text("junk")
    (tmp_path / "bad_board.json").write_text("{")
    views = sorted(map(str, folder.glob("view_*.png")))
    good = {"table": str(folder / "table.png"), "board": str(folder / "board.json"),
            "touched": str(folder / "touched.csv"), "out": str(tmp_path / "camera.json")}
    cases = [("table", str(tmp_path / "none.png"), "none.png: cannot read the image: No such file or directory"),
             ("table", str(tmp_path / "junk.png"), "junk.png: not a PNG, JPEG, BMP or WebP image"),
             ("board", str(tmp_path / "none.json"), "none.json: board file not found"),
             ("board", str(tmp_path / "bad_board.json"), "bad_board.json: not a board description"),
             ("touched", str(tmp_path / "none.csv"), "none.csv: cannot read the touched points"),
             ("out", str(tmp_path / "a_file" / "camera.json"), "camera.json: cannot write the camera: Not a directory"),
             ("out", str(tmp_path), f"{tmp_path}: cannot write the camera: Is a directory")]
    for field, value, message in cases:
        args = {**good, field: value}
        code = main(["calibrate", args["table"], *views, "--board", args["board"], "--touched", args["touched"],
                     "--out", args["out"]])
        err = capsys.readouterr().err
        assert code == 2 and message in err and "Traceback" not in err, (field, value, err)
        assert not (tmp_path / "camera.json").exists()
    code = main(["calibrate", good["table"], "--intrinsics", str(tmp_path / "none.json"), "--board-origin",
                 "0.3,0.1,0", "--out", good["out"]])
    assert code == 2 and capsys.readouterr().err.endswith("none.json: camera file not found\n")
