"""What vision sees in one image (section 3.3): its features and hands, the input of both flows."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from tplfd.vision import Features, VisionConfig, detect_features
from tplfd.vision.hands import HandDetection, make_hand_detector


@dataclasses.dataclass
class Observation:
    """What vision sees in one image.

    Parameters
    ----------
    features : Features
        The image's keypoints (section 3.3).
    hands : list of HandDetection
        The hands found, most confident first.
    image : ndarray, shape (H, W, 3), uint8, or None
        The image itself when it is at hand (the outline frames need it; a learner that only
        receives features has none).
    """

    features: Features
    hands: list[HandDetection]
    image: np.ndarray | None = None


def image_observation(image: np.ndarray, vision: VisionConfig, source: str,
                      with_hands: bool = True) -> Observation:
    """Features (section 3.3) and, when asked, hand detections of one image.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
        The camera image.
    vision : VisionConfig
        The detector, its limits and the hand detector.
    source : str
        The image's name, kept in the features (in error messages and reports).
    with_hands : bool
        Also run the hand detector.

    Returns
    -------
    Observation
        Its features, hands (empty if not asked) and the image.
    """
    return observation_of(image, detect_features(image, vision, source=source), vision, with_hands)


def observation_of(image: np.ndarray, features: Features, vision: VisionConfig,
                   with_hands: bool) -> Observation:
    """The observation of ``image`` with its ``features`` already detected: hands added if asked."""
    hands = _hand_detector(vision).detect(image) if with_hands else []
    return Observation(features, sorted(hands, key=lambda h: -h.confidence), image)


@functools.lru_cache(maxsize=4)
def _hand_detector(vision: VisionConfig):
    """One detector per configuration and process (its ``hand_detector`` and ``hand_threshold``):
    loading its weights costs more than a detection."""
    return make_hand_detector(vision.hand_detector, vision)

