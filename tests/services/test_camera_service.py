"""The camera service: its pure handler renders the simulator's scenes, then the real process over
a real router on loopback (a capture publishes a decodable image whose id is the reply's; a bad
request is answered on the error key and the camera goes on)."""

import threading

import cv2
import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus.keys import Keys
from tplfd.bus.session import RawSample, image_sample
from tplfd.errors import BusError, InputError
from tplfd.sim import CellConfig, simulate_demos, simulate_scene
from tplfd_services.camera import CameraState, encode_image, handle_capture

from test_robot_service import Collector
from test_teach_mode import service_processes

TASK = "pick_place"


def decoded(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


@pytest.fixture(scope="module")
def demo_images() -> list[np.ndarray]:
    return simulate_demos(TASK, n_demos=3, seed=1)[1]


# -- the pure handler, no bus -----------------------------------------------------------------------
def test_a_demonstration_capture_is_the_simulators_scene_published_with_its_metadata(demo_images):
    state = CameraState(Keys("test"))
    for index in (2, 0):
        answer = handle_capture(m.CaptureRequest(task=TASK, seed=1, scene="demo", index=index, n_demos=3), state)
        [published] = answer.publish
        assert answer.reply.image_id == f"{TASK}-demo-1-{index}" == published.attachment.image_id
        assert published.key == "tplfd/test/camera/image" and published.encoding == "image/png"
        np.testing.assert_array_equal(decoded(published.message), demo_images[index])   # PNG: lossless
    assert (answer.reply.height, answer.reply.width) == demo_images[0].shape[:2]
    assert answer.reply.camera == CellConfig().camera.to_dict()
    # the simulator spreads the parts over a set: demonstration 0 of another set is another scene
    other = handle_capture(m.CaptureRequest(task=TASK, seed=1, index=0, n_demos=2), state).publish[0]
    np.testing.assert_array_equal(decoded(other.message), simulate_demos(TASK, n_demos=2, seed=1)[1][0])


def test_a_new_scene_capture_is_the_simulators_new_scene_under_the_id_asked_for():
    answer = handle_capture(m.CaptureRequest(task=TASK, seed=1, scene="new", index=4, image_id="mine"),
                            CameraState(Keys("test")))
    assert answer.reply.image_id == "mine"
    np.testing.assert_array_equal(decoded(answer.publish[0].message), simulate_scene(TASK, 1, 4)[0])


def test_jpeg_capture_is_close_to_the_scene(demo_images):
    answer = handle_capture(m.CaptureRequest(task=TASK, seed=1, index=1, n_demos=3, encoding="image/jpeg"),
                            CameraState(Keys("test")))
    assert answer.publish[0].message[:2] == b"\xff\xd8" and answer.reply.encoding == "image/jpeg"
    error = np.abs(decoded(answer.publish[0].message).astype(float) - demo_images[1])
    assert error.mean() < 3.0   # grey levels


def test_bad_captures_are_named():
    with pytest.raises(InputError, match="unknown task 'stack'"):
        handle_capture(m.CaptureRequest(task="stack"), CameraState(Keys("test")))
    with pytest.raises(InputError, match="CaptureRequest.index must be >= 0, got -1"):
        m.CaptureRequest(task=TASK, index=-1)
    with pytest.raises(InputError, match="demonstration index 3 is not in a set of n_demos=3"):
        m.CaptureRequest(task=TASK, index=3, n_demos=3)
    with pytest.raises(InputError, match="image encoding 'image/gif' is not one of image/png, image/jpeg"):
        encode_image(np.zeros((4, 4, 3), np.uint8), "image/gif")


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
            bus.query(bus.keys.camera_capture(), m.CaptureRequest(task="stack"), m.CameraImage, timeout_s=20.0)
        assert errors.wait_for(lambda e: "unknown task" in e.reason).key == bus.keys.camera_capture()
        reply = bus.query(bus.keys.camera_capture(), m.CaptureRequest(task=TASK, seed=1, index=2, n_demos=3),
                          m.CameraImage, timeout_s=30.0)
        meta, pixels = images.wait_for(reply.image_id)
        assert meta == reply and meta.image_id == f"{TASK}-demo-1-2"
        np.testing.assert_array_equal(pixels, demo_images[2])
