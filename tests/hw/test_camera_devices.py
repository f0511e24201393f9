"""Camera devices (tplfd.hw.camera, tplfd.hw.cameras): an OpenCV VideoCapture on a video file and a
folder of images, both written by the test, the simulator's camera; configs by type and options as
in deploy/cell.toml's [camera]; bad sources named."""

import threading
import time

import cv2
import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.hw.cameras import FolderCameraConfig, camera_config, camera_types, make_camera
from tplfd.sim import simulate_scene
from tplfd.vision.camera import Camera


def frames(n: int, shape=(48, 64)) -> list[np.ndarray]:
    """n images, each a bright square at another place (so that frames are told apart)."""
    images = []
    for k in range(n):
        image = np.full((*shape, 3), 30, np.uint8)
        image[8:24, 4 + 8 * k:20 + 8 * k] = (40, 200, 250)
        images.append(image)
    return images


def square_column(image: np.ndarray) -> int:
    """The left edge of the bright square (the frame's number, 4 + 8 k)."""
    return int(np.flatnonzero(image[16, :, 2] > 150)[0])


def test_the_types_are_registered_by_name():
    assert camera_types() == ["folder", "opencv", "sim"]
    assert type(camera_config({"type": "folder", "folder": "x"})) is FolderCameraConfig


def test_a_video_file_is_read_frame_by_frame_then_its_end_is_named(tmp_path):
    video = tmp_path / "cell.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    assert writer.isOpened()
    for image in frames(4):
        writer.write(image)
    writer.release()
    with make_camera(camera_config({"type": "opencv", "source": str(video)})) as camera:
        columns = [square_column(camera.read()) for _ in range(4)]
        with pytest.raises(InputError, match="gave no frame after 4"):
            camera.read()
    assert columns == [4, 12, 20, 28]


def test_a_folder_gives_its_images_in_order_and_picks_up_new_ones(tmp_path):
    images = frames(3)
    for k in (0, 1):
        cv2.imwrite(str(tmp_path / f"img_{k}.png"), images[k])
    camera = make_camera(camera_config({"type": "folder", "folder": str(tmp_path), "timeout_s": 5.0}))
    with camera:
        assert [square_column(camera.read()), square_column(camera.read())] == [4, 12]
        later = threading.Timer(0.3, lambda: cv2.imwrite(str(tmp_path / "img_2.png"), images[2]))
        later.start()
        started = time.monotonic()
        assert square_column(camera.read()) == 20          # written 0.3 s after the read began
        assert time.monotonic() - started >= 0.25
        assert camera.last_path.name == "img_2.png"


def test_an_empty_folder_and_a_missing_source_are_named(tmp_path):
    with make_camera(camera_config({"type": "folder", "folder": str(tmp_path)})) as camera:
        with pytest.raises(InputError, match="has no new image"):
            camera.read()
    with pytest.raises(InputError, match="cannot be opened by OpenCV"):
        make_camera(camera_config({"type": "opencv", "source": str(tmp_path / "none.mp4")})).connect()
    with pytest.raises(InputError, match=r"\[camera\]: camera type 'gige' is unknown"):
        camera_config({"type": "gige"})
    with pytest.raises(InputError, match="unknown option"):
        camera_config({"type": "folder", "fps": 30})
    with pytest.raises(InputError, match="not connected"):
        make_camera(camera_config({"type": "folder", "folder": str(tmp_path)})).read()


def test_the_simulator_s_camera_renders_the_new_scenes_with_its_model():
    with make_camera(camera_config({"type": "sim", "task": "glue", "seed": 1, "index": 2})) as camera:
        first, second = camera.read(), camera.read()
        model = camera.camera_model()
    assert np.array_equal(first, simulate_scene("glue", 1, 2)[0])
    assert np.array_equal(second, simulate_scene("glue", 1, 3)[0])
    assert isinstance(model, Camera) and Camera.from_dict(model.to_dict()).to_dict() == model.to_dict()


def test_a_device_without_a_camera_model_says_how_to_get_one(tmp_path):
    with pytest.raises(InputError, match="no camera model: set camera_json"):
        make_camera(camera_config({"type": "folder", "folder": str(tmp_path)})).camera_model()
