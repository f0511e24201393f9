"""Camera images on the bus: encoded as PNG or JPEG bytes, the encoding named by its MIME type."""

from __future__ import annotations

import cv2
import numpy as np

from tplfd.errors import InputError

SUFFIX_OF_ENCODING = {"image/png": ".png", "image/jpeg": ".jpg"}


def encode_image(image: np.ndarray, encoding: str) -> bytes:
    """An image as PNG or JPEG bytes.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
        BGR.
    encoding : {"image/png", "image/jpeg"}
        The format.

    Returns
    -------
    bytes

    Raises
    ------
    InputError
        For another encoding, or an image OpenCV cannot encode.
    """
    if encoding not in SUFFIX_OF_ENCODING:
        raise InputError(f"image encoding {encoding!r} is not one of {', '.join(SUFFIX_OF_ENCODING)}")
    ok, data = cv2.imencode(SUFFIX_OF_ENCODING[encoding], image)
    if not ok:
        raise InputError(f"an image of shape {image.shape} could not be encoded as {encoding}")
    return data.tobytes()
