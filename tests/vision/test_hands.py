"""Hand features (section 3.3): the shipped CNN detector and its full-resolution box refinement on
freshly rendered hands and cell scenes."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.sim.cell import simulate_scene
from tplfd.sim.scene import CellConfig
from tplfd.sim.hand import draw_hand, render_hand_sample
from tplfd.sim.textures import random_background
from tplfd.vision.hand_refine import HandRefineConfig, box_iou, refine_hand_box
from tplfd.vision.hands import (DEFAULT_WEIGHTS, HAND_DETECTORS, CnnHandDetector, HandDetection, best_hand,
                                best_hand_frame, make_hand_detector, register_hand_detector)

TEST_SEED = 20261212          # the detector was trained on seeds 0-2
# hand frame (refined box centre) on 250 fresh hand-over scenes and demonstrations: mean 0.43 mm,
# worst 3.0 mm (the net's box centre alone: mean 3.6 mm, worst 12.6 mm)
HAND_TOLERANCE_M = 0.004
HAND_MEAN_TOLERANCE_M = 0.0015
# those figures are the ideal top view's, where the detector was trained; through the default pinhole
# it found 28 of 30 hand-over scenes of TEST_SEED (the two missed at confidence 0.46 and 0.50, under
# the 0.5 threshold), centres 0.43 mm mean, 1.06 mm worst on the hand's plane
TOP_VIEW = CellConfig(projection="top_view")


@pytest.fixture(scope="module")
def detector() -> CnnHandDetector:
    assert DEFAULT_WEIGHTS.is_file(), "the package ships hand_detector.pt"
    assert DEFAULT_WEIGHTS.stat().st_size < 2_000_000
    return make_hand_detector("cnn")


def test_detects_freshly_rendered_hands(detector):
    """Recall and box IoU over hands another hand does not overlap (a hand drawn over another hides
    part of it, while its true box stays whole), and few detections where no hand is."""
    rng = np.random.default_rng(TEST_SEED)
    found, total, ious, false_positives = 0, 0, [], 0
    for _ in range(30):
        image, boxes = render_hand_sample(rng, (240, 320))
        detections = detector.detect(image)
        for k, box in enumerate(boxes):
            if any(box_iou(box, other) > 0 for j, other in enumerate(boxes) if j != k):
                continue
            total += 1
            scores = [box_iou(box, d.box) for d in detections]
            if scores and max(scores) >= 0.5:
                found += 1
                ious.append(max(scores))
        false_positives += sum(all(box_iou(box, d.box) == 0 for box in boxes) for d in detections)
    assert total >= 15
    assert found / total >= 0.9
    assert np.mean(ious) >= 0.9           # 0.97 measured on 200 images (0.87 with the net's boxes)
    assert false_positives <= 2


def test_hand_frame_in_a_cell_scene_is_at_the_true_hand(detector):
    """Hand-over scenes: the best hand's box centre, on the table, is within a few mm of the hand,
    closer than the net's own box centre (320 px wide: 2.2 mm an input pixel)."""
    coarse = CnnHandDetector(refine=None)
    errors, coarse_errors = [], []
    for index in range(5):
        image, _, poses = simulate_scene("handover", seed=TEST_SEED, index=index, cell=TOP_VIEW)
        frame = best_hand_frame(detector.detect(image), _camera())
        assert frame is not None
        pos, ang, conf = frame
        assert ang == 0.0 and 0.5 <= conf <= 1.0
        errors.append(np.linalg.norm(pos - poses["hand"][:2]))
        coarse_errors.append(np.linalg.norm(best_hand_frame(coarse.detect(image), _camera())[0]
                                            - poses["hand"][:2]))
    assert max(errors) < HAND_TOLERANCE_M
    assert np.mean(errors) < HAND_MEAN_TOLERANCE_M
    assert np.mean(errors) < 0.5 * np.mean(coarse_errors)


def test_refinement_recovers_the_drawn_box():
    """A hand drawn on a random background, a coarse box off by up to 5 % of the hand's length on
    each side: the refined box is the drawn one (``draw_hand`` returns the box of the skin pixels)
    to a pixel or two on nearly every hand."""
    rng = np.random.default_rng(TEST_SEED)
    side_errors, coarse_side_errors = [], []
    for _ in range(20):
        image = np.clip(random_background((300, 300), rng) * rng.uniform(0.7, 1.2), 0, 255).astype(np.uint8)
        length = rng.uniform(80, 200)
        truth = draw_hand(image, (150, 150), length, float(rng.uniform(-np.pi, np.pi)), rng=rng)
        image = np.clip(image + rng.normal(0.0, 2.0, image.shape), 0, 255).astype(np.uint8)
        coarse = truth + rng.uniform(-0.05, 0.05, 4) * length
        side_errors.append(np.abs(refine_hand_box(image, coarse) - truth).max())
        coarse_side_errors.append(np.abs(coarse - truth).max())
    assert np.median(side_errors) <= 1.0
    assert np.mean(np.array(side_errors) <= 2.0) >= 0.85
    assert np.median(side_errors) < 0.25 * np.median(coarse_side_errors)


def test_refinement_keeps_a_box_without_a_hand():
    """No hand in the window (one texture): the hand-coloured region is the whole window, which
    disagrees with the coarse box, so the coarse box stays; a box without area stays as it is."""
    image = random_background((200, 200), np.random.default_rng(TEST_SEED))
    box = np.array([70.0, 60.0, 130.0, 140.0])
    np.testing.assert_array_equal(refine_hand_box(image, box), box)
    flat = np.array([50.0, 50.0, 50.0, 80.0])
    np.testing.assert_array_equal(refine_hand_box(image, flat), flat)


def test_refinement_bad_input_is_an_input_error():
    image = np.zeros((64, 64, 3), np.uint8)
    with pytest.raises(InputError, match="box must be four finite numbers"):
        refine_hand_box(image, np.array([0.0, 0.0, np.nan, 10.0]))
    with pytest.raises(InputError, match="box must be four finite numbers"):
        refine_hand_box(image, np.zeros(3))
    with pytest.raises(InputError, match=r"refinement input must be a \(H, W, 3\) BGR image"):
        refine_hand_box(np.zeros((64, 64), np.uint8), np.array([0.0, 0.0, 10.0, 10.0]))
    with pytest.raises(InputError, match="margin must be in"):
        HandRefineConfig(margin=0.0)
    with pytest.raises(InputError, match="core_radius must be in"):
        HandRefineConfig(core_radius=0.5)
    with pytest.raises(InputError, match="min_samples must be at least 3"):
        HandRefineConfig(min_samples=1)
    with pytest.raises(InputError, match="min_iou must be in"):
        HandRefineConfig(min_iou=1.5)


def test_no_hand_gives_no_detection(detector):
    for task, index in (("pick_place", 0), ("battery_holder", 2)):
        image, _, _ = simulate_scene(task, seed=TEST_SEED, index=index)
        assert detector.detect(image) == []
    assert best_hand([]) is None and best_hand_frame([], _camera()) is None


def test_best_hand_is_the_most_confident():
    low = HandDetection(np.array([0.0, 0, 10, 10]), 0.6)
    high = HandDetection(np.array([20.0, 20, 40, 30]), 0.9)
    assert best_hand([low, high]) is high
    np.testing.assert_allclose(high.center, [30.0, 25.0])


def test_a_user_detector_plugs_in():
    class Fixed:
        def detect(self, image):
            return [HandDetection(np.array([1.0, 2.0, 3.0, 4.0]), 0.7)]

    register_hand_detector("fixed", lambda config: Fixed())
    try:
        assert make_hand_detector("fixed").detect(np.zeros((64, 64, 3), np.uint8))[0].confidence == 0.7
    finally:
        del HAND_DETECTORS["fixed"]
    with pytest.raises(InputError, match="hand detector 'yolo' is unknown"):
        make_hand_detector("yolo")


def test_bad_weights_and_images_are_input_errors(tmp_path, detector):
    with pytest.raises(InputError, match="weights not found"):
        CnnHandDetector(tmp_path / "missing.pt")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(InputError, match="corrupt.pt: not a hand detector weights file"):
        CnnHandDetector(corrupt)
    with pytest.raises(InputError, match="hand detector input: not an image array"):
        detector.detect(None)
    with pytest.raises(InputError, match=r"must be a \(H, W, 3\) BGR image"):
        detector.detect(np.zeros((64, 64), np.uint8))


def _camera():
    return TOP_VIEW.camera
