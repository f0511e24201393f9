"""The camera service: its pure handler captures from a camera device (the simulator's scenes, a
folder's images), then the real process over a real router on loopback (a capture publishes a
decodable image whose id is the reply's; a bad request is answered on the error key and the
camera goes on)."""

import re
import threading

import cv2
import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus.keys import Keys
from tplfd.bus.session import BusConfig, RawSample, image_sample
from tplfd.errors import BusError, InputError
from tplfd.hw.cameras import camera_config, make_camera
from tplfd.hw.cell import load_camera_config
from tplfd.sim import CellConfig, simulate_demos, simulate_scene
from tplfd_services.camera import CameraState, encode_image, handle_capture, main

from test_robot_service import Collector
from test_teach_mode import service_processes

TASK = "pick_place"


def decoded(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def demo_scene(index: int, n_demos: int = 3) -> dict:
    """The simulated camera's options for demonstration ``index`` of a set of ``n_demos``."""
    return {"task": TASK, "seed": 1, "scene": "demo", "index": index, "n_demos": n_demos}


def state_of(table: dict) -> CameraState:
    """The service's state over the connected device of a ``[camera]`` table."""
    device = make_camera(camera_config(table))
    device.connect()
    return CameraState(Keys("test"), device, device.camera_model().to_dict())


@pytest.fixture(scope="module")
def sim_state() -> CameraState:
    return state_of({"type": "sim", "task": TASK, "seed": 1})


@pytest.fixture(scope="module")
def demo_images() -> list[np.ndarray]:
    return simulate_demos(TASK, n_demos=3, seed=1)[1]


# -- the pure handler, no bus -----------------------------------------------------------------------
def test_a_demonstration_capture_is_the_simulators_scene_published_with_its_metadata(demo_images, sim_state):
    for index in (2, 0):
        answer = handle_capture(m.CaptureRequest(reason=f"demo {index}", image_id=f"d{index}",
                                                 device=demo_scene(index)), sim_state)
        [published] = answer.publish
        assert answer.reply.image_id == f"d{index}" == published.attachment.image_id
        assert answer.reply.reason == f"demo {index}" and answer.reply.keep
        assert published.key == "tplfd/test/camera/image" and published.encoding == "image/png"
        np.testing.assert_array_equal(decoded(published.message), demo_images[index])   # PNG: lossless
    assert (answer.reply.height, answer.reply.width) == demo_images[0].shape[:2]
    assert answer.reply.camera == CellConfig().camera.to_dict()
    # the simulator spreads the parts over a set: demonstration 0 of another set is another scene
    other = handle_capture(m.CaptureRequest(device=demo_scene(0, n_demos=2)), sim_state).publish[0]
    np.testing.assert_array_equal(decoded(other.message), simulate_demos(TASK, n_demos=2, seed=1)[1][0])


def test_a_capture_without_options_is_the_devices_next_image_under_a_new_id(sim_state):
    state = state_of({"type": "sim", "task": "glue", "seed": 2, "index": 4})
    first, second = (handle_capture(m.CaptureRequest(), state) for _ in range(2))
    assert re.fullmatch(r"capture-\d{8}T\d{6}\.\d{3}-0", first.reply.image_id)
    assert second.reply.image_id.endswith("-1") and first.reply.reason == ""
    np.testing.assert_array_equal(decoded(first.publish[0].message), simulate_scene("glue", 2, 4)[0])
    np.testing.assert_array_equal(decoded(second.publish[0].message), simulate_scene("glue", 2, 5)[0])
    # a new scene named in the options, of the device's task and seed unless they are given
    named = handle_capture(m.CaptureRequest(device={"scene": "new", "index": 1}), state)
    np.testing.assert_array_equal(decoded(named.publish[0].message), simulate_scene("glue", 2, 1)[0])


def test_jpeg_capture_is_close_to_the_scene(demo_images, sim_state):
    answer = handle_capture(m.CaptureRequest(encoding="image/jpeg", device=demo_scene(1)), sim_state)
    assert answer.publish[0].message[:2] == b"\xff\xd8" and answer.reply.encoding == "image/jpeg"
    error = np.abs(decoded(answer.publish[0].message).astype(float) - demo_images[1])
    assert error.mean() < 3.0   # grey levels


def test_a_folder_camera_publishes_its_images_with_the_model_of_its_camera_json(tmp_path, demo_images):
    CellConfig().camera.save(tmp_path / "camera.json")
    cv2.imwrite(str(tmp_path / "scene_0.png"), demo_images[0])
    state = state_of({"type": "folder", "folder": str(tmp_path), "camera_json": str(tmp_path / "camera.json")})
    answer = handle_capture(m.CaptureRequest(reason="operator"), state)
    np.testing.assert_array_equal(decoded(answer.publish[0].message), demo_images[0])
    assert answer.reply.camera == CellConfig().camera.to_dict() and answer.reply.reason == "operator"
    with pytest.raises(InputError, match=r"takes no capture options, got \['scene'\]"):
        handle_capture(m.CaptureRequest(device={"scene": "new"}), state)
    with pytest.raises(InputError, match="has no new image"):
        handle_capture(m.CaptureRequest(), state)


def test_bad_captures_are_named(sim_state, tmp_path):
    with pytest.raises(InputError, match="unknown task 'stack'"):
        handle_capture(m.CaptureRequest(device={"task": "stack"}), sim_state)
    with pytest.raises(InputError, match=r"unknown option\(s\) \['colour'\] of this camera"):
        handle_capture(m.CaptureRequest(device={"colour": "red"}), sim_state)
    with pytest.raises(InputError, match="index must be a whole number >= 0, got -1"):
        handle_capture(m.CaptureRequest(device={"index": -1}), sim_state)
    with pytest.raises(InputError, match="demonstration index 3 is not in a set of n_demos=3"):
        handle_capture(m.CaptureRequest(device=demo_scene(3)), sim_state)
    with pytest.raises(InputError, match="scene must be one of"):
        handle_capture(m.CaptureRequest(device={"scene": "old"}), sim_state)
    with pytest.raises(InputError, match="image_id must not be empty"):
        m.CaptureRequest(image_id=" ")
    with pytest.raises(InputError, match="image encoding 'image/gif' is not one of image/png, image/jpeg"):
        encode_image(np.zeros((4, 4, 3), np.uint8), "image/gif")
    with pytest.raises(InputError, match="no camera model: set camera_json"):   # before any bus
        main(BusConfig(cell="test"), camera_config({"type": "folder", "folder": str(tmp_path)}))


def test_the_camera_of_a_cell_file_and_its_overrides(tmp_path):
    cell = tmp_path / "cell.toml"
    cell.write_text('[camera]\ntype = "sim"\ntask = "glue"\n[camera.cell]\nlook = "plain"\n')
    config = load_camera_config(cell, {"type": "folder"}, ['cell.projection="top_view"', "seed=3"])
    assert (config.task, config.seed, config.cell) == ("glue", 3, {"look": "plain", "projection": "top_view"})
    assert make_camera(config).cell == CellConfig(look="plain", projection="top_view")
    assert load_camera_config(None, {"type": "sim"}).cell == {}
    with pytest.raises(InputError, match=r"\[camera.cell\] has unknown field\(s\) \['zoom'\]"):
        make_camera(load_camera_config(cell, None, ["cell.zoom=2"]))
    with pytest.raises(InputError, match="task is a value, not a table"):
        load_camera_config(cell, None, ["task.name=x"])
    cell.write_text('camera = "usb"\n')
    with pytest.raises(InputError, match=r"\[camera\] must be a table"):
        load_camera_config(cell)


# -- the camera process over a real router --------------------------------------------------------------
class Images:
    """The (CameraImage, pixels) of every ``camera/image`` sample, in arrival order."""

    def __init__(self, bus):
        self.items: list[tuple[m.CameraImage, np.ndarray]] = []
        self._changed = threading.Condition()
        self._subscriber = bus.subscribe(bus.keys.camera_image(), self._add)

    def _add(self, sample: RawSample) -> None:
        meta, data = image_sample(sample)
        with self._changed:
            self.items.append((meta, decoded(data)))
            self._changed.notify_all()

    def wait_for(self, image_id: str, timeout_s: float = 10.0) -> tuple[m.CameraImage, np.ndarray]:
        def found():
            return next((item for item in self.items if item[0].image_id == image_id), None)
        with self._changed:
            assert self._changed.wait_for(lambda: found() is not None, timeout_s), [i[0] for i in self.items]
            return found()


def test_the_camera_service_publishes_the_captured_image_and_survives_a_bad_request(loopback_endpoint,
                                                                                     demo_images):
    with service_processes(loopback_endpoint, "camera") as bus:
        images, errors = Images(bus), Collector(bus, bus.keys.error("camera"))
        with pytest.raises(BusError, match="unknown task 'stack'"):
            bus.query(bus.keys.camera_capture(), m.CaptureRequest(device={"task": "stack"}), m.CameraImage,
                      timeout_s=20.0)
        assert errors.wait_for(lambda e: "unknown task" in e.reason).key == bus.keys.camera_capture()
        reply = bus.query(bus.keys.camera_capture(), m.CaptureRequest(reason="test", device=demo_scene(2)),
                          m.CameraImage, timeout_s=30.0)
        meta, pixels = images.wait_for(reply.image_id)
        assert meta == reply and meta.reason == "test" and meta.camera == CellConfig().camera.to_dict()
        np.testing.assert_array_equal(pixels, demo_images[2])
