"""Bad files and paths on the command line: one clear error naming the file, exit status 2, no
traceback, and output paths checked before the work."""

import json

import cv2
import numpy as np
import pytest

from tplfd import cli
from tplfd.model import MODEL_FORMAT
from tplfd.sim import simulate


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("pick_place")
    simulate("pick_place", out, n_demos=3, n_scenes=1, seed=0)
    return out


def test_an_output_path_in_a_missing_folder_is_refused_before_any_work(folder, tmp_path, capsys):
    # the demonstration folder does not exist either: the output is checked first
    assert cli.main(["teach", str(tmp_path / "no-demos"), "--model", "/nonexistent/dir/m.json"]) == 2
    assert "--model /nonexistent/dir/m.json: the folder /nonexistent/dir does not exist" in capsys.readouterr().err
    assert cli.main(["reproduce", str(tmp_path / "no-model.json"), str(folder / "scene_01.png"),
                     "--out", "/nonexistent/p.csv"]) == 2
    assert "--out /nonexistent/p.csv: the folder /nonexistent does not exist" in capsys.readouterr().err
    assert cli.main(["plan", str(tmp_path / "no-path.csv"), "--out", str(tmp_path)]) == 2
    assert f"--out {tmp_path}: is a folder, not a file" in capsys.readouterr().err


def test_a_model_file_of_random_bytes_is_refused_naming_the_file(folder, tmp_path, capsys):
    model = tmp_path / "random.model.json"
    model.write_bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    assert cli.main(["reproduce", str(model), str(folder / "scene_01.png"), "--out", str(tmp_path / "p.csv")]) == 2
    assert f"{model}: not a model file (not UTF-8 text" in capsys.readouterr().err


def test_a_corrupt_tpgmm_section_is_refused_naming_the_file_and_the_section(folder, tmp_path, capsys):
    model = tmp_path / "corrupt.model.json"
    model.write_text(json.dumps({"format": MODEL_FORMAT, "tpgmm": {"format": 1, "priors": "x"}}))
    assert cli.main(["reproduce", str(model), str(folder / "scene_01.png"), "--out", str(tmp_path / "p.csv")]) == 2
    assert f"{model}: tpgmm section: " in capsys.readouterr().err


def test_a_demonstration_image_of_another_size_is_refused_naming_the_file(folder, tmp_path, capsys):
    import shutil

    copy = tmp_path / "demos"
    shutil.copytree(folder, copy)
    image = cv2.imread(str(copy / "demo_02.png"))
    cv2.imwrite(str(copy / "demo_02.png"), cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2)))
    assert cli.main(["teach", str(copy), "--model", str(tmp_path / "m.json"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{copy / 'demo_02.png'}: an image of {image.shape[1] // 2}x{image.shape[0] // 2} pixels, but " \
           f"demo_01.png is {image.shape[1]}x{image.shape[0]}" in err
    assert not (tmp_path / "m.json").exists()


def test_a_start_out_of_the_workspace_is_refused_before_any_work(folder, tmp_path, capsys):
    assert cli.main(["reproduce", str(tmp_path / "no-model.json"), str(folder / "scene_01.png"),
                     "--out", str(tmp_path / "p.csv"), "--start", "5,5,5"]) == 2
    err = capsys.readouterr().err
    assert "--start 5,5,5: the tool point is above the workspace's top z = 0.6 m" in err
    assert cli.main(["reproduce", str(tmp_path / "no-model.json"), str(folder / "scene_01.png"),
                     "--out", str(tmp_path / "p.csv"), "--start", "5,5,0.3"]) == 2
    assert "--start 5,5,0.3: the tool point has x outside the workspace's" in capsys.readouterr().err
