"""What stands on the table: the table's look learnt from the demonstrations, and regions that differ.

Parts move between demonstrations and the table does not, so the table's look is the per-pixel
median of the demonstration images, taken again over the images in which each pixel was not
covered (:func:`learn_table`). A new image is first brought to the table's light (a smooth gain
per colour channel, a quadratic over the image fitted robustly on the pixels that agree with the
table: scene brightness, colour temperature, the lamp's gradient, :func:`light_gain`), then a pixel
stands on the table when its colour differs from the table's (chromaticity) or it is brighter than
the table, or darker than any shadow (:func:`foreground`): a shadow darkens every channel alike.

Images are ``(H, W, 3)`` uint8 BGR; the table look is float32 of the same shape.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.vision.faces import split_faces

SHADOW_DEPTH = 0.72        # log-darkening (all channels alike) beyond which a pixel is no shadow
BRIGHTER = 0.14            # log-brightening beyond which a pixel is not the table
CHROMA = 0.13              # spread of the channels' log-ratios beyond which the colour differs


@dataclasses.dataclass(frozen=True)
class Region:
    """One connected region that stands on the table, in full-resolution pixels.

    mask : array, shape (h, w), bool    the region inside its box
    box : (u0, v0)                       the box's top-left pixel
    colour : array, shape (3,)           median BGR at the table's light
    colour_spread : float                median absolute deviation of its grey level (0 for a matte part)
    touches_border : bool                the region reaches the image border (maybe cut off)
    """

    mask: np.ndarray
    box: tuple[int, int]
    colour: np.ndarray
    colour_spread: float
    touches_border: bool

    def pixels(self) -> np.ndarray:
        """Pixel centres (u, v) of the region, shape (N, 2), float."""
        v, u = np.nonzero(self.mask)
        return np.column_stack([u + self.box[0], v + self.box[1]]).astype(float)


def _check_images(images) -> list[np.ndarray]:
    images = [np.asarray(im) for im in images]
    if not images:
        raise InputError("the table's look needs at least one image")
    shape = images[0].shape
    for k, im in enumerate(images):
        if im.ndim != 3 or im.shape[2] != 3 or im.dtype != np.uint8 or im.shape != shape:
            raise InputError(f"image {k}: expected (H, W, 3) uint8 like image 0 {shape}, got {im.shape} {im.dtype}")
    return images


def learn_table(images, window: int = 9, agree: float = 0.4) -> np.ndarray:
    """The table's look from demonstration images of one cell: (H, W, 3) float32.

    The table is the same texture at the same place in every image, a part moves: at each pixel the
    images that show the table are those whose fine texture (grey level minus its blur) correlates
    with another image's there (local normalised correlation over ``window`` pixels above
    ``agree``). The look is the brightest of them (a shadow darkens the table and keeps its
    texture), each image brought to the median's light first; where fewer than two agree, it is filled in from
    the table around (inpainting). The per-pixel median alone fails where a part covers the pixel in
    most images.
    """
    images = _check_images(images)
    stack = np.stack(images).astype(np.float32)                                  # (M, H, W, 3)
    table = np.median(stack, axis=0)
    stack /= np.stack([light_gain(im, table) for im in images])                  # each at the median's light
    fine = [_fine_texture(im) for im in images]
    shows = np.zeros(stack.shape[:3], dtype=bool)
    for i in range(len(images)):
        for j in range(i + 1, len(images)):
            same = _local_correlation(fine[i], fine[j], window) > agree
            shows[i] |= same
            shows[j] |= same
    partial = shows.any(axis=0) & ~shows.all(axis=0)
    if partial.any():
        values = np.where(shows[:, partial][..., None], stack[:, partial], -1.0)
        brightest = np.argmax(values.sum(axis=2), axis=0)                        # shadows only darken
        table[partial] = values[brightest, np.arange(len(brightest))]
    unseen = ~shows.any(axis=0)
    if 0 < unseen.sum() < unseen.size // 2:     # covered in all but one image: filled in from around
        grown = cv2.dilate(unseen.astype(np.uint8), np.ones((5, 5), np.uint8))
        table = cv2.inpaint(np.clip(table, 0, 255).astype(np.uint8), grown, 5, cv2.INPAINT_TELEA)
    return table.astype(np.float32)


def _fine_texture(image: np.ndarray) -> np.ndarray:
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    return grey - cv2.GaussianBlur(grey, (0, 0), 2.0)


def _local_correlation(a: np.ndarray, b: np.ndarray, window: int) -> np.ndarray:
    """Normalised correlation of two zero-mean images over a box ``window``, (H, W)."""
    box = (window, window)
    ab = cv2.blur(a * b, box)
    aa = cv2.blur(a * a, box)
    bb = cv2.blur(b * b, box)
    return ab / np.sqrt(aa * bb + 1e-3)


@dataclasses.dataclass(frozen=True)
class Light:
    """The light of an image relative to the table's look: a quadratic log-gain per colour channel.

    coef : array, shape (6, 3)   on the basis 1, u, v, u^2, uv, v^2 of u, v normalised to [-0.5, 0.5]
    size : (H, W) of the image it was fitted on;  scale : its pixels per pixel of that image
    """

    coef: np.ndarray
    size: tuple[int, int]
    scale: float = 1.0

    def gain(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Gain (..., 3) at pixels (u, v) of an image ``scale`` times finer than the fitted one."""
        H, W = self.size
        uc = (np.asarray(u, np.float32) - 0.5 * (self.scale - 1)) / self.scale
        vc = (np.asarray(v, np.float32) - 0.5 * (self.scale - 1)) / self.scale
        basis = _quadratic(uc.ravel() / W - 0.5, vc.ravel() / H - 0.5)
        return np.exp(basis @ self.coef).reshape(*np.shape(u), 3).astype(np.float32)

    def at_scale(self, scale: float) -> "Light":
        return dataclasses.replace(self, scale=scale)


def fit_light(image: np.ndarray, table: np.ndarray, step: int = 4) -> Light:
    """The :class:`Light` that brings ``image`` to the table's light (image / gain ~ table on the table).

    Fitted on a grid every ``step`` pixels, three times on the pixels within 2.5 robust deviations
    (parts and shadows drop out).
    """
    H, W = image.shape[:2]
    vv, uu = np.mgrid[step // 2:H:step, step // 2:W:step]
    ratio = (np.log1p(image[vv, uu].astype(np.float32)) - np.log1p(table[vv, uu])).reshape(-1, 3)
    basis = _quadratic(uu.ravel() / W - 0.5, vv.ravel() / H - 0.5)
    keep = np.ones(len(ratio), dtype=bool)
    for _ in range(3):
        b = basis[keep]
        coef = np.linalg.solve(b.T @ b + 1e-6 * np.eye(6), b.T @ ratio[keep])
        residual = np.abs(ratio - basis @ coef).max(axis=1)
        keep = residual <= 2.5 * 1.4826 * np.median(residual[keep]) + 0.02
    return Light(coef, (H, W))


def light_gain(image: np.ndarray, table: np.ndarray, step: int = 4) -> np.ndarray:
    """Gain (H, W, 3) of :func:`fit_light` at every pixel of ``image``."""
    H, W = image.shape[:2]
    v, u = np.mgrid[0:H, 0:W]
    return fit_light(image, table, step).gain(u, v)


class LitImage:
    """An image seen at the table's light, computed window by window.

    image : (H, W, 3) uint8;  light : its :class:`Light` at the image's scale
    """

    def __init__(self, image: np.ndarray, light: Light) -> None:
        self.image, self.light = image, light
        self.shape = image.shape

    def window(self, u0: int, v0: int, u1: int, v1: int) -> np.ndarray:
        """image / gain in the box [u0, u1) x [v0, v1), (v1 - v0, u1 - u0, 3) float32."""
        v, u = np.mgrid[v0:v1, u0:u1]
        return self.image[v0:v1, u0:u1].astype(np.float32) / self.light.gain(u, v)


def _quadratic(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v]).astype(np.float32)


def foreground(image: np.ndarray, table: np.ndarray, gain: np.ndarray | None = None) -> np.ndarray:
    """Which pixels stand on the table, (H, W) bool (shadows and the table are False)."""
    if image.shape != table.shape:
        raise InputError(f"image {image.shape} and table look {table.shape} differ in size")
    gain = light_gain(image, table) if gain is None else gain
    ratio = np.log1p(image.astype(np.float32) / gain) - np.log1p(table)
    spread = ratio.max(axis=2) - ratio.min(axis=2)
    mean = ratio.mean(axis=2)
    fg = (spread > CHROMA) | (mean > BRIGHTER) | (mean < -SHADOW_DEPTH)
    fg = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    return _fill_holes(fg.astype(bool))


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    """The mask with every hole (background not connected to the border) filled."""
    padded = np.pad(~mask, 1, constant_values=True).astype(np.uint8)
    _, labels = cv2.connectedComponents(padded, connectivity=4)
    outside = labels == labels[0, 0]
    return ~outside[1:-1, 1:-1]


def regions(image: np.ndarray, table: np.ndarray, min_area_px: int = 200,
            gain: np.ndarray | None = None, down: Callable[[np.ndarray], np.ndarray] | None = None) -> list[Region]:
    """The regions standing on the table, largest first (those under ``min_area_px`` dropped), each
    split into the faces of the parts in it, side walls dropped (:func:`tplfd.vision.faces.split_faces`;
    ``down``: (2,) pixel -> (2,) the displacement of a point seen there 5 cm above the table to its foot, None
    for a camera that sees no side walls)."""
    gain = light_gain(image, table) if gain is None else gain
    fg = foreground(image, table, gain)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(fg.astype(np.uint8), connectivity=8)
    H, W = fg.shape
    lit = image.astype(np.float32) / gain
    found = []
    for k in range(1, count):
        u0, v0, w, h, area = stats[k]
        if area < min_area_px:
            continue
        box = lit[v0:v0 + h, u0:u0 + w]
        local = None if down is None else (lambda uv, origin=np.array([u0, v0]): down(uv + origin))
        for mask in split_faces(box, labels[v0:v0 + h, u0:u0 + w] == k, max(min_area_px // 2, 4), local):
            if mask.sum() < min_area_px:
                continue
            rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
            r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            mask = mask[r0:r1, c0:c1]
            inner = cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
            pixels = box[r0:r1, c0:c1][inner if inner.sum() >= 20 else mask]
            grey = pixels.mean(axis=1)
            spread = float(np.median(np.abs(grey - np.median(grey))))
            x0, y0 = u0 + c0, v0 + r0
            border = x0 == 0 or y0 == 0 or x0 + mask.shape[1] == W or y0 + mask.shape[0] == H
            found.append(Region(mask, (int(x0), int(y0)), np.median(pixels, axis=0), spread, bool(border)))
    return sorted(found, key=lambda r: -int(r.mask.sum()))
