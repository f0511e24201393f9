"""A region that stands on the table split into the faces of the parts in it; side walls dropped.

Through a pinhole a part with height shows its top face and, on the side towards the camera's
nadir, its side walls; two parts that touch make one region. A face of a matte part is flat (its
colour changes little from pixel to pixel) and its edges are steps, so the flat cores of a region
(pixels whose colour differs from their 3 x 3 neighbours' by under ``FLAT`` in every channel, log
scale) seed its faces, cores of one colour (within ``SAME_COLOUR``) one face each. Every pixel of
the region joins the face of the nearest colour when within ``SAME_COLOUR`` of it and connected to
its core; what no face takes (texture, the boundary between two faces, a wall too thin to seed a
face) stays a region of its own, as it was before the split.

A side wall is told from a top face by the camera's geometry, not by its light (a lamp from the side
lights a wall brighter than its top): a face or a leftover piece B is a wall of a face A that it
touches when it is a shade of A (the same chromaticity, any brightness), lies on the side of A
towards the foot of its rays (``down``: where a point above the table sinks to as it comes down to
the table) and lies within the band that A's outline sweeps on its way down from the tallest part's
height (``TALLEST_WALL``, in multiples of ``down``'s 5 cm): there is no top face beyond it that
could be A's wall. B is dropped: the part is found by its top face. A camera that sees no walls (the
ideal top view) gives no ``down``: nothing is dropped.

Images here are the coarse image at the table's light (h, w, 3) float32 and masks (h, w) bool.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

FLAT = 0.08           # log-colour change within 3 x 3 pixels under which a pixel is flat
SAME_COLOUR = 0.25    # log-colour distance within which pixels belong to one face
WALL_CHROMA = 0.12    # spread of the channels' log-ratios under which a wall is a shade of its top face
TALLEST_WALL = 2.0    # the tallest part's height (10 cm) in multiples of ``down``'s 5 cm
WALL_INSIDE = 0.9     # share of a wall's pixels that lie in the band its top face sweeps down


def split_faces(lit: np.ndarray, mask: np.ndarray, min_core_px: int,
                down: Callable[[np.ndarray], np.ndarray] | None = None) -> list[np.ndarray]:
    """The faces of one region, side walls dropped, and what is left of it, as masks (h, w) bool.

    lit : array, shape (h, w, 3)    the region's box of the image at the table's light
    mask : array, shape (h, w)      the region in that box
    min_core_px : a flat core under this many pixels seeds no face
    down : (2,) pixel of the box -> (2,) displacement in the box's pixels of a point seen there 5 cm
        above the table to its foot on the table (its walls lie that way), or None when the camera
        sees no walls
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
    leftover = _components(cv2.morphologyEx(rest.astype(np.uint8), cv2.MORPH_OPEN, kernel).astype(bool),
                           min_core_px)
    pieces = faces + [(piece, np.median(log[piece], axis=0)) for piece in leftover]
    if down is not None:
        pieces = [(piece, colour) for piece, colour in pieces if not _is_wall(piece, colour, faces, down)]
    return [piece for piece, _ in pieces] or [mask]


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


def _is_wall(piece: np.ndarray, colour: np.ndarray, faces: list[tuple[np.ndarray, np.ndarray]],
             down: Callable[[np.ndarray], np.ndarray]) -> bool:
    """Whether ``piece`` is a side wall of a face it touches: a shade of it, on its side towards the
    table and within the band its outline sweeps down from the tallest part's height."""
    grown = cv2.dilate(piece.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)   # over a boundary pixel
    for top, top_colour in faces:
        if top is piece or not (grown & top).any():
            continue
        shade = top_colour - colour
        if shade.max() - shade.min() >= WALL_CHROMA:
            continue
        centre = _centroid(top)
        sink = np.asarray(down(centre), float)
        if float(np.dot(_centroid(piece) - centre, sink)) <= 0:
            continue
        if (piece & _swept_down(top, TALLEST_WALL * sink)).sum() >= WALL_INSIDE * piece.sum():
            return True
    return False


def _swept_down(face: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The pixels ``face`` (h, w) covers when moved along ``reach`` (2,) pixels (u, v), from 0 to all of it,
    grown by a pixel (its edge)."""
    steps = int(np.ceil(np.abs(reach).max())) + 1
    swept = face.astype(np.uint8)
    h, w = face.shape
    for t in np.linspace(0.0, 1.0, steps)[1:]:
        shift = np.float32([[1, 0, t * reach[0]], [0, 1, t * reach[1]]])
        swept |= cv2.warpAffine(face.astype(np.uint8), shift, (w, h), flags=cv2.INTER_NEAREST)
    return cv2.dilate(swept, np.ones((3, 3), np.uint8)).astype(bool)


def _centroid(mask: np.ndarray) -> np.ndarray:
    v, u = np.nonzero(mask)
    return np.array([u.mean(), v.mean()])
