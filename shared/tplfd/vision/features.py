"""Generic visual features (section 3.3): keypoints with position, orientation, response, descriptor.

Detectors are pluggable: :data:`DETECTORS` maps a name to a :class:`Detector`; OpenCV's SIFT (the
default, standing in for the paper's patented SURF), ORB and AKAZE are registered here, and
:func:`register_detector` adds a user's own.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.vision.config import VisionConfig
from tplfd.vision.image import as_gray


@dataclasses.dataclass(frozen=True)
class Features:
    """The keypoints of one image.

    uv : array, shape (N, 2)           position, pixels (u right, v down)
    angle : array, shape (N,)          orientation in the image, radians, atan2(dv, du)
    response : array, shape (N,)       detector response (the frame's confidence)
    size : array, shape (N,)           keypoint diameter, pixels
    descriptors : array, shape (N, L)  float32 (L2 distance) or uint8 packed bits (Hamming distance)
    detector : str                     name of the detector that found them
    source : str                       the image they come from, for messages
    """

    uv: np.ndarray
    angle: np.ndarray
    response: np.ndarray
    size: np.ndarray
    descriptors: np.ndarray
    detector: str
    source: str = "image"

    def __len__(self) -> int:
        return len(self.uv)

    @property
    def binary(self) -> bool:
        """Whether the descriptors are packed bits compared by Hamming distance."""
        return self.descriptors.dtype == np.uint8

    def subset(self, index: np.ndarray) -> "Features":
        """The features at ``index`` (integer array or boolean mask of length N)."""
        return dataclasses.replace(self, uv=self.uv[index], angle=self.angle[index],
                                   response=self.response[index], size=self.size[index],
                                   descriptors=self.descriptors[index])


@dataclasses.dataclass(frozen=True)
class Detector:
    """A registered detector: ``detect(gray (H, W) uint8, config) -> (uv, angle, response, size,
    descriptors)`` with the shapes of :class:`Features`."""

    detect: Callable[[np.ndarray, VisionConfig], tuple[np.ndarray, ...]]


DETECTORS: dict[str, Detector] = {}


def register_detector(name: str, detect: Callable[[np.ndarray, VisionConfig], tuple[np.ndarray, ...]]) -> None:
    """Make ``detect`` selectable as ``VisionConfig(detector=name)``."""
    DETECTORS[name] = Detector(detect)


def detect_features(image: np.ndarray, config: VisionConfig, source: str = "image") -> Features:
    """Detect and describe keypoints.

    image : array, shape (H, W, 3) BGR or (H, W), uint8
    source : the image's name for error messages (e.g. its file name)
    returns : Features with at most ``config.max_features`` keypoints, strongest first

    A corrupt or empty image, or an image without any feature, is an InputError naming ``source``.
    """
    gray = as_gray(image, source)
    uv, angle, response, size, descriptors = DETECTORS[config.detector].detect(gray, config)
    if len(uv) == 0:
        raise InputError(f"{source}: no {config.detector} feature found in the image "
                         "(blank, uniform or out of focus?)")
    order = np.argsort(-response, kind="stable")[:config.max_features]
    return Features(uv=uv[order], angle=angle[order], response=response[order], size=size[order],
                    descriptors=descriptors[order], detector=config.detector, source=source)


def _opencv_detector(create: Callable[[VisionConfig], cv2.Feature2D]):
    """Wrap an OpenCV Feature2D factory as a registry entry."""

    def detect(gray: np.ndarray, config: VisionConfig) -> tuple[np.ndarray, ...]:
        keypoints, descriptors = create(config).detectAndCompute(gray, None)
        if descriptors is None or not keypoints:
            return (np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros((0, 0), np.float32))
        uv = np.array([k.pt for k in keypoints], dtype=float)
        # OpenCV keypoint angles are degrees in the image's own convention, atan2(dv, du).
        angle = np.radians(np.array([k.angle for k in keypoints], dtype=float))
        response = np.array([k.response for k in keypoints], dtype=float)
        size = np.array([k.size for k in keypoints], dtype=float)
        return uv, angle, response, size, descriptors

    return detect


register_detector("sift", _opencv_detector(lambda c: cv2.SIFT_create(nfeatures=c.max_features)))
register_detector("orb", _opencv_detector(lambda c: cv2.ORB_create(nfeatures=c.max_features)))
register_detector("akaze", _opencv_detector(lambda c: cv2.AKAZE_create()))
