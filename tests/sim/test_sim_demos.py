"""The demonstration folder contract: reading, writing, and every bad input named."""

import pathlib
import re

import cv2
import numpy as np
import pytest

from tplfd.demos import load_demo_folder, load_path_csv, load_scenes, write_demo_folder, write_path_csv
from tplfd.errors import InputError
from tplfd.vision.camera import top_view_camera

HEADER = "t,x,y,z,g\n"


def _path(T: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 0.05
    return np.column_stack([t, rng.uniform(0.3, 0.7, (T, 3)), (t > t[T // 2]).astype(float)])


def _image(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 255, (24, 32, 3), dtype=np.uint8)


@pytest.fixture
def folder(tmp_path) -> pathlib.Path:
    """A valid folder of three demonstrations (small images)."""
    write_demo_folder(tmp_path, top_view_camera((0.75, 0.35), 1e-3),
                      [_image(k) for k in range(3)], [_path(10 + k, k) for k in range(3)])
    return tmp_path


def test_folder_round_trip(folder):
    demos = load_demo_folder(folder)
    assert demos.names == ["demo_01", "demo_02", "demo_03"]
    assert [p.name for p in demos.path_files] == ["demo_01.csv", "demo_02.csv", "demo_03.csv"]
    for k in range(3):
        np.testing.assert_array_equal(demos.images[k], _image(k))  # PNG is lossless
        np.testing.assert_allclose(demos.paths[k], _path(10 + k, k), atol=5e-7)
    np.testing.assert_allclose(demos.camera.pixel_to_table([[0, 0]]), [[0.75, 0.35]])


def test_demonstrations_are_ordered_by_number_and_any_image_format(tmp_path):
    top_view_camera((0, 0), 1e-3).save(tmp_path / "camera.json")
    for n in (10, 2, 1):
        cv2.imwrite(str(tmp_path / f"demo_{n}.jpg"), _image(n))
        write_path_csv(tmp_path / f"demo_{n}.csv", _path(5, n))
    demos = load_demo_folder(tmp_path)
    assert demos.names == ["demo_1", "demo_2", "demo_10"]
    assert demos.images[0].shape == (24, 32, 3)


def test_missing_camera_json_is_named(folder):
    (folder / "camera.json").unlink()
    with pytest.raises(InputError, match=re.escape(f"{folder}: no camera.json (a demonstration folder holds")):
        load_demo_folder(folder)


def test_not_a_folder(tmp_path):
    with pytest.raises(InputError, match="not a folder"):
        load_demo_folder(tmp_path / "nothing")


def test_no_demonstrations(tmp_path):
    top_view_camera((0, 0), 1e-3).save(tmp_path / "camera.json")
    with pytest.raises(InputError, match="no demonstrations"):
        load_demo_folder(tmp_path)


@pytest.mark.parametrize("text, problem", [
    ("t,x,y,z\n0,1,2,3\n1,1,2,3\n", "header must be t,x,y,z,g"),
    ("", "header must be"),
    (HEADER + "0,0.5,0.1,0.2,0\n0.1,nan,0.1,0.2,0\n", "NaN"),
    (HEADER + "0,0.5,0.1,0.2,0\n0.1,abc,0.1,0.2,0\n", "line 3: not numeric"),
    (HEADER + "0,0.5,0.1,0.2,0\n", "at least 2 rows"),
    (HEADER + "0,0.5,0.1,0.2,0\n0.1,0.5,0.1,0.2\n", "line 3: expected 5 values"),
    (HEADER + "0,0.5,0.1,0.2,0\n0.1,0.5,0.1,0.2,0\n0.1,0.5,0.1,0.2,0\n", "time must increase"),
    (HEADER + "0,0.5,0.1,0.2,0\n0.1,0.5,0.1,0.2,3\n", "gripper"),
])
def test_bad_path_file_is_named_with_the_problem(folder, text, problem):
    (folder / "demo_02.csv").write_text(text)
    with pytest.raises(InputError, match=problem) as error:
        load_demo_folder(folder)
    assert "demo_02.csv" in str(error.value)


def test_header_with_spaces_and_upper_case_is_accepted(tmp_path):
    file = tmp_path / "p.csv"
    file.write_text("T, X, Y, Z, G\n0,1,2,3,0\n0.5,1,2,3,1\n")
    np.testing.assert_array_equal(load_path_csv(file), [[0, 1, 2, 3, 0], [0.5, 1, 2, 3, 1]])


def test_unpaired_images_and_paths_are_named(folder):
    (folder / "demo_02.csv").unlink()
    cv2.imwrite(str(folder / "demo_07.png"), _image(7))
    write_path_csv(folder / "demo_09.csv", _path(5, 9))
    with pytest.raises(InputError, match="unpaired") as error:
        load_demo_folder(folder)
    message = str(error.value)
    assert "demo_02.png has no demo_02.csv" in message
    assert "demo_07.png has no demo_07.csv" in message
    assert "demo_09.csv has no image" in message


def test_unreadable_image_is_named(folder):
    (folder / "demo_03.png").write_bytes(b"this is not a png")
    with pytest.raises(InputError, match="demo_03.png: not a PNG, JPEG, BMP or WebP image"):
        load_demo_folder(folder)


def test_write_path_rejects_a_bad_array(tmp_path):
    with pytest.raises(InputError, match=r"shape \(T, 5\)"):
        write_path_csv(tmp_path / "p.csv", np.zeros((4, 3)))
    with pytest.raises(InputError, match="time must increase"):
        write_path_csv(tmp_path / "p.csv", np.zeros((4, 5)))


def test_scenes_round_trip_and_missing_truth(tmp_path):
    from tplfd.demos import write_scenes

    write_demo_folder(tmp_path, top_view_camera((0, 0), 1e-3), [_image(0)], [_path(5, 0)])
    demo_poses = [{"cube": np.array([0.4, 0.1, 0.3])}]
    scene_poses = [{"cube": np.array([0.5, -0.1, 1.0])}, {"cube": np.array([0.6, 0.0, -1.0])}]
    write_scenes(tmp_path, [_image(1), _image(2)], [_path(6, 1), _path(7, 2)], "pick_place",
                 demo_poses, scene_poses)
    scenes = load_scenes(tmp_path)
    assert scenes.task == "pick_place" and scenes.names == ["scene_01", "scene_02"]
    np.testing.assert_allclose(scenes.truths[1], _path(7, 2), atol=5e-7)
    np.testing.assert_allclose(scenes.poses["scene_02"]["cube"], [0.6, 0.0, -1.0])
    np.testing.assert_allclose(scenes.poses["demo_01"]["cube"], [0.4, 0.1, 0.3])
    (tmp_path / "truth.json").write_text("{}")
    with pytest.raises(InputError, match="truth.json: malformed"):
        load_scenes(tmp_path)
    (tmp_path / "truth.json").unlink()
    with pytest.raises(InputError, match="truth.json: missing"):
        load_scenes(tmp_path)


def test_a_folder_or_file_that_cannot_be_written_is_named(tmp_path):
    from tplfd.demos import write_scenes
    from tplfd.sim import simulate

    camera, images, paths = top_view_camera((0, 0), 1e-3), [_image(0), _image(1)], [_path(5, 0), _path(6, 1)]
    (tmp_path / "a_file").write_text("")
    under_a_file = tmp_path / "a_file" / "demos"
    with pytest.raises(InputError, match=re.escape(f"{under_a_file}: cannot write the folder: Not a directory")):
        write_demo_folder(under_a_file, camera, images, paths)
    with pytest.raises(InputError, match=re.escape(f"{under_a_file}: cannot write the folder")):
        simulate("pick_place", under_a_file, n_demos=1, n_scenes=0)
    for blocked in ("camera.json", "demo_02.csv"):   # a folder where the file goes
        (tmp_path / blocked).mkdir()
        with pytest.raises(InputError, match=re.escape(f"{tmp_path / blocked}: cannot write the ") + ".*: Is a directory"):
            write_demo_folder(tmp_path, camera, images, paths)
        (tmp_path / blocked).rmdir()
    (tmp_path / "truth.json").mkdir()
    with pytest.raises(InputError, match=re.escape(f"{tmp_path / 'truth.json'}: cannot write the scenes' truth")):
        write_scenes(tmp_path, [_image(1)], [_path(6, 1)], "pick_place", [{}], [{}])
