"""Bounded queues: a real vision process under a 30 Hz camera works on the latest image and
reports what it shed; the learner keeps the features and images its demonstrations need and a
bounded rest."""

import re
import time

import numpy as np

from tplfd.bus import messages as m
from tplfd.bus.images import encode_image
from tplfd.bus.session import Bus, RawSample
from tplfd.sim import simulate_scene
from tplfd_services.learner import LearnerState, on_demonstration, on_features, on_image
from tplfd_services.learner_store import LearnerStore

from service_cells import CELL, SEED, TASK, BusTap, launched_cell

KEY = f"tplfd/{CELL}"
CAMERA = {"image_to_table": [[0.0, -0.00073, 0.75], [-0.00073, 0.0, 0.35], [0.0, 0.0, 1.0]], "table_z": 0.0}


def test_vision_under_a_30_hz_camera_sheds_older_images_reports_it_and_keeps_the_latest(tmp_path):
    scene, _, _ = simulate_scene(TASK, SEED, index=0)
    n = 60
    with launched_cell(tmp_path, services=("vision",)) as cell, Bus(cell.bus_config) as bus:
        tap = BusTap(bus, f"{KEY}/vision/**")
        bus.wait_for_subscribers(bus.keys.camera_image())
        pid = cell.launcher.pid("vision")
        data = encode_image(scene, "image/png")  # once: its ~40 ms would slow the stream below 30 Hz
        start = time.monotonic()
        for i in range(n):                       # 2 s at 30 Hz, a stream, and one image to keep in it
            bus.publish_image(data, m.CameraImage(image_id=f"frame-{i}", width=scene.shape[1],
                                                  height=scene.shape[0], encoding="image/png",
                                                  stamp=time.time(), camera=CAMERA, keep=i == 20))
            time.sleep(max(0.0, start + (i + 1) / 30.0 - time.monotonic()))

        def seen() -> list[str]:
            return [m.decode(s.payload, m.ImageFeatures).image_id for s in tap.on(f"{KEY}/vision/features")]

        def shed() -> int:
            return sum(int(re.search(r"shed (\d+) sample", e.reason)[1])
                       for e in (m.decode(s.payload, m.Error) for s in tap.on(f"{KEY}/vision/error"))
                       if "latest wins" in e.reason)
        assert tap.wait_for(lambda _: f"frame-{n - 1}" in seen() and len(seen()) + shed() == n, timeout_s=60.0), \
            (len(seen()), shed())
        assert shed() > 0                                          # it could not keep up, and said so
        ids = [int(i.split("-")[1]) for i in seen()]
        assert ids == sorted(ids)                                  # in order, the latest one done
        assert 20 in ids                                           # the image to keep was not shed
        assert cell.launcher.pid("vision") == pid and cell.launcher.restarts("vision") == 0
        tap.close()


def features(image_id: str) -> m.ImageFeatures:
    empty = {name: m.NDArray.from_numpy(np.zeros(shape, np.float32))
             for name, shape in (("uv", (0, 2)), ("angle", (0,)), ("response", (0,)), ("size", (0,)),
                                 ("descriptors", (0, 128)))}
    return m.ImageFeatures(image_id=image_id, detector="sift", **empty)


def test_the_learner_keeps_the_features_of_its_demonstrations_and_a_bounded_rest(tmp_path):
    state = LearnerState(tmp_path, features_capacity=4)
    on_demonstration(m.Demonstration(task=TASK, index=0, image_id="image-1", path=[[0, 0.4, 0, 0.2, 0], [1, 0.4, 0, 0.2, 0]],
                                     camera=CAMERA), state)
    for i in range(20):
        on_features(features(f"image-{i}"), state)
    assert list(state.features) == ["image-1", "image-16", "image-17", "image-18", "image-19"]


def image_sample(image_id: str, keep: bool) -> RawSample:
    """A camera/image sample: a tiny PNG with its CameraImage attachment."""
    meta = m.CameraImage(image_id=image_id, width=4, height=3, encoding="image/png", stamp=0.0, camera=CAMERA,
                         keep=keep)
    return RawSample(f"{KEY}/camera/image", encode_image(np.zeros((3, 4, 3), np.uint8), "image/png"),
                     "image/png", m.encode(meta), None)


def test_the_learner_keeps_the_images_of_its_demonstrations_stores_them_and_not_a_stream(tmp_path):
    store = LearnerStore(tmp_path / "demonstrations")
    state = LearnerState(tmp_path, images_capacity=2, store=store)
    for i in range(6):
        on_image(image_sample(f"image-{i}", keep=True), state)
        on_image(image_sample(f"stream-{i}", keep=False), state)    # a stream's image: not kept
    assert list(state.images) == ["image-4", "image-5"]
    on_demonstration(m.Demonstration(task=TASK, index=0, image_id="image-4",
                                     path=[[0, 0.4, 0, 0.2, 0], [1, 0.4, 0, 0.2, 0]], camera=CAMERA), state)
    for i in range(6, 9):
        on_image(image_sample(f"image-{i}", keep=True), state)
    assert list(state.images) == ["image-4", "image-7", "image-8"]   # the demonstration's stays
    stored = store.load_images(["image-4", "image-7"])
    assert list(stored) == ["image-4"] and stored["image-4"] == state.images["image-4"]
    restarted = LearnerState(tmp_path, store=store)
    assert "1 of the images themselves" in restarted.restore() and list(restarted.images) == ["image-4"]
