"""Generic features (section 3.3): detectors, orientation convention, bad images, the registry."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from conftest import BOOK
from synthetic import Placement, render
from tplfd.errors import InputError
from tplfd.vision import DETECTORS, VisionConfig, detect_features, match_pair, register_detector


def rotated_about_centre(image: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """The image turned by ``angle`` (image radians, atan2(dv, du) grows) and the affine map (2, 3)."""
    h, w = image.shape[:2]
    M = cv2.getRotationMatrix2D((w / 2, h / 2), -np.degrees(angle), 1.0)
    return cv2.warpAffine(image, M, (w, h), borderValue=(128, 128, 128)), M


@pytest.mark.parametrize("detector", ["sift", "orb", "akaze"])
def test_keypoint_orientation_turns_with_the_image(detector):
    config = VisionConfig(detector=detector)
    image = render([Placement(BOOK, (320.0, 240.0), 0.3)], seed=1)
    turn = np.radians(35.0)
    turned, M = rotated_about_centre(image, turn)
    a = detect_features(image, config, "a.png")
    b = detect_features(turned, config, "b.png")
    ia, ib = match_pair(a, b, config)
    moved = a.uv[ia] @ M[:, :2].T + M[:, 2]
    right = np.linalg.norm(moved - b.uv[ib], axis=1) < 2.0
    assert right.sum() >= 20
    change = np.angle(np.exp(1j * (b.angle[ib] - a.angle[ia])))[right]
    assert abs(np.median(change) - turn) < np.radians(2.0)


def test_features_have_documented_shapes():
    config = VisionConfig(max_features=50)
    features = detect_features(render([Placement(BOOK, (320.0, 240.0), 0.0)], seed=2), config, "x.png")
    n = len(features)
    assert 0 < n <= 50
    assert features.uv.shape == (n, 2) and features.angle.shape == (n,) and features.size.shape == (n,)
    assert features.descriptors.shape == (n, 128) and not features.binary
    assert np.all(np.diff(features.response) <= 0)           # strongest first
    assert features.source == "x.png" and features.detector == "sift"
    orb = detect_features(render([Placement(BOOK, (320.0, 240.0), 0.0)], seed=2), VisionConfig(detector="orb"))
    assert orb.binary and orb.descriptors.shape[1] == 32


def test_grey_and_bgra_images_give_the_same_features():
    image = render([Placement(BOOK, (320.0, 240.0), 0.0)], seed=3)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    bgra = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)
    a, b, c = (detect_features(x, VisionConfig()) for x in (image, gray, bgra))
    np.testing.assert_allclose(a.uv, b.uv)
    np.testing.assert_allclose(a.uv, c.uv)


@pytest.mark.parametrize("image, problem", [
    (None, "not an image array but NoneType"),
    (np.zeros((0, 0, 3), np.uint8), "empty or smaller"),
    (np.zeros((100, 100, 3), np.float32), "must be uint8"),
    (np.zeros((100, 100, 2), np.uint8), "must have shape"),
])
def test_corrupt_image_is_an_input_error_naming_it(image, problem):
    with pytest.raises(InputError, match=f"demo_03.png: .*{problem}"):
        detect_features(image, VisionConfig(), "demo_03.png")


def test_image_without_features_is_an_input_error_naming_it():
    blank = np.full((240, 320, 3), 90, np.uint8)
    with pytest.raises(InputError, match="demo_02.png: no sift feature found"):
        detect_features(blank, VisionConfig(), "demo_02.png")


def test_config_is_validated():
    with pytest.raises(InputError, match="detector 'surf' is unknown"):
        VisionConfig(detector="surf")
    with pytest.raises(InputError, match=r"VisionConfig.ratio = 1.5 must lie in \(0, 1\]"):
        VisionConfig(ratio=1.5)
    with pytest.raises(InputError, match="min_inliers"):
        VisionConfig(min_inliers=1)
    with pytest.raises(InputError, match="hand_detector 'yolo' is unknown"):
        VisionConfig(hand_detector="yolo")


def test_a_user_detector_can_be_registered():
    def corners(gray, config):
        points = cv2.goodFeaturesToTrack(gray, config.max_features, 0.01, 5)[:, 0]
        n = len(points)
        return points.astype(float), np.zeros(n), np.ones(n), np.full(n, 7.0), \
            gray[points[:, 1].astype(int), points[:, 0].astype(int)][:, None].astype(np.float32)

    register_detector("corners", corners)
    try:
        features = detect_features(render([Placement(BOOK, (320.0, 240.0), 0.0)], seed=4),
                                   VisionConfig(detector="corners", max_features=30), "c.png")
        assert len(features) == 30 and features.detector == "corners"
    finally:
        del DETECTORS["corners"]
