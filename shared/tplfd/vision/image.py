"""Checking camera images (OpenCV's BGR channel order, as cv2.imread and the simulator give)."""

from __future__ import annotations

import cv2
import numpy as np

from tplfd import limits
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


# -- encoded images: the size from the header, checked before decoding -----------------------------
def encoded_image_size(data: bytes, source: str) -> tuple[int, int]:
    """(width, height) of a PNG, JPEG, BMP or WebP image read from its header, without decoding.

    Raises InputError naming ``source`` for other formats or a header that does not parse.
    """
    head = bytes(data[:64])
    if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR":
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if head.startswith(b"\xff\xd8"):
        return _jpeg_size(data, source)
    if head.startswith(b"BM") and len(head) >= 26:
        return (int.from_bytes(head[18:22], "little", signed=True),
                abs(int.from_bytes(head[22:26], "little", signed=True)))
    if head.startswith(b"RIFF") and head[8:12] == b"WEBP":
        return _webp_size(head, source)
    raise InputError(f"{source}: not a PNG, JPEG, BMP or WebP image (its header does not say its size: "
                     f"{head[:8]!r}); images are checked against the size limits before decoding")


def _jpeg_size(data: bytes, source: str) -> tuple[int, int]:
    """Width and height from a JPEG's start-of-frame marker (SOF0..SOF15 but DHT, JPG, DAC)."""
    at = 2
    while at + 9 < len(data):
        if data[at] != 0xFF:
            break
        marker = data[at + 1]
        if marker == 0xFF:                 # fill byte
            at += 1
            continue
        length = int.from_bytes(data[at + 2:at + 4], "big")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            return int.from_bytes(data[at + 7:at + 9], "big"), int.from_bytes(data[at + 5:at + 7], "big")
        at += 2 + length
    raise InputError(f"{source}: a JPEG without a readable frame header (its size is unknown)")


def _webp_size(head: bytes, source: str) -> tuple[int, int]:
    chunk = head[12:16]
    if chunk == b"VP8 " and len(head) >= 30:
        return (int.from_bytes(head[26:28], "little") & 0x3FFF,
                int.from_bytes(head[28:30], "little") & 0x3FFF)
    if chunk == b"VP8L" and len(head) >= 25:
        bits = int.from_bytes(head[21:25], "little")
        return (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1
    if chunk == b"VP8X" and len(head) >= 30:
        return int.from_bytes(head[24:27], "little") + 1, int.from_bytes(head[27:30], "little") + 1
    raise InputError(f"{source}: a WebP image whose header does not say its size")


def decode_image(data: bytes, source: str) -> np.ndarray:
    """Encoded image bytes -> (H, W, 3) uint8 BGR, after checking the byte and pixel limits.

    Raises InputError naming ``source``: too many bytes, a header over the size limits or of an
    unknown format, bytes that do not decode, or a decoded size other than the header's.
    """
    limits.check_count(source, len(data), limits.MAX_IMAGE_BYTES, "bytes")
    width, height = encoded_image_size(data, source)
    limits.check_image_size(source, width, height)
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise InputError(f"{source}: the image bytes do not decode as an image ({len(data)} bytes)")
    if image.shape[:2] != (height, width):
        raise InputError(f"{source}: the header says {width}x{height} but the image decodes to "
                         f"{image.shape[1]}x{image.shape[0]}")
    return image
