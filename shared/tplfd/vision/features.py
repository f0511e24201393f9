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

    Parameters
    ----------
    uv : ndarray, shape (N, 2)
        Positions, pixels (u right, v down).
    angle : ndarray, shape (N,)
        Orientations in the image, rad, atan2(dv, du).
    response : ndarray, shape (N,)
        Detector responses (the frames' confidence).
    size : ndarray, shape (N,)
        Keypoint diameters, pixels.
    descriptors : ndarray, shape (N, L)
        float32 (L2 distance) or uint8 packed bits (Hamming distance).
    detector : str
        Name of the detector that found them.
    source : str
        The image they come from, for messages.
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
        """The features at ``index``.

        Parameters
        ----------
        index : ndarray
            Integer indices, or a boolean mask of length N.

        Returns
        -------
        Features
        """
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
    """Make ``detect`` selectable as ``VisionConfig(detector=name)``.

    Parameters
    ----------
    name : str
        The detector's name (replaces one of that name).
    detect : callable(gray, config) -> (uv, angle, response, size, descriptors)
        ``gray`` : ndarray, shape (H, W), uint8; the arrays have the shapes of :class:`Features`.
    """
    DETECTORS[name] = Detector(detect)


def detect_features(image: np.ndarray, config: VisionConfig, source: str = "image") -> Features:
    """Detect and describe keypoints.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3) BGR or (H, W), uint8
        The image.
    config : VisionConfig
        The detector and ``max_features``.
    source : str
        The image's name for error messages (e.g. its file name).

    Returns
    -------
    Features
        At most ``config.max_features`` keypoints, strongest first.

    Raises
    ------
    InputError
        Naming ``source``, for a corrupt or empty image, or an image without any feature.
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
