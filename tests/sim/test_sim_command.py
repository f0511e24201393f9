"""``tplfd sim`` end to end: the folder it writes passes the folder contract."""

import numpy as np
import pytest

from tplfd import cli
from tplfd.demos import load_demo_folder, load_scenes
from tplfd.sim import CellConfig, make_task


def test_sim_command_writes_a_loadable_deterministic_folder(tmp_path, capsys):
    args = ["sim", "battery_in_holder", "--demos", "2", "--scenes", "2", "--seed", "5"]
    assert cli.main(args + ["--out", str(tmp_path / "a")]) == 0
    assert "2 demonstrations" in capsys.readouterr().out
    demos = load_demo_folder(tmp_path / "a")
    assert demos.names == ["demo_01", "demo_02"]
    assert demos.camera.perspective and demos.camera.to_dict() == CellConfig().camera.to_dict()   # the true pinhole
    scenes = load_scenes(tmp_path / "a")
    assert scenes.task == "battery_in_holder" and len(scenes.truths) == 2
    assert scenes.relevant == ["battery", "holder"]
    assert set(scenes.poses) == {"demo_01", "demo_02", "scene_01", "scene_02"}
    assert set(scenes.poses["scene_01"]) == set(make_task("battery_in_holder").part_names)
    # the path of each demonstration starts near the usual start and picks the battery
    for path, name in zip(demos.paths, demos.names):
        closing = np.nonzero(path[:, 4] > 0.5)[0][0]
        battery = scenes.poses[name]["battery"]
        assert np.linalg.norm(path[closing, 1:3] - battery[:2]) < 1.5e-3
    assert cli.main(args + ["--out", str(tmp_path / "b")]) == 0
    for file in sorted((tmp_path / "a").iterdir()):
        assert file.read_bytes() == (tmp_path / "b" / file.name).read_bytes(), file.name
    assert cli.main(["sim", "glue", "--demos", "1", "--scenes", "0", "--projection", "top_view",
                     "--out", str(tmp_path / "c")]) == 0
    assert not load_demo_folder(tmp_path / "c").camera.perspective      # the ideal camera


def test_sim_command_rejects_bad_arguments(tmp_path, capsys):
    assert cli.main(["sim", "juggle", "--out", str(tmp_path)]) == 2
    assert "unknown task 'juggle'" in capsys.readouterr().err
    assert cli.main(["sim", "glue", "--out", str(tmp_path), "--demos", "0"]) == 2
    assert "--demos" in capsys.readouterr().err


def test_sim_command_takes_config_overrides(tmp_path, capsys):
    out = tmp_path / "small"
    args = ["sim", "glue", "--out", str(out), "--demos", "1", "--scenes", "0",
            "--set", "cell.image_size=[240, 320]", "--set", "cell.metres_per_pixel=0.0022",
            "--set", "cell.camera_focal_px=400",   # the small image's pinhole still sees the table
            "--set", "demonstrator.rate_hz=10"]
    assert cli.main(args) == 0
    demos = load_demo_folder(out)
    assert demos.images[0].shape == (240, 320, 3)
    assert np.median(np.diff(demos.paths[0][:, 0])) == pytest.approx(0.1)
    assert cli.main(["sim", "glue", "--out", str(out), "--set", "cell.colour=1"]) == 2
    assert "unknown field" in capsys.readouterr().err
