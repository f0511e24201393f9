"""A region that stands on the table split into the faces of the parts in it; side walls dropped.

Through a pinhole a part with height shows its top face and, on the side towards the camera's
nadir, its side walls; two parts that touch make one region. A face of a matte part is flat (its
colour changes little from pixel to pixel) and its edges are steps, so the flat cores of a region
(pixels whose colour differs from their 3 x 3 neighbours' by under ``FLAT`` in every channel, log
scale) seed its faces, cores of one colour (within ``SAME_COLOUR``) one face each. Every pixel of
the region joins the face of the nearest colour when within ``SAME_COLOUR`` of it and connected to
its core; what no face takes (texture, the boundary between two faces) stays one region of its own,
as it was before the split. A face that is a darker shade of a face it touches (the same
chromaticity, darker by over ``WALL_DARKER`` in log brightness) and lies below it as the camera sees
heights (on the side of the top face towards the foot of its rays, ``down``) is that part's side
wall, lit from the side, and is dropped: a part is found by its top face, which the light from above
makes its brightest. A camera that sees no walls (the ideal top view) gives no ``down``: no face is
dropped.

Images here are the coarse image at the table's light (h, w, 3) float32 and masks (h, w) bool.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

FLAT = 0.08           # log-colour change within 3 x 3 pixels under which a pixel is flat
SAME_COLOUR = 0.25    # log-colour distance within which pixels belong to one face
WALL_DARKER = 0.2     # log-darkening (all channels alike) of a side wall relative to its top face
WALL_CHROMA = 0.12    # spread of the channels' log-darkening under which two faces share a chromaticity


def split_faces(lit: np.ndarray, mask: np.ndarray, min_core_px: int,
                down: Callable[[np.ndarray], np.ndarray] | None = None) -> list[np.ndarray]:
    """The faces of one region, side walls dropped, and what is left of it, as masks (h, w) bool.

    lit : array, shape (h, w, 3)    the region's box of the image at the table's light
    mask : array, shape (h, w)      the region in that box
    min_core_px : a flat core under this many pixels seeds no face
    down : (2,) pixel of the box -> (2,) image direction in which a point at that pixel sinks towards the
        table (its wall lies that way), or None when the camera sees no walls
    returns : masks, each a connected part of ``mask`` (the whole region when it has no face)
    """
    log = np.log1p(np.maximum(lit, 0)).astype(np.float32)
    kernel = np.ones((3, 3), np.uint8)
    change = (cv2.dilate(log, kernel) - cv2.erode(log, kernel)).max(axis=2)
    flat = mask & (change < FLAT)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(flat.astype(np.uint8), connectivity=4)
    cores = sorted((k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= min_core_px),
                   key=lambda k: -stats[k, cv2.CC_STAT_AREA])
    if not cores:
        return [mask]
    colours, face_of = _face_colours([np.median(log[labels == k], axis=0) for k in cores])
    distance = np.stack([np.linalg.norm(log - c, axis=2) for c in colours])       # (F, h, w)
    nearest = np.argmin(distance, axis=0)
    faces = []
    for f, colour in enumerate(colours):
        near = mask & (nearest == f) & (distance[f] < SAME_COLOUR)
        seeds = np.isin(labels, [k for k, of in zip(cores, face_of) if of == f])
        face = _connected_to(near, seeds)
        if face.any():
            faces.append((face, colour))
    rest = mask.copy()
    for face, _ in faces:
        rest &= ~face
    kept = [face for face, colour in faces if down is None or not _is_wall(face, colour, faces, down)]
    leftover = _components(cv2.morphologyEx(rest.astype(np.uint8), cv2.MORPH_OPEN, kernel).astype(bool),
                           min_core_px)
    return kept + leftover if kept or leftover else [mask]


def _face_colours(colours: list[np.ndarray]) -> tuple[list[np.ndarray], list[int]]:
    """The faces' colours from the cores' (a core within SAME_COLOUR of an earlier face's colour joins
    that face) and the face of each core."""
    merged: list[np.ndarray] = []
    face_of = []
    for colour in colours:
        gaps = [np.linalg.norm(colour - m) for m in merged]
        if gaps and min(gaps) < SAME_COLOUR:
            face_of.append(int(np.argmin(gaps)))
        else:
            face_of.append(len(merged))
            merged.append(colour)
    return merged, face_of


def _connected_to(mask: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The pixels of ``mask`` 4-connected to a pixel of ``seeds`` within it."""
    count, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=4)
    hit = np.unique(labels[seeds & mask])
    return np.isin(labels, hit[hit > 0])


def _components(mask: np.ndarray, min_px: int) -> list[np.ndarray]:
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    return [labels == k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= min_px]


def _is_wall(face: np.ndarray, colour: np.ndarray, faces: list[tuple[np.ndarray, np.ndarray]],
             down: Callable[[np.ndarray], np.ndarray]) -> bool:
    """Whether ``face`` is a darker shade of a face it touches, below it (a side wall of that part)."""
    grown = cv2.dilate(face.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)   # over a boundary pixel
    for other, other_colour in faces:
        if other is face or not (grown & other).any():
            continue
        darker = other_colour - colour
        if darker.mean() <= WALL_DARKER or darker.max() - darker.min() >= WALL_CHROMA:
            continue
        top = _centroid(other)
        if float(np.dot(_centroid(face) - top, down(top))) > 0:
            return True
    return False


def _centroid(mask: np.ndarray) -> np.ndarray:
    v, u = np.nonzero(mask)
    return np.array([u.mean(), v.mean()])
