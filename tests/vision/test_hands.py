"""Hand features (section 3.3): the shipped CNN detector on freshly rendered hands and cell scenes."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.sim.cell import simulate_scene
from tplfd.sim.hand import render_hand_sample
from tplfd.vision.hands import (DEFAULT_WEIGHTS, HAND_DETECTORS, CnnHandDetector, HandDetection, best_hand,
                                best_hand_frame, make_hand_detector, register_hand_detector)

TEST_SEED = 20261212          # the detector was trained on seeds 0-2
HAND_TOLERANCE_M = 0.012


@pytest.fixture(scope="module")
def detector() -> CnnHandDetector:
    assert DEFAULT_WEIGHTS.is_file(), "the package ships hand_detector.pt"
    assert DEFAULT_WEIGHTS.stat().st_size < 2_000_000
    return make_hand_detector("cnn")


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boxes (u0, v0, u1, v1)."""
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def test_detects_freshly_rendered_hands(detector):
    """Recall and box IoU over hands another hand does not overlap (a hand drawn over another hides
    part of it, while its true box stays whole), and few detections where no hand is."""
    rng = np.random.default_rng(TEST_SEED)
    found, total, ious, false_positives = 0, 0, [], 0
    for _ in range(30):
        image, boxes = render_hand_sample(rng, (240, 320))
        detections = detector.detect(image)
        for k, box in enumerate(boxes):
            if any(iou(box, other) > 0 for j, other in enumerate(boxes) if j != k):
                continue
            total += 1
            scores = [iou(box, d.box) for d in detections]
            if scores and max(scores) >= 0.5:
                found += 1
                ious.append(max(scores))
        false_positives += sum(all(iou(box, d.box) == 0 for box in boxes) for d in detections)
    assert total >= 15
    assert found / total >= 0.9
    assert np.mean(ious) >= 0.75
    assert false_positives <= 2


def test_hand_frame_in_a_cell_scene_is_at_the_true_hand(detector):
    """Hand-over scenes: the best hand's box centre, on the table, is within a few mm of the hand."""
    for index in range(3):
        image, _, poses = simulate_scene("handover", seed=TEST_SEED, index=index)
        frame = best_hand_frame(detector.detect(image), _camera())
        assert frame is not None
        pos, ang, conf = frame
        assert ang == 0.0 and 0.5 <= conf <= 1.0
        # the box centre of a 0.15 m hand, from a 320 px wide view of the 0.7 m cell (2.2 mm a pixel)
        assert np.linalg.norm(pos - poses["hand"][:2]) < HAND_TOLERANCE_M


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
    from tplfd.sim.scene import CellConfig

    return CellConfig().camera
