"""What vision sees in one image (section 3.3): its features and hands, the input of both flows."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from tplfd.vision import Camera, Features, VisionConfig, detect_features
from tplfd.vision.object_model import ObjectModel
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
    poses : list of KnownPose
        Objects already located in ``features`` (by the focused pass that detected them:
        :func:`tplfd.vision.focus.located_features`), so that a localisation need not fit them
        again (:meth:`known_pose`).
    """

    features: Features
    hands: list[HandDetection]
    image: np.ndarray | None = None
    poses: list["KnownPose"] = dataclasses.field(default_factory=list)

    def known_pose(self, model: ObjectModel, camera: Camera,
                   config: VisionConfig) -> tuple[np.ndarray, float, int] | None:
        """The pose :func:`tplfd.vision.locate` gives ``model`` in these features, if it was found
        already.

        Parameters
        ----------
        model : ObjectModel
            The object (the same object as the pose was found for).
        camera : Camera
            The image's camera model (the same object).
        config : VisionConfig
            The localisation settings (equal ones).

        Returns
        -------
        tuple (pos, ang, n_inliers) or None
            As :func:`tplfd.vision.locate` returns them; None if not found with these.
        """
        for known in self.poses:
            if known.model is model and known.camera is camera and known.config == config:
                return known.pose
        return None


@dataclasses.dataclass(frozen=True)
class KnownPose:
    """An object's pose found in an observation's features: ``pose`` = (pos (2,), ang, n_inliers),
    as :func:`tplfd.vision.locate` gives ``model`` there with ``camera`` and ``config``."""

    model: ObjectModel
    camera: Camera
    config: VisionConfig
    pose: tuple[np.ndarray, float, int]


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

