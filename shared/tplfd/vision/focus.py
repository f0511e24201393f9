"""Features only where a model's objects are: a coarse pass, then a fine one (issue 13).

Reproducing in a new scene needs the features of the relevant objects, not of the whole image.

1. Coarse: the features of the image at half resolution (a quarter of the pixels; keypoint
   positions and sizes scaled back to full-resolution pixels), each object located in them
   (:func:`tplfd.vision.object_model.locate`, its ambiguity check included) by the model features
   a coarse keypoint can match: those not smaller than the smallest coarse keypoint over
   (1 + the scale tolerance). A smaller one agrees with no rigid pose there (the size check of
   :func:`tplfd.vision.geometry.inlier_matrix`) and only costs matching (issue 13: under ~2.9 px,
   half of pick_place's model features; the coarse fits 7.6 -> 5.2 ms of CPU per object, the
   same poses and support on 8 scenes).
2. Fine: the features at full resolution in a window around each coarse pose, the extent of the
   object's model features plus a margin; the windows' features, in full-image pixels, are what
   the objects are then located in, as precisely as in the whole image.

If an object is not found in the coarse pass (too few of its features survive at half resolution,
or its fit is ambiguous there), it is looked for at full resolution in small windows around each of
its features where they were in the demonstrations, when that is one place (an object that stays
where it is: glue's second frame, 21 features of 2-5 px spread over half the image, not found
coarsely in 5 of 12 scenes); if it moved between them, or is not found there, the whole image is
detected at full resolution, as without focus.
Figures (time, localisation against the whole-image one): docs/motion.md, ``tplfd bench vision``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import cv2
import numpy as np

from tplfd.errors import FrameNotFoundError, InputError
from tplfd.vision.camera import Camera
from tplfd.vision.config import VisionConfig
from tplfd.vision.features import Features, detect_features
from tplfd.vision.image import as_gray
from tplfd.vision.object_model import ObjectModel, locate

COARSE_SCALE = 0.5
MARGIN_SIZES = 2.0     # the fine window reaches this many of the model's largest keypoints beyond it
MARGIN_PX = 12         # and at least this many pixels
DEMO_WINDOW_FRACTION = 0.25   # an object not found coarsely is looked for where it stood in the
                              # demonstrations if those windows are at most this part of the image


def coarse_features(gray: np.ndarray, config: VisionConfig, source: str) -> Features:
    """Features of ``gray`` (H, W) detected at COARSE_SCALE, in full-resolution pixels."""
    small = cv2.resize(gray, None, fx=COARSE_SCALE, fy=COARSE_SCALE, interpolation=cv2.INTER_AREA)
    found = detect_features(small, config, source)
    return Features((found.uv + 0.5) / COARSE_SCALE - 0.5, found.angle, found.response,
                    found.size / COARSE_SCALE, found.descriptors, found.detector, source)


def coarse_model(model: ObjectModel, coarse: Features, config: VisionConfig) -> ObjectModel:
    """``model`` with only the features a keypoint of ``coarse`` can match within the scale
    tolerance (all of them if none would be left)."""
    keep = model.size * (1.0 + config.scale_tolerance) >= coarse.size.min(initial=np.inf)
    if keep.all() or not keep.any():
        return model
    return dataclasses.replace(model, xy=model.xy[keep], ang=model.ang[keep], size=model.size[keep],
                               descriptors=model.descriptors[keep])


def _feature_pixels(model: ObjectModel, pos: np.ndarray, ang: float, camera: Camera) -> np.ndarray:
    """Pixels (K, 2) of the model's features with its lead frame at (pos, ang) on the table."""
    c, s = np.cos(ang), np.sin(ang)
    on_table = pos + model.xy @ np.array([[c, s], [-s, c]])
    return camera.table_to_pixel(on_table, camera.table_z + model.height)   # its features' plane


def _clipped(u0: float, v0: float, u1: float, v1: float, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    height, width = shape
    return (int(max(0, np.floor(u0))), int(max(0, np.floor(v0))),
            int(min(width, np.ceil(u1) + 1)), int(min(height, np.ceil(v1) + 1)))


def object_window(model: ObjectModel, pos: np.ndarray, ang: float, camera: Camera,
                  shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """Pixel window (u0, v0, u1, v1) that holds the model's features with its lead frame at
    (pos, ang) on the table, plus the margin, clipped to the image ``shape`` (H, W)."""
    uv = _feature_pixels(model, pos, ang, camera)
    margin = max(MARGIN_PX, MARGIN_SIZES * float(model.size.max(initial=0.0)))
    (u0, v0), (u1, v1) = uv.min(axis=0) - margin, uv.max(axis=0) + margin
    return _clipped(u0, v0, u1, v1, shape)


def demo_windows(model: ObjectModel, camera: Camera,
                 shape: tuple[int, int]) -> list[tuple[int, int, int, int]] | None:
    """Windows around each model feature where it was in every demonstration (``demo_poses``),
    each reaching its margin (MARGIN_SIZES of its own keypoint size) beyond, overlapping ones
    merged; None if they cover more than DEMO_WINDOW_FRACTION of the image ``shape`` (H, W): the
    object moved between the demonstrations, so where it is now is not known."""
    uv = np.array([_feature_pixels(model, pose[:2], pose[2], camera) for pose in model.demo_poses])
    margin = np.maximum(MARGIN_PX, MARGIN_SIZES * model.size)[:, None]
    low, high = uv.min(axis=0) - margin, uv.max(axis=0) + margin               # (K, 2) each
    windows = _merged([_clipped(*lo, *hi, shape) for lo, hi in zip(low, high)])
    if sum((u1 - u0) * (v1 - v0) for u0, v0, u1, v1 in windows) > DEMO_WINDOW_FRACTION * shape[0] * shape[1]:
        return None
    return windows


def window_features(gray: np.ndarray, windows: Sequence[tuple[int, int, int, int]],
                    config: VisionConfig, source: str) -> Features:
    """Full-resolution features of ``gray`` inside the windows (overlaps merged into their
    bounding box), in full-image pixels, strongest first (the whole image's if no window has any)."""
    parts = []
    for u0, v0, u1, v1 in _merged(list(windows)):
        try:
            found = detect_features(gray[v0:v1, u0:u1], config, source)
        except InputError:           # a window without any feature holds no object either
            continue
        parts.append(Features(found.uv + [u0, v0], found.angle, found.response, found.size,
                              found.descriptors, found.detector, source))
    if not parts:
        return detect_features(gray, config, source)
    order = np.argsort(-np.concatenate([p.response for p in parts]), kind="stable")
    return Features(*(np.concatenate([getattr(p, name) for p in parts])[order]
                      for name in ("uv", "angle", "response", "size", "descriptors")),
                    parts[0].detector, source)


def _merged(windows: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Windows with every overlapping pair replaced by its bounding box, until none overlap."""
    merged = True
    while merged:
        merged = False
        for i in range(len(windows)):
            for j in range(i + 1, len(windows)):
                a, b = windows[i], windows[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    windows[i] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    del windows[j]
                    merged = True
                    break
            if merged:
                break
    return windows


def focused_features(image: np.ndarray, models: Sequence[ObjectModel], camera: Camera,
                     config: VisionConfig, source: str = "image") -> Features:
    """The features that locate ``models`` in ``image`` (H, W, 3) or (H, W): full-resolution
    features in a window around each object's coarse pose, or, for an object not found coarsely,
    around where it stood in the demonstrations if that is one place and it is found there; of the
    whole image otherwise (or when there is no object to find)."""
    gray = as_gray(image, source)
    if not models:
        return detect_features(gray, config, source)
    coarse = coarse_features(gray, config, source)
    windows, unplaced = [], []
    for model in models:
        try:
            pos, ang, _ = locate(coarse_model(model, coarse, config), coarse, camera, config)
        except FrameNotFoundError:
            unplaced.append(model)
            continue
        windows.append(object_window(model, pos, ang, camera, gray.shape[:2]))
    for model in unplaced:
        found = demo_windows(model, camera, gray.shape[:2])
        if found is None:
            return detect_features(gray, config, source)
        windows += found
    features = window_features(gray, windows, config, source)
    for model in unplaced:
        try:
            locate(model, features, camera, config)
        except FrameNotFoundError:
            return detect_features(gray, config, source)
    return features
