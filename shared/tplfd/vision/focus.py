"""Features only where a model's objects are: a coarse pass, then a fine one (issue 13).

Reproducing in a new scene needs the features of the relevant objects, not of the whole image.

1. Coarse: the features of the image at 0.4 of its resolution (16 % of the pixels; keypoint
   positions and sizes scaled back to full-resolution pixels), each object located in them
   (:func:`tplfd.vision.object_model.locate`, its ambiguity check included) by the model features
   a coarse keypoint can match: those not smaller than the smallest coarse keypoint over
   (1 + the scale tolerance). A smaller one agrees with no rigid pose there (the size check of
   :func:`tplfd.vision.geometry.inlier_matrix`) and only costs matching (issue 13: at half
   resolution under ~2.9 px, half of pick_place's model features; the coarse fits 7.6 -> 5.2 ms
   of CPU per object, the same poses and support on 8 scenes). The objects this pass does not
   place and that moved between the demonstrations get a second pass at half resolution
   (COARSE_SCALES; issue 13: the 0.4 pass's SIFT ~19 ms of CPU instead of ~31, pick_place's
   features ~67 -> ~55 ms per image; a small part, handover's package of 2-4 px features, is not
   placed at 0.4 in 2 of 15 scenes of seeds 0-2 and costs both passes there, 4 of 120 scenes of
   all the tasks, instead of the whole image).
2. Fine: the features at full resolution in windows around each model feature at its coarse
   pose, each reaching its SIFT descriptor's half-width (3 of its own keypoint sizes, at least
   12 px, at most 72 px) beyond it, overlapping ones merged into their bounding box: a few large
   keypoints no longer widen the whole object's window (issue 13: pick_place's windows 155 -> 66
   thousand pixels, glue's 387 -> 103, seed 1, 5 scenes; without the 72 px cap 115 and 143; with
   2 sizes a synthetic part's pose came 0.050 mm from the whole image's, 0.020 with 3). The
   windows' features, in full-image pixels, are what the objects are then located in, as
   precisely as in the whole image (within 0.012 mm and 0.015 deg on 11 scenes; a keypoint under
   12 px lying 24 px or more inside its window is the whole image's, 95 % of them bit-identical;
   12-24 px inside, the same position but its descriptor changed by the crop's reflected border;
   nearer the edge moved by up to 0.6 px, or missing: docs/motion.md).
3. The windows must be where the features are: if the pose an object is found at in them moves
   one of its features by more than the fit's tolerance (``geometric_threshold_px``) from where
   its windows were placed (its coarse place, or the range it stood in in the demonstrations,
   below), the coarse pose was imprecise and features can have fallen outside or
   at the edge of their windows; the windows are placed again at the pose found and detected
   anew, until they hold (PLACEMENT_ROUNDS). Issue 9: glue seed 3, new scene 5 (pinhole), its
   table frame (11 features of 2-5 px over 800 px of the image) was placed by 3 half-resolution
   keypoints, 15 px off (a single half-resolution pass; the 0.4 pass does not place it and its
   demonstration windows hold it); its windows held 5 of the 11 (3 outside them, 3 at their edge) and the
   fit there, 3.34 mm off, was returned; now the second pass finds all 11, 0.04 mm off as in the
   whole image (a third confirms it). A padded crop (keypoints kept only inside the window) brought
   back those at the edge but not those outside. Where the coarse pose is good (0.3-0.4 px off at
   half resolution: 10 of those 11 scenes) one pass suffices.

If an object is not found in a coarse pass (too few of its features survive at its resolution,
or its fit is ambiguous there), it is looked for at full resolution in small windows around each of
its features where they were in the demonstrations, when that is one place (an object that stays
where it is: glue's second frame, 21 features of 2-5 px spread over half the image, not found
at half resolution in 5 of 12 scenes); if it moved between them, the next coarse pass looks for
it, and after the last the whole image is detected at full resolution, as without focus. So is it when any object is not found in the fine windows: a coarse
pose can be a false fit (battery_contact seed 2, top view, new scene 2: its table frame, 19
features of 2-6 px over the whole image, fitted 4 coarse keypoints of the wood grain 0.3 m from
where it is; the windows there held none of it and the scene was not reproduced). The poses that
check finds are returned with the features (:func:`located_features`): a localisation in them takes
them instead of fitting every object again.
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

COARSE_SCALES = (0.4, 0.5)   # the coarse passes, in turn for the objects the one before did not place
MARGIN_SIZES = 3.0     # a feature's fine window reaches this many of its keypoint sizes beyond it:
                       # its SIFT descriptor's half-width (4 x 4 cells of 1.5 sizes)
MARGIN_PX = 12         # and at least this many pixels
MARGIN_MAX_PX = 72     # and at most this many: the few larger keypoints' (> 24 px) would otherwise
                       # set most of the windows' area; their descriptors, computed from the part
                       # of their support inside (OpenCV leaves the outside out), still match
DEMO_WINDOW_FRACTION = 0.25   # an object not found coarsely is looked for where it stood in the
                              # demonstrations if those windows are at most this part of the image
PLACEMENT_ROUNDS = 3   # fine passes, each placing the windows where the one before found the objects


def coarse_features(gray: np.ndarray, config: VisionConfig, source: str,
                    scale: float = COARSE_SCALES[0]) -> Features:
    """Features of ``gray`` (H, W) detected at ``scale`` of its resolution, in full-resolution
    pixels."""
    small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    found = detect_features(small, config, source)
    return Features((found.uv + 0.5) / scale - 0.5, found.angle, found.response,
                    found.size / scale, found.descriptors, found.detector, source)


def coarse_model(model: ObjectModel, coarse: Features, config: VisionConfig) -> ObjectModel:
    """``model`` with only the features a keypoint of ``coarse`` can match within the scale
    tolerance (all of them if none would be left)."""
    keep = model.size * (1.0 + config.scale_tolerance) >= coarse.size.min(initial=np.inf)
    if keep.all() or not keep.any():
        return model
    return dataclasses.replace(model, xy=model.xy[keep], ang=model.ang[keep], size=model.size[keep],
                               descriptors=model.descriptors[keep])


def feature_pixels(model: ObjectModel, pos: np.ndarray, ang: float, camera: Camera) -> np.ndarray:
    """Pixels (K, 2) of the model's features with its lead frame at (pos, ang) on the table."""
    c, s = np.cos(ang), np.sin(ang)
    on_table = pos + model.xy @ np.array([[c, s], [-s, c]])
    return camera.table_to_pixel(on_table, camera.table_z + model.height)   # its features' plane


def object_windows(model: ObjectModel, pos: np.ndarray, ang: float, camera: Camera,
                   shape: tuple[int, int]) -> list[tuple[int, int, int, int]]:
    """Pixel windows (u0, v0, u1, v1) that hold the model's features with its lead frame at
    (pos, ang) on the table: one around each feature, reaching its margin (MARGIN_SIZES of its own
    keypoint size, at least MARGIN_PX, at most MARGIN_MAX_PX) beyond it, overlapping ones merged,
    clipped to the image ``shape`` (H, W). A large keypoint widens only its own window, not the
    whole object's."""
    uv = feature_pixels(model, pos, ang, camera)
    return _feature_windows(model, uv, uv, shape)


def demo_windows(model: ObjectModel, camera: Camera,
                 shape: tuple[int, int]) -> list[tuple[int, int, int, int]] | None:
    """Windows around each model feature where it was in every demonstration (``demo_poses``),
    each reaching its margin beyond, overlapping ones merged (:func:`object_windows`); None if they
    cover more than DEMO_WINDOW_FRACTION of the image ``shape`` (H, W): the object moved between
    the demonstrations, so where it is now is not known."""
    place = _demo_place(model, camera, shape)
    return None if place is None else _feature_windows(model, *place, shape)


def _demo_place(model: ObjectModel, camera: Camera,
                shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray] | None:
    """The pixels (K, 2) from which to which each model feature ranged over the demonstrations, or
    None if the windows they need cover more than DEMO_WINDOW_FRACTION of the image (H, W)."""
    uv = np.array([feature_pixels(model, pose[:2], pose[2], camera) for pose in model.demo_poses])
    low, high = uv.min(axis=0), uv.max(axis=0)
    windows = _feature_windows(model, low, high, shape)
    if sum((u1 - u0) * (v1 - v0) for u0, v0, u1, v1 in windows) > DEMO_WINDOW_FRACTION * shape[0] * shape[1]:
        return None
    return low, high


def _feature_windows(model: ObjectModel, low: np.ndarray, high: np.ndarray,
                     shape: tuple[int, int]) -> list[tuple[int, int, int, int]]:
    """The windows from ``low`` to ``high`` (K, 2) pixels of each model feature, plus its margin,
    clipped to ``shape`` (H, W) and merged where they overlap; those wholly outside it dropped."""
    margin = np.clip(MARGIN_SIZES * model.size, MARGIN_PX, MARGIN_MAX_PX)[:, None]
    size = np.array(shape[::-1])                                           # (W, H)
    boxes = np.hstack([np.clip(np.floor(low - margin), 0, size), np.clip(np.ceil(high + margin) + 1, 0, size)])
    boxes = boxes[(boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])]
    return _merged(boxes.astype(int))


def window_features(gray: np.ndarray, windows: Sequence[tuple[int, int, int, int]],
                    config: VisionConfig, source: str) -> Features:
    """Full-resolution features of ``gray`` inside the windows (overlaps merged into their
    bounding box), in full-image pixels, strongest first (the whole image's if no window has any)."""
    parts = []
    for u0, v0, u1, v1 in _merged(windows):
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


def _merged(windows: Sequence[tuple[int, int, int, int]] | np.ndarray) -> list[tuple[int, int, int, int]]:
    """Windows (u0, v0, u1, v1), each group of overlapping ones replaced by its bounding box, until
    none overlap."""
    boxes = np.array(windows, dtype=int).reshape(-1, 4)
    while len(boxes) > 1:
        u0, v0, u1, v1 = boxes.T
        overlap = (u0[:, None] < u1) & (u0 < u1[:, None]) & (v0[:, None] < v1) & (v0 < v1[:, None])
        overlap |= np.eye(len(boxes), dtype=bool)
        group = np.arange(len(boxes))
        while True:                    # each box takes the least group of those it overlaps
            joined = np.where(overlap, group, len(boxes)).min(axis=1)
            if np.array_equal(joined, group):
                break
            group = joined
        if np.array_equal(group, np.arange(len(boxes))):         # no two overlap
            break
        order = np.argsort(group, kind="stable")
        starts = np.flatnonzero(np.r_[True, np.diff(group[order]) != 0])
        boxes = np.hstack([np.minimum.reduceat(boxes[order, :2], starts),
                           np.maximum.reduceat(boxes[order, 2:], starts)])
    return [tuple(int(x) for x in box) for box in boxes]


def focused_features(image: np.ndarray, models: Sequence[ObjectModel], camera: Camera,
                     config: VisionConfig, source: str = "image",
                     scales: Sequence[float] = COARSE_SCALES) -> Features:
    """The features that locate ``models`` in ``image`` (H, W, 3) or (H, W): full-resolution
    features in a window around each object's coarse pose, or, for an object not found coarsely,
    around where it stood in the demonstrations if that is one place, placed again where the
    objects are found in them if they moved a feature by more than the fit's tolerance; of the
    whole image if an object is not found in those windows (its coarse pose was wrong, or it is not
    where it stood), if the windows do not settle in PLACEMENT_ROUNDS, or when there is no object
    to find. ``scales``: the coarse passes' scales, in turn for the objects the one before did not
    place."""
    return located_features(image, models, camera, config, source, scales)[0]


def located_features(image: np.ndarray, models: Sequence[ObjectModel], camera: Camera,
                     config: VisionConfig, source: str = "image", scales: Sequence[float] = COARSE_SCALES
                     ) -> tuple[Features, list[tuple[np.ndarray, float, int]] | None]:
    """:func:`focused_features` and each model's pose in them, as :func:`locate` finds it with
    ``camera`` and ``config`` ((pos (2,), ang, n_inliers) per model, in order; found by the check
    that every object is in the windows' features and that the windows are where it is found, so a
    localisation need not fit it again: issue 13, 2 of a pick_place reproduction's 6 fits), or None
    with the whole image's features."""
    gray = as_gray(image, source)
    if not models:
        return detect_features(gray, config, source), None
    shape = gray.shape[:2]
    places: list = [None] * len(models)  # per model, the pixels (K, 2) from which to which its features may be
    unplaced = list(range(len(models)))
    for scale in scales:
        coarse = coarse_features(gray, config, source, scale)
        moved = []
        for m in unplaced:
            try:
                pos, ang, _ = locate(coarse_model(models[m], coarse, config), coarse, camera, config)
            except FrameNotFoundError:
                places[m] = _demo_place(models[m], camera, shape)
                if places[m] is None:        # it moved between the demonstrations: the next pass
                    moved.append(m)
                continue
            uv = feature_pixels(models[m], pos, ang, camera)
            places[m] = (uv, uv)
        unplaced = moved
        if not unplaced:
            break
    else:
        return detect_features(gray, config, source), None
    for _ in range(PLACEMENT_ROUNDS):
        windows = [w for model, place in zip(models, places) for w in _feature_windows(model, *place, shape)]
        features = window_features(gray, windows, config, source)
        poses, settled = [], True
        for m, model in enumerate(models):     # a coarse pose can be wrong (a false fit at half
            try:                               # resolution) or imprecise (a fit of a few keypoints)
                poses.append(locate(model, features, camera, config))
            except FrameNotFoundError:
                return detect_features(gray, config, source), None
            uv = feature_pixels(model, *poses[-1][:2], camera)
            low, high = places[m]
            if np.any(uv < low - config.geometric_threshold_px) or np.any(uv > high + config.geometric_threshold_px):
                places[m], settled = (uv, uv), False
        if settled:
            return features, poses
    return detect_features(gray, config, source), None
