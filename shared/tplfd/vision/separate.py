"""A part found inside a larger region of its colour: two parts of one colour that touch (issue 10).

Two touching parts of one colour make one region (:mod:`tplfd.vision.faces` splits by colour), so
no region has either part's size. The part's known outline is then searched inside the region: at
each orientation (every ``ANGLE_STEP`` within its symmetry) and place, its inside must lie in the
region and its outline on the region's boundary: the part's own edges are the region's, except
where it touches the other part. The best place counts when its outline lies on the boundary along
at least ``MIN_ON_BOUNDARY`` of its length and no other place (farther than half the part's width)
does within ``AMBIGUOUS`` of it: two parts of one shape side by side fit equally well and are
reported, not guessed between.

All of it on the coarse mask of the region (pixels at 1/COARSE of the image's); the place found is a
start for the sub-pixel edge fit (:func:`tplfd.vision.edge_fit.fit_outline`).
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

ANGLE_STEP = math.radians(2.0)
MIN_ON_BOUNDARY = 0.6      # share of the outline that must lie on the region's boundary (a part
                           # fitted into a corner of a larger one has 0.5 or less)
AMBIGUOUS = 0.1            # another place within this share of the best makes the search ambiguous
PLATEAU = 0.02             # scores within this of the best are the same fit (the plateau's middle is taken)
MAX_OUTSIDE = 0.03         # share of the part's inside that may fall outside the region (its soft edge)


@dataclasses.dataclass(frozen=True)
class Place:
    """Where a part's outline fits in a region: ``uv`` (2,) the part's centre, region pixels;
    ``angle`` the orientation tried (radians, turning the outline as the table's angles do); ``on_boundary`` the share
    of its outline on the region's boundary."""

    uv: np.ndarray
    angle: float
    on_boundary: float


def places_in_region(mask: np.ndarray, outline: np.ndarray, to_pixels: np.ndarray, period: float,
                     half_width_px: float) -> list[Place]:
    """The best place of an outline inside a region and the best distinct other one (if any).

    mask : array, shape (h, w), bool     the region
    outline : array, shape (N, 2)        the part's outline in its frame (metres on the table)
    to_pixels : array, shape (2, 2)      table offsets -> region pixel offsets near the region (the
        camera's local Jacobian)
    period : the outline's symmetry (0 a disc: one orientation; else the angles tried span it)
    half_width_px : places nearer than this to the best are the same place
    returns : [best] or [best, other], best first; [] when no place keeps the outline inside the region
    """
    angles = [0.0] if period == 0 else np.arange(0.0, period, ANGLE_STEP)
    r = int(np.ceil(np.linalg.norm(outline, axis=1).max() * np.linalg.norm(to_pixels, 2))) + 2
    region = np.pad(mask, r).astype(np.uint8)                        # room for the outline all round
    boundary = region & ~cv2.erode(region, np.ones((3, 3), np.uint8))
    near_boundary = cv2.dilate(boundary, np.ones((3, 3), np.uint8)).astype(np.float32)
    outside = (1 - region).astype(np.float32)
    best_scores = np.zeros(region.shape, np.float32)
    best_angle = np.zeros(region.shape, np.float32)
    per_angle = []
    for angle in angles:
        c, s = math.cos(angle), math.sin(angle)
        edge, inside = _kernels(outline @ np.array([[c, s], [-s, c]]) @ to_pixels.T, r)   # turned, then seen
        hits = cv2.filter2D(near_boundary, -1, edge, borderType=cv2.BORDER_CONSTANT)
        out = cv2.filter2D(outside, -1, inside, borderType=cv2.BORDER_CONSTANT)
        score = np.where(out <= MAX_OUTSIDE * inside.sum(), hits / edge.sum(), 0.0)
        per_angle.append(score)
        better = score > best_scores
        best_scores = np.where(better, score, best_scores)
        best_angle = np.where(better, angle, best_angle)
    if best_scores.max() <= 0:
        return []
    v, u = np.unravel_index(np.argmax(best_scores), best_scores.shape)
    centre, angle = _plateau(np.stack(per_angle), int(np.argmax([a[v, u] for a in per_angle])), (v, u))
    places = [Place(centre - r, angle * ANGLE_STEP if period else 0.0, float(best_scores[v, u]))]
    vv, uu = np.mgrid[0:region.shape[0], 0:region.shape[1]]
    elsewhere = np.where(np.hypot(uu - u, vv - v) > half_width_px, best_scores, 0.0)
    v2, u2 = np.unravel_index(np.argmax(elsewhere), elsewhere.shape)
    if elsewhere[v2, u2] > 0:
        places.append(Place(np.array([u2 - r, v2 - r], float), float(best_angle[v2, u2]), float(elsewhere[v2, u2])))
    return places


def _plateau(scores: np.ndarray, k: int, peak: tuple[int, int]) -> tuple[np.ndarray, float]:
    """The middle of the best score's plateau: the outline lies within the boundary's +-1 px band over a
    few places and angles alike, and the first of them is off by up to a pixel and an angle step.

    scores : (A, h, w) per angle;  k, peak : the best's angle index and (v, u)
    returns : (2,) place (u, v), region pixels, and the angle index (fractional, may be < 0 or >= A)
    """
    level = scores[k][peak] - PLATEAU
    A = len(scores)
    run = [k]
    for step in (1, -1):                       # the angles next to the best (around the period) that reach it
        j = k + step
        while abs(j - k) < A // 2 and scores[j % A][peak] >= level:
            run.append(j)
            j += step
    v0, u0 = peak
    window = scores[k][max(v0 - 2, 0):v0 + 3, max(u0 - 2, 0):u0 + 3]
    vv, uu = np.nonzero(window >= level)
    place = np.array([uu.mean() + max(u0 - 2, 0), vv.mean() + max(v0 - 2, 0)])
    return place, float(np.mean(run))


def _kernels(outline: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
    """The outline (N, 2) pixels about its centre drawn as an edge kernel (its pixels 1) and an inside
    kernel (the polygon filled, shrunk by two pixels), both (2r + 1, 2r + 1) float32 centred on it."""
    edge = np.zeros((2 * r + 1, 2 * r + 1), np.float32)
    px = np.round(outline + r).astype(int)
    edge[px[:, 1], px[:, 0]] = 1.0
    inside = np.zeros_like(edge)
    cv2.fillPoly(inside, [np.round((outline + r) * 8).astype(np.int32)], 1.0, shift=3)
    inside = cv2.erode(inside, np.ones((5, 5), np.uint8))      # the region's soft edge: a pixel or two short
    return edge, inside
