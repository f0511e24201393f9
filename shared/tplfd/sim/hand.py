"""A top-view human hand (back of the hand seen from above) drawn with OpenCV.

Used by the hand-over task of the simulated cell and to render training images for the hand
detector: skin tones, sizes, rotations, finger spread and curl vary with the generator given.
"""

from __future__ import annotations

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.sim.textures import random_background

#: RGB skin tones from light to dark; a hand's tone is drawn between two neighbours.
SKIN_TONES_RGB = np.array([[255, 224, 196], [241, 194, 160], [224, 172, 135], [198, 134, 96],
                           [161, 102, 68], [115, 70, 45], [80, 50, 35]], dtype=float)

_SUPERSAMPLE = 4


def random_skin_rgb(rng: np.random.Generator) -> np.ndarray:
    """A skin tone between two neighbouring entries of SKIN_TONES_RGB, shape (3,)."""
    k = int(rng.integers(len(SKIN_TONES_RGB) - 1))
    a = rng.random()
    return (1 - a) * SKIN_TONES_RGB[k] + a * SKIN_TONES_RGB[k + 1]


def _hand_parts(rng: np.random.Generator | None) -> tuple[list, list, int]:
    """Geometry of a right hand in units of its length, fingers along +x, wrist at -x.

    returns (palm ellipses [(centre (2,), half axes (2,))], capsules [(base (2,), tip (2,),
    width)], mirror sign): the palm is two ellipses; the wrist, four fingers and the thumb capsules.
    """
    jitter = (lambda s: rng.normal(0.0, s)) if rng is not None else (lambda s: 0.0)
    curl = 1.0 if rng is None else float(rng.uniform(0.35, 1.0))  # 1 open, 0.35 a loose fist
    spread = 0.12 if rng is None else float(rng.uniform(0.0, 0.3))  # radians between fingers
    palm = [(np.array([0.0, 0.0]), np.array([0.24, 0.21])),
            (np.array([0.06, 0.0]), np.array([0.17, 0.215]))]  # palm, knuckles
    fingers = [(np.array([-0.12, 0.0]), np.array([-0.22, 0.0]), 0.3)]  # the wrist, a wide capsule
    for k, (y, length, width) in enumerate([(-0.15, 0.31, 0.088), (-0.05, 0.38, 0.094),
                                            (0.05, 0.40, 0.094), (0.15, 0.34, 0.086)]):
        angle = (k - 1.5) * spread + jitter(0.04)
        base = np.array([0.17 - 0.03 * abs(k - 1.5), y])
        reach = length * (curl + jitter(0.05)) if curl < 0.95 else length * (1.0 + jitter(0.03))
        tip = base + max(0.08, reach) * np.array([np.cos(angle), np.sin(angle)])
        fingers.append((base, tip, width))
    thumb_angle = -(0.6 + (0.4 if rng is None else rng.uniform(0.0, 0.7)))  # out to the side
    thumb_base = np.array([-0.06, -0.17])
    thumb_len = 0.3 * (0.6 + 0.4 * curl)
    fingers.append((thumb_base, thumb_base + thumb_len * np.array([np.cos(thumb_angle),
                                                                   np.sin(thumb_angle)]), 0.1))
    mirror = 1 if rng is None or rng.random() < 0.5 else -1  # right or left hand
    return palm, fingers, mirror


def _render_patch(size_px: float, angle: float, rng: np.random.Generator | None):
    """The hand in a square patch around its palm: alpha (P, P) float32 in [0, 1], nail mask (P, P).

    The patch is drawn supersampled and reduced, so edges are anti-aliased.
    """
    palm, fingers, mirror = _hand_parts(rng)
    half = int(np.ceil(0.75 * size_px)) + 2
    big = 2 * half * _SUPERSAMPLE
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s], [s, c]]) @ np.diag([1.0, mirror])
    scale = size_px * _SUPERSAMPLE
    centre = np.array([big / 2.0, big / 2.0])

    def to_px(p: np.ndarray) -> tuple[int, int]:
        q = centre + scale * (R @ p)
        return int(round(q[0])), int(round(q[1]))

    mask = np.zeros((big, big), np.uint8)
    nails = np.zeros((big, big), np.uint8)
    for centre_h, axes in palm:
        axes_px = (max(1, int(scale * axes[0])), max(1, int(scale * axes[1])))
        cv2.ellipse(mask, to_px(centre_h), axes_px, np.degrees(angle), 0, 360, 255, -1)
    for base, tip, width in fingers:
        cv2.line(mask, to_px(base), to_px(tip), 255, max(1, int(scale * width)))
    for base, tip, width in fingers[1:]:
        nail_at = tip - 0.45 * width * (tip - base) / np.linalg.norm(tip - base)
        cv2.circle(nails, to_px(nail_at), max(1, int(0.3 * scale * width)), 255, -1)
    for base, tip, width in fingers[1:5]:  # creases between neighbouring fingers
        direction = (tip - base) / np.linalg.norm(tip - base)
        normal = np.array([-direction[1], direction[0]]) * 0.5 * width
        for side in (normal, -normal):
            start, end = base + side + 0.05 * direction, tip + side - 0.3 * width * direction
            cv2.line(mask, to_px(start), to_px(end), 170, max(1, _SUPERSAMPLE // 2))
    alpha = cv2.resize(mask, (2 * half, 2 * half), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    nail = cv2.resize(nails, (2 * half, 2 * half), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return alpha, nail * (alpha > 0.9)


def draw_hand(canvas: np.ndarray, center_uv, size_px: float, angle: float,
              skin_rgb=None, rng: np.random.Generator | None = None) -> np.ndarray:
    """Draw a top-view hand into ``canvas`` in place and return its bounding box.

    Parameters
    ----------
    canvas : ndarray, shape (H, W, 3), uint8
        BGR, drawn into in place.
    center_uv : (float, float)
        Pixel (u, v) where the centre of the hand's bounding box lands.
    size_px : float
        Length of the hand, wrist to the tip of the middle finger, pixels, in [8, 2000].
    angle : float
        rad, direction the fingers point in the image, atan2(dv, du).
    skin_rgb : array_like, shape (3,), or None
        Skin colour RGB 0-255; None: a tone drawn from ``rng`` (or a medium tone).
    rng : numpy.random.Generator or None
        Finger pose, spread, curl, left/right; None gives an open right hand.

    Returns
    -------
    ndarray, shape (4,)
        (u0, v0, u1, v1) of the skin pixels, u1 and v1 exclusive, clipped to the canvas.

    Raises
    ------
    InputError
        If the canvas, the size or the skin colour is malformed.
    """
    canvas_ok = isinstance(canvas, np.ndarray) and canvas.dtype == np.uint8 and canvas.ndim == 3
    if not canvas_ok or canvas.shape[2] != 3:
        raise InputError(f"canvas must be a (H, W, 3) uint8 image, got "
                         f"{getattr(canvas, 'shape', None)} {getattr(canvas, 'dtype', type(canvas))}")
    if not np.isfinite(size_px) or not 8 <= size_px <= 2000:
        raise InputError(f"size_px must be between 8 and 2000 pixels, got {size_px!r}")
    if skin_rgb is None:
        skin_rgb = random_skin_rgb(rng) if rng is not None else SKIN_TONES_RGB[2]
    skin_rgb = np.asarray(skin_rgb, dtype=float)
    if skin_rgb.shape != (3,) or not np.all((skin_rgb >= 0) & (skin_rgb <= 255)):
        raise InputError(f"skin_rgb must be three values in 0..255, got {skin_rgb.tolist()!r}")

    alpha, nail = _render_patch(float(size_px), float(angle), rng)
    rows, cols = np.nonzero(alpha > 0.5)
    # shift the patch so that the centre of the hand's box lands on center_uv
    box_centre = np.array([cols.min() + cols.max() + 1, rows.min() + rows.max() + 1]) / 2.0
    u0 = int(round(center_uv[0] - box_centre[0]))
    v0 = int(round(center_uv[1] - box_centre[1]))
    H, W = canvas.shape[:2]
    P = alpha.shape[0]
    cu0, cv0, cu1, cv1 = max(0, u0), max(0, v0), min(W, u0 + P), min(H, v0 + P)
    if cu0 >= cu1 or cv0 >= cv1:
        raise InputError(f"hand at {tuple(center_uv)!r} of size {size_px} lies outside the "
                         f"{W}x{H} canvas")
    window = (slice(cv0 - v0, cv1 - v0), slice(cu0 - u0, cu1 - u0))
    a = alpha[window]
    # shading: brighter towards the middle of each part (distance to the edge), a light gradient
    inside = cv2.distanceTransform((alpha > 0.5).astype(np.uint8), cv2.DIST_L2, 3)[window]
    depth = np.sqrt(np.clip(inside / max(1.0, 0.05 * size_px), 0.0, 1.0))
    vv, uu = np.mgrid[0:a.shape[0], 0:a.shape[1]]
    light = 0.04 * ((uu - uu.mean()) - (vv - vv.mean())) / max(1.0, size_px)
    tone = (0.72 + 0.28 * depth + light)[:, :, None] * skin_rgb[::-1]
    n = nail[window][:, :, None]
    tone = tone * (1.0 - 0.12 * n) + 0.12 * n * 255.0
    if rng is not None:
        tone = tone * (1.0 + 0.03 * rng.standard_normal(tone.shape[:2]))[:, :, None]
    region = canvas[cv0:cv1, cu0:cu1].astype(np.float32)
    blurred = cv2.GaussianBlur(alpha, (0, 0), 0.04 * size_px + 1.0)
    offset = max(1, int(0.04 * size_px))  # the light comes from the upper left
    shadow = np.zeros_like(blurred)
    shadow[offset:, offset:] = blurred[:-offset, :-offset]
    shadow = shadow[window]
    region *= 1.0 - 0.35 * shadow[:, :, None]
    region = region * (1.0 - a[:, :, None]) + tone * a[:, :, None]
    canvas[cv0:cv1, cu0:cu1] = np.clip(region, 0, 255).astype(np.uint8)
    rows, cols = np.nonzero(a > 0.5)
    if rows.size == 0:
        raise InputError(f"hand at {tuple(center_uv)!r} of size {size_px} lies outside the canvas")
    return np.array([cu0 + cols.min(), cv0 + rows.min(), cu0 + cols.max() + 1, cv0 + rows.max() + 1],
                    dtype=float)


def render_hand_sample(rng: np.random.Generator, size: tuple[int, int] = (240, 320),
                       max_hands: int = 2, size_range: tuple[float, float] = (60.0, 160.0)
                       ) -> tuple[np.ndarray, np.ndarray]:
    """A training image for a hand detector: a random background with 0..max_hands hands.

    Parameters
    ----------
    rng : numpy.random.Generator
        Everything random comes from it.
    size : (int, int)
        (H, W) image size in pixels, at least 64 x 64.
    max_hands : int
        The most hands drawn.
    size_range : (float, float)
        (lo, hi) hand lengths in pixels (the simulated cell draws its 0.15 m hand at ~205 px in a
        960 px wide image).

    Returns
    -------
    image : ndarray, shape (H, W, 3), uint8
        BGR.
    boxes : ndarray, shape (K, 4)
        (u0, v0, u1, v1) of the K hands drawn.

    Raises
    ------
    InputError
        If ``size`` is below 64 x 64.
    """
    H, W = size
    if H < 64 or W < 64:
        raise InputError(f"size must be at least 64x64 pixels, got {size!r}")
    image = random_background((H, W), rng)
    image = np.clip(image * rng.uniform(0.7, 1.2), 0, 255).astype(np.uint8)
    boxes = []
    for _ in range(int(rng.integers(0, max_hands + 1))):
        hand_len = float(rng.uniform(size_range[0], min(size_range[1], 0.95 * max(H, W))))
        centre = (rng.uniform(0.3 * hand_len, W - 0.3 * hand_len),
                  rng.uniform(0.3 * hand_len, H - 0.3 * hand_len))
        boxes.append(draw_hand(image, centre, hand_len, float(rng.uniform(-np.pi, np.pi)), rng=rng))
    noise = rng.normal(0.0, rng.uniform(1.0, 4.0), image.shape)
    image = np.clip(image + noise, 0, 255).astype(np.uint8)
    return image, np.array(boxes, dtype=float).reshape(-1, 4)
