"""The renderer through the pinhole: top faces at their heights, side walls, the true camera.json, the
ChArUco board scene (`tplfd sim calibration`)."""

import json
import re

import numpy as np
import pytest

from tplfd.demos import load_demo_folder
from tplfd.errors import InputError
from tplfd.sim import CellConfig, Task, make_task, render_scene, simulate
from tplfd.sim.objects import part
from tplfd.sim.scene import label_image
from tplfd.vision.camera import PinholeCamera

PINHOLE = CellConfig(projection="pinhole", noise_sigma=0.0, light_variation=0.0, shadow_strength=0.0)


def _bgr(image, camera, xyz):
    u, v = np.round(camera.point_to_pixel(np.atleast_2d(xyz))).astype(int).T
    return image[v, u].astype(int)


def test_the_glue_line_is_on_the_book_spine_at_the_book_top():
    task = make_task("glue")
    camera = PINHOLE.camera
    for seed in (2, 5):
        poses = task.sample_poses(np.random.default_rng(seed), PINHOLE.table_bounds)
        image = render_scene(task, poses, np.random.default_rng(0), PINHOLE)
        line = task.waypoints[2].world(poses)
        along = line[0] + np.linspace(0.05, 0.95, 20)[:, None] * (line[1] - line[0])
        top = np.column_stack([along[:, :2], np.full(20, part("book").height)])
        bgr = _bgr(image, camera, top)
        assert np.mean((bgr[:, 0] > bgr[:, 2] + 15) & (bgr[:, 2] < 70)) > 0.6   # dark blue spine


def test_a_tall_part_shows_its_side_walls_away_from_the_nadir_and_its_top_where_its_pose_says():
    box = part("box")
    task = Task("one_box", "a box alone", (make_task("pick_place").parts[1],), ())
    camera = PINHOLE.camera
    pose = np.array([0.64, 0.18, 0.3])              # far from the nadir
    labels = label_image(task, {"box": pose}, PINHOLE)
    v, u = np.nonzero(labels == 0)
    seen = len(u) * camera.metres_per_pixel(np.array([[u.mean(), v.mean()]]), box.height) ** 2
    assert seen > 1.15 * box.length * box.width        # top face magnified, plus the walls
    top = camera.table_to_pixel(box.corners(pose), box.height)
    bottom = camera.table_to_pixel(box.corners(pose))
    inside = lambda uv: labels[int(round(uv[1])), int(round(uv[0]))] == 0   # noqa: E731
    assert all(inside(p) for p in 0.9 * top + 0.1 * top.mean(axis=0))
    assert all(inside(p) for p in 0.9 * bottom + 0.1 * bottom.mean(axis=0))   # the foot, seen past the walls
    flat = label_image(task, {"box": pose}, CellConfig(projection="top_view"))   # the ideal view: no walls
    assert (flat == 0).sum() * 0.73e-3 ** 2 == pytest.approx(box.length * box.width, rel=0.03)


def test_a_simulated_folder_carries_the_true_pinhole(tmp_path):
    simulate("bolt", tmp_path, n_demos=1, n_scenes=0, seed=0, cell=PINHOLE)
    camera = load_demo_folder(tmp_path).camera
    assert isinstance(camera, PinholeCamera) and camera.image_size == (960, 720)
    uv = np.random.default_rng(0).uniform([0, 0], [960, 720], (50, 2))
    np.testing.assert_allclose(camera.pixel_to_table(uv, 0.03), PINHOLE.camera.pixel_to_table(uv, 0.03))
    tilt = np.degrees(np.arccos(camera.rotation[2] @ [0.0, 0.0, -1.0]))    # optical axis from the vertical
    assert tilt == pytest.approx(PINHOLE.camera_tilt_deg, abs=1e-6)
    assert camera.centre[2] == pytest.approx(PINHOLE.camera_height, abs=0.02)


def test_sim_calibration_renders_the_charuco_board_scene_through_the_true_camera(tmp_path, capsys):
    from tplfd.calibration import board_on_table, read_touched
    from tplfd.cli import main
    from tplfd.demos import read_image
    from tplfd.vision.board import BoardSpec, detect_board
    from tplfd.vision.camera import Camera

    assert main(["sim", "calibration", "--out", str(tmp_path), "--views", "1", "--seed", "5"]) == 0
    assert "1 slanted views" in capsys.readouterr().out
    camera, spec = Camera.load(tmp_path / "camera.json"), BoardSpec.load(tmp_path / "board.json")
    np.testing.assert_allclose(camera.K, CellConfig().camera.K)                 # the cell's true model
    np.testing.assert_allclose(camera.base_to_camera, CellConfig().camera.base_to_camera)
    placement = json.loads((tmp_path / "placement.json").read_text())
    board_to_base = board_on_table(placement["origin_xy"], placement["theta"], placement["table_z"])
    view = detect_board(read_image(tmp_path / "table.png"), spec, "table.png")
    assert len(view.ids) == len(spec.corners())                            # the whole board lies in view
    truth = camera.table_to_pixel((view.xyz @ board_to_base[:3, :3].T + board_to_base[:3, 3])[:, :2])
    assert np.abs(view.uv - truth).max() < 0.5                              # drawn where the true camera puts it
    ids, touched = read_touched(tmp_path / "touched.csv")
    on_board = spec.corners()[ids] @ board_to_base[:3, :3].T + board_to_base[:3, 3]
    assert 0 < np.abs(touched - on_board).max() < 0.002                     # touched with a hand's error
    assert len(detect_board(read_image(tmp_path / "view_01.png"), spec, "view_01.png").ids) >= 6   # held slanted


def test_a_calibration_folder_or_file_that_cannot_be_written_is_named(tmp_path, capsys):
    from tplfd.cli import main
    from tplfd.demos import write_image
    from tplfd.sim.board import simulate_calibration

    (tmp_path / "a_file").write_text("")
    under_a_file = tmp_path / "a_file" / "calib"
    with pytest.raises(InputError, match=re.escape(f"{under_a_file}: cannot write the folder: Not a directory")):
        simulate_calibration(under_a_file, n_views=0)
    assert main(["sim", "calibration", "--out", str(under_a_file), "--views", "0"]) == 2
    assert f"{under_a_file}: cannot write the folder" in capsys.readouterr().err
    for blocked, what in [("view_01.png", "could not write the image"), ("table.png", "could not write the image"),
                          ("touched.csv", "cannot write the touched corners: Is a directory"),
                          ("board.json", "cannot write the board: Is a directory"),
                          ("placement.json", "cannot write the board's placement: Is a directory"),
                          ("camera.json", "cannot write the camera: Is a directory")]:   # a folder where the file goes
        out = tmp_path / blocked.replace(".", "_")
        (out / blocked).mkdir(parents=True)
        with pytest.raises(InputError, match=re.escape(f"{out / blocked}: {what}")):
            simulate_calibration(out, n_views=1)
    with pytest.raises(InputError, match="board.bmpx: could not write the image: could not find a writer"):
        write_image(tmp_path / "board.bmpx", np.zeros((4, 4), np.uint8))          # no such image format


def test_a_lamp_from_the_side_lights_the_walls_that_face_it_brighter_than_the_top():
    box = part("box")
    task = Task("one_box", "a box alone", (make_task("pick_place").parts[1],), ())
    camera = PINHOLE.camera
    pose = np.array([0.64, 0.18, 0.3])
    top, bottom = camera.table_to_pixel(box.corners(pose), box.height), camera.table_to_pixel(box.corners(pose))
    mids = [(k, (top[k] + top[k - 1]) / 2, (bottom[k] + bottom[k - 1]) / 2) for k in range(4)]
    centre = top.mean(axis=0)
    k, top_mid, bottom_mid = max(mids, key=lambda m: np.dot(m[2] - m[1], m[1] - centre))   # the wall seen widest
    outward = (box.corners(pose)[k] + box.corners(pose)[k - 1]) / 2 - pose[:2]
    facing = np.degrees(np.arctan2(outward[1], outward[0]))
    wall = np.round((top_mid + bottom_mid) / 2).astype(int)
    inside = np.round(0.85 * top_mid + 0.15 * centre).astype(int)

    def grey(config, at):
        image = render_scene(task, {"box": pose}, np.random.default_rng(0), config)
        return float(image[at[1], at[0]].astype(float).mean())

    plain = CellConfig(**{**PINHOLE.__dict__, "look": "plain"})
    dark = grey(plain, wall)
    assert dark < 0.7 * grey(plain, inside)                            # no lamp: a darker shade of the top
    lit = CellConfig(**{**plain.__dict__, "side_light": 1.0, "side_light_azimuth_deg": facing})
    assert grey(lit, wall) > 1.2 * grey(lit, inside)                   # the lamp faces it: brighter than the top
    away = CellConfig(**{**plain.__dict__, "side_light": 1.0, "side_light_azimuth_deg": facing + 180})
    assert grey(away, wall) == pytest.approx(dark, abs=1)              # the lamp behind it: no change
    with pytest.raises(InputError, match="side_light"):
        CellConfig(side_light=3.0)
