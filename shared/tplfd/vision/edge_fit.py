"""Sub-pixel alignment of a part's outline to its edge in an image (a rigid motion of the table plane).

The outline is a closed polygon in the part's frame (metres) with outward normals. At a pose
(x, y, theta) each outline point is projected into the image and the image is sampled along its
normal; the edge is the first step outwards where the colour distance to the part's colour rises
strongly (a parabola through that step's steepest sample gives it to a fraction of a pixel; a later,
steeper step is a side wall's foot, :func:`_first_step`). The pose then moves to minimise the
point-to-tangent distances of the outline to those edge points (Gauss-Newton on x, y, theta, with
Tukey weights), searching +-4 px, then +-2, then +-1.5. A disc has no orientation: theta stays.

The colour distance is measured on the image at the table's light, to the part's own median colour,
so the table's texture, its mortar lines and a soft shadow beside the part do not pull the fit. For a
textured part (a bolt: dark thread lines on bright metal) the distance is the chromaticity's (the
log colour minus its mean over the channels, x CHROMA_SCALE): its print or thread, of the part's own
hue, makes no edge inside it, and a shadow, which darkens every channel alike, none beside it.
Nor do its side walls, of its hue: through a pinhole its edge is sought where the walls that face
the camera meet the table, beyond the outline (``walls``, :func:`wall_offsets`).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from tplfd.vision.camera import Camera
from tplfd.vision.table_look import LitImage

SEARCH_PX = (4.0, 2.0, 1.5, 1.5)
SEEN_PX = 1.5              # an outline point whose edge is found within this many pixels sees it (EdgeFit.seen)
MIN_STEP = 12.0            # least colour-distance rise (grey levels per pixel) that counts as the edge
CHROMA_SCALE = 100.0       # chromaticity distance (log units) in grey levels: wood to steel grey ~40


@dataclasses.dataclass(frozen=True)
class EdgeFit:
    """A fitted pose and how well the outline found its edge.

    pose : array, shape (3,)   x, y, theta on the table
    seen : float               fraction of the outline points that found an edge within SEEN_PX (1.5 px)
    across : float             how well those points hold the pose in its least held direction: the
                               smaller eigenvalue of sum(n n^T) over their normals n / N (a rectangle
                               seen all round 0.4-0.5; seen along two parallel sides only, about 0)
    rms_px : float             rms distance of those points to their edge, pixels
    offsets : array, shape (N,) each outline point's distance to its edge along its outward normal
                               at the fitted pose, metres (nan where no edge was found)
    """

    pose: np.ndarray
    seen: float
    across: float
    rms_px: float
    offsets: np.ndarray

    @property
    def held(self) -> float:
        """How well the seen edge fixes the position: the determinant of the seen points' normals'
        scatter / N^2, (seen - across) x across (its eigenvalues / N sum to ``seen``); the larger,
        the smaller the area the position is uncertain over."""
        return (self.seen - self.across) * self.across


def outline_normals(points: np.ndarray) -> np.ndarray:
    """Unit outward normals (N, 2) of a closed polygon (N, 2) (either winding)."""
    tangent = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    normal = np.column_stack([tangent[:, 1], -tangent[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
    centre = points.mean(axis=0)
    if np.mean(np.sum((points - centre) * normal, axis=1)) < 0:
        normal = -normal
    return normal


def _place(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return points @ np.array([[c, s], [-s, c]]) + pose[:2]


def fit_outline(lit: LitImage, colour: np.ndarray, points: np.ndarray, pose: np.ndarray, camera: Camera,
                oriented: bool = True, measure_px: float = SEEN_PX, chroma: bool = False, walls: float = 0.0) -> EdgeFit:
    """Align an outline to its part's edge.

    lit : the image at the table's light
    colour : array, shape (3,)              the part's median colour at that light
    points : array, shape (N, 2)            the outline in the part's frame, metres
    pose : array, shape (3,)                starting pose (x, y, theta), within a few pixels
    oriented : False for a disc (theta is not fitted)
    measure_px : how far from the fitted outline ``EdgeFit.offsets`` looks for each point's edge
    chroma : measure the colour distance on the chromaticity (a textured part)
    walls : height (m) of the side walls under the outline whose edge is seen where they meet the
        table (:func:`wall_offsets`), 0: the outline's own edge is seen all round
    """
    pose = np.asarray(pose, dtype=float).copy()
    normals = outline_normals(points)
    pad = max(max(SEARCH_PX), measure_px) + 3
    world = _place(points, pose)
    outwards = outline_normals(world)
    feet = world + _walls(world, outwards, camera, walls)[:, None] * outwards
    distance, origin = _distance_window(lit, colour, np.vstack([world, feet]), camera, pad, chroma)
    metres_px = camera.metres_per_pixel(camera.table_to_pixel(pose[None, :2]))
    for search in SEARCH_PX:
        world, n_world, residual, ok = _measure(distance, origin, points, normals, pose, camera, metres_px, search, walls)
        tukey = np.where(ok, np.clip(1 - (residual / (search * metres_px)) ** 2, 0, None) ** 2, 0.0)
        lever = np.column_stack([-(world[:, 1] - pose[1]), world[:, 0] - pose[0]])
        J = np.column_stack([n_world, np.sum(n_world * lever, axis=1)])[:, :3 if oriented else 2]
        if tukey.sum() < 3 * J.shape[1]:
            break
        Jw = J * tukey[:, None]
        delta = np.linalg.solve(Jw.T @ J + 1e-12 * np.eye(J.shape[1]), Jw.T @ residual)
        pose[:len(delta)] += delta
    _, n_world, residual, ok = _measure(distance, origin, points, normals, pose, camera, metres_px, SEEN_PX, walls)
    seen = ok & (np.abs(residual) <= SEEN_PX * metres_px)
    across = float(np.linalg.eigvalsh(n_world[seen].T @ n_world[seen])[0]) / len(points) if seen.any() else 0.0
    rms = float(np.sqrt(np.mean((residual[seen] / metres_px) ** 2))) if seen.any() else np.inf
    if measure_px != SEEN_PX:
        _, _, residual, ok = _measure(distance, origin, points, normals, pose, camera, metres_px, measure_px, walls)
    offsets = np.where(ok & (np.abs(residual) <= measure_px * metres_px), residual, np.nan)
    return EdgeFit(pose, float(np.mean(seen)), across, rms, offsets)


def wall_offsets(points: np.ndarray, pose: np.ndarray, camera: Camera, walls: float) -> np.ndarray:
    """How far beyond each point of an outline (N, 2) at ``pose`` (3,) the part's edge is seen when side
    walls ``walls`` m tall stand under it, (N,) metres along its outward normals (:func:`_walls`)."""
    world = _place(points, pose)
    return _walls(world, outline_normals(world), camera, walls)


def _walls(world: np.ndarray, normals: np.ndarray, camera: Camera, walls: float) -> np.ndarray:
    """:func:`wall_offsets` of the outline ``world`` (N, 2) on the table with outward ``normals`` (N, 2).

    The outline lies on the table plane where the camera's rays through the top face meet it.
    Through a pinhole the wall under an outline point is seen from that point towards the point's
    foot (the top point's x, y on the table); where that runs
    outwards, the wall stands in front of the table beyond the outline, and a colour distance that
    does not tell the wall from its top face (the chromaticity: a wall is a shade of its face) sees
    the edge at the foot. Where it runs inwards the wall is hidden under the top face: 0.
    """
    if walls == 0.0 or not camera.perspective:
        return np.zeros(len(world))
    foot = camera.pixel_to_table(camera.table_to_pixel(world), camera.table_z + walls)
    return np.maximum(np.sum((foot - world) * normals, axis=1), 0.0)


def _measure(distance, origin, points, normals, pose, camera: Camera, metres_px: float, search: float,
             walls: float = 0.0):
    """The outline at ``pose`` and its points' distances to their edges within ``search`` px (the
    edge expected :func:`wall_offsets` beyond the outline).

    returns : world (N, 2), outward normals (N, 2), residual (N,) metres along them, found (N,) bool
    """
    world = _place(points, pose)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    n_world = normals @ np.array([[c, s], [-s, c]])
    beyond = _walls(world, n_world, camera, walls)
    expected = world + beyond[:, None] * n_world
    uv = camera.table_to_pixel(expected)
    d = camera.table_to_pixel(expected + metres_px * n_world) - uv
    d /= np.linalg.norm(d, axis=1, keepdims=True) + 1e-12
    offsets, ok = _edge_offsets(distance, uv - origin, d, search)
    edge_xy = camera.pixel_to_table(uv + offsets[:, None] * d)
    return world, n_world, np.sum((edge_xy - world) * n_world, axis=1) - beyond, ok


def _distance_window(lit: LitImage, colour: np.ndarray, world: np.ndarray, camera: Camera,
                     pad: float, chroma: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Colour distance to ``colour`` (h, w) float32 in the window around the projected outline (of
    the chromaticities if ``chroma``)."""
    uv = camera.table_to_pixel(world)
    H, W = lit.shape[:2]
    u0, v0 = (np.floor(uv.min(axis=0) - pad - 2).astype(int)).clip(0)
    u1, v1 = np.ceil(uv.max(axis=0) + pad + 2).astype(int)
    u1, v1 = min(W, u1), min(H, v1)
    window = lit.window(u0, v0, max(u0 + 1, u1), max(v0 + 1, v1))
    if chroma:
        window = CHROMA_SCALE * (_chromaticity(window) - _chromaticity(np.asarray(colour, np.float32)))
    else:
        window = window - np.asarray(colour, np.float32)
    return np.sqrt((window * window).sum(axis=2)).astype(np.float32), np.array([u0, v0], float)


def _chromaticity(colour: np.ndarray) -> np.ndarray:
    """log(1 + colour) minus its mean over the channels, shape (..., 3): unchanged by a gain."""
    log = np.log1p(np.maximum(colour, 0.0))
    return log - log.mean(axis=-1, keepdims=True)


def _edge_offsets(distance: np.ndarray, uv: np.ndarray, direction: np.ndarray,
                  search: float) -> tuple[np.ndarray, np.ndarray]:
    """Sub-pixel offset (N,) along each direction of the first strong rise of ``distance`` outwards,
    and which points found one (N,) bool."""
    steps = np.arange(-search - 0.5, search + 0.51, 0.5)
    samples = uv[:, None, :] + steps[None, :, None] * direction[:, None, :]      # (N, S, 2)
    values = cv2.remap(distance, samples[..., 0].astype(np.float32), samples[..., 1].astype(np.float32),
                       cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)        # (N, S)
    rise = (values[:, 2:] - values[:, :-2]) / 1.0                                # per pixel, at steps[1:-1]
    k = _first_step(rise)
    n = np.arange(len(k))
    best = rise[n, k]
    inner = (k > 0) & (k < rise.shape[1] - 1)
    left, right = rise[n, np.maximum(k - 1, 0)], rise[n, np.minimum(k + 1, rise.shape[1] - 1)]
    curvature = left - 2 * best + right
    shift = np.where(inner & (curvature < 0), 0.5 * (left - right) / np.where(curvature < 0, curvature, -1), 0.0)
    offsets = steps[1:-1][k] + 0.5 * np.clip(shift, -0.5, 0.5)
    return offsets, inner & (best >= MIN_STEP)


def _first_step(rise: np.ndarray) -> np.ndarray:
    """Per row of ``rise`` (N, S), sampled from inside the part outwards, the index (N,) of the steepest
    sample of its first step: the first run of samples rising by at least MIN_STEP / 2 per pixel that
    reaches MIN_STEP (the row's steepest sample when none does).

    The part's edge is where its colour ends, not the steepest step in reach: through a pinhole a dark
    part's side wall, a shade of its top face, lies between that face and the table, and the wall's
    foot on the table is the steeper step (holder top 48 -> wall 26 -> wood ~150 grey levels).
    """
    S = rise.shape[1]
    index = np.arange(S)[None, :]
    strong = rise >= MIN_STEP
    start = np.where(strong.any(axis=1), np.argmax(strong, axis=1), 0)[:, None]
    broken = (rise < 0.5 * MIN_STEP) & (index > start)
    end = np.where(broken.any(axis=1), np.argmax(broken, axis=1), S)[:, None]
    run = np.where((index >= start) & (index < end), rise, -np.inf)
    return np.where(strong.any(axis=1), np.argmax(run, axis=1), np.argmax(rise, axis=1))
