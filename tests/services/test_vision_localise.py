"""The vision service's localisation (in process, its pure handlers): an image whose whole-image
features are not computed yet is localised in features detected where the model's objects are,
at the poses the whole image's features give (issue 13; the model from ``taught_session``)."""

import os
import threading

import cv2
import numpy as np
import pytest

from tplfd.bus import messages as m
from tplfd.bus.keys import Keys
from tplfd.bus.session import RawSample
from tplfd.errors import InputError
from tplfd.model import TaskModel
from tplfd.observation import image_observation
from tplfd.sim import simulate_scene
from tplfd.vision import VisionConfig
from tplfd_services.vision import VisionState, can_yield, on_image, on_localise

from service_cells import SEED, TASK


def test_an_image_without_its_features_yet_is_localised_where_the_models_objects_are_as_in_the_whole_image(
        taught_session):
    model = TaskModel.load(taught_session.models / f"{TASK}.model.json")
    state = VisionState(VisionConfig(detector=model.detector), hands=False)
    for k in (4, 5):                                           # scenes the model was not taught on
        scene, _, _ = simulate_scene(TASK, SEED, index=k)
        data = cv2.imencode(".png", scene)[1].tobytes()
        state.arrived(f"arrived-{k}", data, model.camera)
        if k == 5:                  # the features lane has decoded it: the localisation takes its pixels
            pixels = state.pixels(f"arrived-{k}", data)
            assert np.array_equal(pixels, scene) and state.arriving_image(f"arrived-{k}")[1] is pixels
        state.remember(f"whole-{k}", model.camera, image_observation(scene, state.config, "whole", with_hands=False))
        replies = [on_localise(m.LocaliseRequest(image_id=f"{name}-{k}", models=model.to_dict()), state).reply
                   for name in ("arrived", "whole")]
        focused, whole = (reply.frames for reply in replies)
        # the reply says where vision's time went: decoding and features only for the arrived image
        assert set(replies[0].stages) == {"model", "decode", "features", "locate"}
        assert set(replies[1].stages) == {"model", "locate"}
        assert [f.frame for f in focused] == [f.frame for f in whole] == list(range(len(model.frames)))
        for a, b in zip(focused, whole):
            assert np.linalg.norm(np.subtract(a.position, b.position)) < 0.5e-3
            assert abs(np.angle(np.exp(1j * (a.angle - b.angle)))) < np.radians(0.1)
        # it did not wait for (nor compute) the whole image's features
        assert state.recall(f"arrived-{k}") is None and f"arrived-{k}" in state.arriving
    state.remember("arrived-4", model.camera, image_observation(scene, state.config, "late", with_hands=False))
    assert "arrived-4" not in state.arriving                   # its bytes let go once its features are in


def test_an_image_never_seen_is_named_in_the_error(taught_session):
    model = TaskModel.load(taught_session.models / f"{TASK}.model.json")
    with pytest.raises(InputError, match="image 'nowhere' is not among the last 64 images seen"):
        on_localise(m.LocaliseRequest(image_id="nowhere", models=model.to_dict()), VisionState(VisionConfig()))


def test_the_features_lane_lets_a_localisation_under_way_go_first(taught_session):
    model = TaskModel.load(taught_session.models / f"{TASK}.model.json")
    state = VisionState(VisionConfig(detector=model.detector), hands=False)
    scene, _, _ = simulate_scene(TASK, SEED, index=4)
    data = cv2.imencode(".png", scene)[1].tobytes()
    meta = m.CameraImage(image_id="new", width=scene.shape[1], height=scene.shape[0], encoding="image/png",
                         stamp=0.0, camera=model.camera.to_dict(), keep=True)
    sample = RawSample("tplfd/cell1/camera/image", data, "image/png", m.encode(meta), None)
    state.arrived("new", data, model.camera)
    published = []
    with state.localisation():
        lane = threading.Thread(target=lambda: published.extend(on_image(sample, state, Keys("cell1"))))
        lane.start()
        lane.join(0.5)
        assert lane.is_alive() and not published          # waiting for the localisation, not decoding
        assert isinstance(state.arriving["new"][0], bytes)
    lane.join(60.0)
    assert len(published) == 1 and state.recall("new") is not None


@pytest.mark.skipif(not can_yield(), reason="this process may not raise a thread from SCHED_IDLE again")
def test_a_detection_under_way_runs_at_idle_priority_while_localisations_are():
    """The features lane's thread (a real one, here held in its detection) is at SCHED_IDLE from
    the first localisation that starts to the last that ends, and back at SCHED_OTHER after; a
    detection that starts during a localisation is lowered at once, and one that ends is raised."""
    state = VisionState(VisionConfig(), hands=False, yielding=True)
    detecting, release = threading.Event(), threading.Event()

    after: list[int] = []

    def features_lane() -> None:
        with state.detection():
            detecting.set()
            release.wait(30.0)
        after.append(os.sched_getscheduler(0))       # its decoding of the next image: not lowered
    lane = threading.Thread(target=features_lane)
    with state.localisation():
        lane.start()
        assert detecting.wait(30.0)
        tid = lane.native_id
        assert state.features_thread == tid and os.sched_getscheduler(tid) == os.SCHED_IDLE
        with state.localisation():
            assert os.sched_getscheduler(tid) == os.SCHED_IDLE
        assert os.sched_getscheduler(tid) == os.SCHED_IDLE      # one localisation is still under way
    assert os.sched_getscheduler(tid) == os.SCHED_OTHER
    with state.localisation():
        assert os.sched_getscheduler(tid) == os.SCHED_IDLE
        release.set()
        lane.join(30.0)
        assert after == [os.SCHED_OTHER] and not state.lowered


@pytest.mark.parametrize("localisation_first", [False, True])
def test_an_arriving_image_is_decoded_once_for_both_lanes(localisation_first):
    """The features lane and a localisation asking at once for an arriving image's pixels get the
    very same array, decoded once (whichever asks first decodes, the other waits for it)."""
    scene, _, _ = simulate_scene(TASK, SEED, index=4)
    data = cv2.imencode(".png", scene)[1].tobytes()
    state = VisionState(VisionConfig(), hands=False)
    state.arrived("new", data, None)
    got = {}
    lanes = [threading.Thread(target=lambda: got.update(features=state.pixels("new", data))),
             threading.Thread(target=lambda: got.update(localisation=state.arriving_image("new")[1]))]
    for lane in lanes[::-1] if localisation_first else lanes:
        lane.start()
    for lane in lanes:
        lane.join(60.0)
    assert got["features"] is got["localisation"] and np.array_equal(got["features"], scene)
    assert state.arriving["new"][0] is got["features"]         # kept for a later localisation


def test_an_arriving_image_that_cannot_be_decoded_fails_both_lanes_by_name():
    state = VisionState(VisionConfig(), hands=False)
    state.arrived("broken", b"not a png", None)
    with pytest.raises(InputError, match="image broken"):
        state.pixels("broken", b"not a png")
    with pytest.raises(InputError, match="image broken"):
        state.arriving_image("broken")
