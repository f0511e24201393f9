"""Checking camera images (OpenCV's BGR channel order, as cv2.imread and the simulator give)."""

from __future__ import annotations

import cv2
import numpy as np

from tplfd.errors import InputError

MIN_SIDE_PX = 16


def as_gray(image: np.ndarray, source: str = "image") -> np.ndarray:
    """Check an image and return it grey.

    image : array, shape (H, W) or (H, W, C) with C in 1, 3 (BGR), 4 (BGRA), uint8
    returns : array, shape (H, W), uint8
    """
    check_image(image, source)
    if image.ndim == 2:
        return image
    if image.shape[2] == 1:
        return image[:, :, 0]
    code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
    return cv2.cvtColor(image, code)


def check_image(image: np.ndarray, source: str) -> None:
    """An InputError naming ``source`` unless ``image`` is a uint8 (H, W[, 1|3|4]) array of some size."""
    if not isinstance(image, np.ndarray):
        raise InputError(f"{source}: not an image array but {type(image).__name__} "
                         "(an unreadable file gives None)")
    if image.dtype != np.uint8:
        raise InputError(f"{source}: image must be uint8, got {image.dtype}")
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 3, 4)):
        raise InputError(f"{source}: image must have shape (H, W) or (H, W, 1|3|4), got {image.shape}")
    if min(image.shape[:2]) < MIN_SIDE_PX:
        raise InputError(f"{source}: image of shape {image.shape} is empty or smaller than "
                         f"{MIN_SIDE_PX} pixels a side")
