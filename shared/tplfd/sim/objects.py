"""The catalogue of rigid parts of the simulated cell: sizes, heights and top-view textures.

A part's frame sits at the centre of its top-view footprint, x along its length, y along its
width; its pose on the table is (x, y, theta) in the robot base frame. Every part has one fixed
look (its texture is drawn from its own seed), so it is the same rigid object in every scene.

Parts worth knowing for tests: ``battery_holder`` is locally symmetric (eight identical cells,
mirror-symmetric body; only the connector tab and the sticker tell its ends apart),
``cooling_plate`` and ``bolt`` carry few features (brushed metal), and ``hand`` is drawn by
:func:`tplfd.sim.hand.draw_hand` instead of a texture (an orientation-less frame).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable

import cv2
import numpy as np

from tplfd.errors import InputError
from tplfd.sim import looks, textures as tx

Texture = Callable[[tuple[int, int], np.random.Generator], np.ndarray]


@dataclasses.dataclass(frozen=True)
class Part:
    """A rigid part.

    length, width : footprint along the part's x and y, metres
    height : height of its top above the table, metres (shadows, grasp heights)
    shape : "rect", "disc" (a cylinder seen from above) or "hand"
    texture : function (h, w), rng -> (h, w, 3) uint8 BGR, its top-view look (or (h, w, 4) BGRA
        when its outline is not the footprint)
    seed : seed of the texture
    """

    length: float
    width: float
    height: float
    shape: str
    texture: Texture | None
    seed: int

    def __post_init__(self) -> None:
        if min(self.length, self.width) <= 0 or self.height < 0:
            raise InputError(f"part sizes must be positive, got {self.length} x {self.width} x "
                             f"{self.height}")
        if self.shape not in ("rect", "disc", "hand"):
            raise InputError(f"part shape must be rect, disc or hand, got {self.shape!r}")

    @property
    def radius(self) -> float:
        """Radius of the circle around the footprint, metres."""
        if self.shape == "disc":
            return 0.5 * self.length
        return 0.5 * float(np.hypot(self.length, self.width))

    def corners(self, pose: np.ndarray) -> np.ndarray:
        """Footprint corners on the table for pose (3,) x, y, theta -> array, shape (4, 2)."""
        x, y, theta = pose
        local = 0.5 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [self.length, self.width]
        c, s = np.cos(theta), np.sin(theta)
        return local @ np.array([[c, s], [-s, c]]) + [x, y]


def _frame(texture: np.ndarray, colour: tuple[int, int, int], thickness: int) -> np.ndarray:
    """Draw a border of ``colour`` around ``texture`` in place and return it."""
    h, w = texture.shape[:2]
    cv2.rectangle(texture, (0, 0), (w - 1, h - 1), colour, thickness)
    return texture


def book_cover(shape, rng):
    """A hardcover book: a photograph on the cover, a title band, a dark spine along its -y edge."""
    h, w = shape
    cover = tx.photo("astronaut", shape, rng)
    band = (int(0.08 * h), int(0.28 * h))
    cover[band[0]:band[1], int(0.1 * w):int(0.9 * w)] = (40, 40, 150)
    tx.draw_text(cover, "ROBOT LEARNING", (int(0.13 * w), int(band[1] - 0.05 * h)), 0.1 * h,
                 (230, 230, 230), 2)
    spine = int(0.12 * h)
    cover[h - spine:] = (60, 30, 30)
    tx.draw_text(cover, "VOL. 3  TP-LFD  PRESS", (int(0.05 * w), h - spine // 3), 0.45 * spine,
                 (200, 220, 230))
    return _frame(cover, (30, 20, 20), 2)


def printed_photo(name: str, border_bgr: tuple[int, int, int]) -> Texture:
    """A texture: photograph ``name`` with a label strip and a coloured border (cubes, packages)."""

    def texture(shape, rng):
        h, w = shape
        face = tx.photo(name, shape, rng)
        strip = tx.printed_label((max(8, h // 4), w), rng)
        face[h - strip.shape[0]:] = strip
        return _frame(face, border_bgr, max(2, h // 20))

    return texture


def labelled_box(colour_bgr: tuple[int, int, int] | None) -> Texture:
    """An open box seen from above: a rim, the inside floor, a printed label on the floor."""

    def texture(shape, rng):
        h, w = shape
        if colour_bgr is None:
            box = tx.cardboard(shape, rng)
        else:
            box = np.empty((h, w, 3), np.uint8)
            box[:] = colour_bgr
            box = np.clip(box * (1 + 0.05 * tx.smooth_noise(shape, rng, 20.0))[:, :, None], 0, 255)
            box = box.astype(np.uint8)
        rim = max(3, min(h, w) // 12)
        floor = (box[rim:h - rim, rim:w - rim] * 0.72).astype(np.uint8)
        box[rim:h - rim, rim:w - rim] = floor
        lh, lw = (h - 2 * rim) // 2, (w - 2 * rim) // 2
        label = tx.printed_label((lh, lw), rng)
        box[rim + lh // 3:rim + lh // 3 + lh, rim + lw // 4:rim + lw // 4 + lw] = label
        for u in range(rim, w - rim, max(6, w // 10)):  # printed marks along the rim
            cv2.line(box, (u, 1), (u + rim // 2, rim - 2), (30, 30, 30), 1)
        return box

    return texture


def circuit_board(substrate_bgr: tuple[int, int, int]) -> Texture:
    """A printed circuit board with mounting holes."""

    def texture(shape, rng):
        h, w = shape
        board = tx.pcb(shape, rng, substrate_bgr)
        for u, v in [(0.06, 0.08), (0.94, 0.08), (0.06, 0.92), (0.94, 0.92)]:
            cv2.circle(board, (int(u * w), int(v * h)), max(2, h // 25), (200, 200, 200), -1)
            cv2.circle(board, (int(u * w), int(v * h)), max(1, h // 50), (20, 20, 20), -1)
        return board

    return texture


HOLDER_SIZE = (0.16, 0.09)
HOLDER_CELL_PITCH = HOLDER_SIZE[0] / 4.4
LID_CONTACT = (0.05, 0.02)  # the contact point of the holder lid, in the lid's frame, metres


def holder_cell(i: int, j: int) -> tuple[float, float]:
    """Centre of cell (i in 0..3 along x, j in 0..1 along y) of the battery holder, its frame, m."""
    return (i - 1.5) * HOLDER_CELL_PITCH, (j - 0.5) * HOLDER_CELL_PITCH


def _texture_px(xy: tuple[float, float], shape: tuple[int, int], size: tuple[float, float]):
    """Texture pixel (u, v) of local point xy of a part of ``size`` (length, width) drawn at ``shape``.

    Texture columns run along the part's +x, rows along its -y (so that the camera, whose image
    axes are a rotation of the table's seen from above, shows the texture unmirrored).
    """
    h, w = shape
    return (int(round((0.5 + xy[0] / size[0]) * (w - 1))), int(round((0.5 - xy[1] / size[1]) * (h - 1))))


def battery_holder(shape, rng):
    """Dark plastic holder: 4x2 identical cells (locally symmetric), a tab and a sticker at +x."""
    h, w = shape
    holder = np.full((h, w, 3), 55, np.uint8)
    holder = np.clip(holder * (1 + 0.06 * tx.smooth_noise(shape, rng, 6.0))[:, :, None], 0, 255)
    holder = holder.astype(np.uint8)
    cell = w / 4.4
    for i in range(4):
        for j in range(2):
            centre = _texture_px(holder_cell(i, j), shape, HOLDER_SIZE)
            cv2.circle(holder, centre, int(0.42 * cell), (25, 25, 25), -1, cv2.LINE_AA)
            cv2.circle(holder, centre, int(0.42 * cell), (150, 150, 150), 2, cv2.LINE_AA)
            cv2.circle(holder, centre, int(0.12 * cell), (170, 190, 200), -1, cv2.LINE_AA)
            cv2.line(holder, (centre[0] - int(0.25 * cell), centre[1] - int(0.25 * cell)),
                     (centre[0] - int(0.1 * cell), centre[1] - int(0.25 * cell)), (200, 200, 200), 2)
    tab = (int(0.93 * w), int(0.35 * h), w - 1, int(0.65 * h))  # connector tab: breaks the symmetry
    cv2.rectangle(holder, tab[:2], tab[2:], (40, 130, 230), -1)
    tx.draw_text(holder, "+", (tab[0] + 1, int(0.56 * h)), 0.12 * h, (20, 20, 20), 2)
    sticker = tx.printed_label((int(0.2 * h), int(0.22 * w)), rng, (200, 240, 250))
    holder[2:2 + sticker.shape[0], int(0.7 * w):int(0.7 * w) + sticker.shape[1]] = sticker
    return _frame(holder, (90, 90, 90), 2)


def holder_lid(shape, rng):
    """The holder's lid: a warning label, vent slots, metal contact tabs (one at LID_CONTACT)."""
    h, w = shape
    lid = np.full((h, w, 3), 70, np.uint8)
    label = tx.printed_label((int(0.45 * h), int(0.45 * w)), rng, (60, 200, 240))
    lid[int(0.1 * h):int(0.1 * h) + label.shape[0], int(0.08 * w):int(0.08 * w) + label.shape[1]] = label
    for v in range(int(0.65 * h), int(0.9 * h), max(4, h // 16)):  # vent slots
        cv2.line(lid, (int(0.1 * w), v), (int(0.5 * w), v), (25, 25, 25), max(1, h // 40))
    for contact in [LID_CONTACT, (LID_CONTACT[0], -LID_CONTACT[1])]:
        centre = _texture_px(contact, shape, HOLDER_SIZE)
        half = (h // 10, h // 14)
        cv2.rectangle(lid, (centre[0] - half[0], centre[1] - half[1]),
                      (centre[0] + half[0], centre[1] + half[1]), (180, 190, 200), -1)
        cv2.circle(lid, centre, max(2, h // 30), (90, 90, 100), -1)
    tx.draw_text(lid, "HV 48V", (int(0.6 * w), int(0.55 * h)), 0.12 * h, (240, 240, 240), 2)
    return _frame(lid, (110, 110, 110), 2)


def bolt(shape, rng):
    """A steel bolt seen from the side: hex head at -x, threaded shaft."""
    h, w = shape
    part = np.zeros((h, w, 3), np.uint8)
    head = int(0.22 * w)
    part[:, :head] = tx.brushed_metal((h, head), rng)
    cv2.line(part, (head // 3, 0), (head // 3, h - 1), (110, 110, 110), 1)
    cv2.line(part, (2 * head // 3, 0), (2 * head // 3, h - 1), (110, 110, 110), 1)
    shaft = tx.brushed_metal((int(0.7 * h), w - head), rng)
    top = (h - shaft.shape[0]) // 2
    part[top:top + shaft.shape[0], head:] = shaft
    rows = np.arange(shaft.shape[0]) / max(1, shaft.shape[0] - 1)
    part[top:top + shaft.shape[0], head:] = (shaft * (0.65 + 0.5 * np.sin(np.pi * rows))[:, None, None]
                                            ).clip(0, 255).astype(np.uint8)  # a cylinder's shading
    for u in range(head + 2, w, max(3, h // 5)):
        cv2.line(part, (u, top), (u + 2, top + shaft.shape[0] - 1), (80, 80, 85), 1)
    patch = part[top:top + shaft.shape[0] - 1, int(0.7 * w):int(0.85 * w)]  # blue thread lock
    patch[:] = (patch * [1.0, 0.5, 0.3]).astype(np.uint8)
    tx.draw_text(part, "8.8", (2, int(0.7 * h)), 0.35 * h, (60, 60, 60), 1)  # the head's stamp
    alpha = np.full((h, w), 255, np.uint8)
    alpha[:top, head:] = 0  # the shaft is narrower than the head
    alpha[top + shaft.shape[0]:, head:] = 0
    return np.dstack([part, alpha])


def battery_top(shape, rng):
    """An upright cell seen from above: a printed ring with text, the + terminal."""
    h, w = shape
    top = np.full((h, w, 3), (40, 110, 200), np.uint8)
    centre = (w // 2, h // 2)
    cv2.circle(top, centre, int(0.42 * w), (30, 30, 30), 2, cv2.LINE_AA)
    tx.draw_text(top, "Li+ 3.6V", (int(0.12 * w), int(0.35 * h)), 0.13 * h, (240, 240, 240), 1)
    cv2.rectangle(top, (int(0.2 * w), int(0.62 * h)), (int(0.45 * w), int(0.75 * h)),
                  (240, 240, 240), -1)
    cv2.circle(top, centre, int(0.16 * w), (200, 200, 210), -1, cv2.LINE_AA)
    cv2.circle(top, (int(0.7 * w), int(0.65 * h)), int(0.05 * w), (20, 20, 20), -1)
    return top


def cooling_plate(shape, rng):
    """Brushed aluminium with four screws and a small type plate: few features."""
    h, w = shape
    plate = tx.brushed_metal(shape, rng)
    for u, v in [(0.05, 0.07), (0.95, 0.07), (0.05, 0.93), (0.95, 0.93)]:
        centre = (int(u * w), int(v * h))
        cv2.circle(plate, centre, max(3, h // 28), (90, 90, 95), -1, cv2.LINE_AA)
        slot = h // 40
        cv2.line(plate, (centre[0] - slot, centre[1]), (centre[0] + slot, centre[1]), (40, 40, 40), 2)
    tx.draw_text(plate, "CP-260", (int(0.4 * w), int(0.9 * h)), 0.05 * h, (70, 70, 70), 1)
    return _frame(plate, (120, 120, 125), 2)


def sticky_note(shape, rng):
    """A yellow note with handwriting-like strokes."""
    note = np.empty((*shape, 3), np.uint8)
    note[:] = (120, 235, 250)
    h, w = shape
    for v in range(h // 5, h - h // 8, max(6, h // 6)):
        points = np.stack([np.linspace(0.1 * w, 0.9 * w, 12), v + rng.normal(0, 0.03 * h, 12)], 1)
        cv2.polylines(note, [points.astype(np.int32)], False, (120, 60, 20), 1, cv2.LINE_AA)
    return note


def pen(shape, rng):
    """A pen: a coloured barrel with a clip and a cap."""
    h, w = shape
    body = np.empty((h, w, 3), np.uint8)
    body[:] = tuple(int(c) for c in rng.integers(30, 200, 3))
    body[:, int(0.75 * w):] = (30, 30, 30)
    body[: max(1, h // 3), int(0.75 * w):int(0.95 * w)] = (200, 200, 200)
    return body


#: The catalogue: name -> Part. Sizes are metres (length x width, height).
PARTS: dict[str, Part] = {
    "book": Part(0.20, 0.14, 0.03, "rect", book_cover, 11),
    "cube": Part(0.045, 0.045, 0.045, "rect", printed_photo("chelsea", (40, 40, 200)), 12),
    "box": Part(0.15, 0.10, 0.08, "rect", labelled_box(None), 13),
    "board_large": Part(0.10, 0.07, 0.002, "rect", circuit_board((60, 110, 30)), 14),
    "board_small": Part(0.06, 0.04, 0.002, "rect", circuit_board((90, 60, 20)), 15),
    "green_box": Part(0.14, 0.10, 0.06, "rect", labelled_box((60, 160, 50)), 16),
    "red_box": Part(0.14, 0.10, 0.06, "rect", labelled_box((50, 50, 180)), 17),
    "package": Part(0.08, 0.06, 0.05, "rect", printed_photo("coffee", (20, 120, 20)), 18),
    "hand": Part(0.15, 0.10, 0.10, "hand", None, 19),
    "battery_holder": Part(*HOLDER_SIZE, 0.03, "rect", battery_holder, 20),
    "cooling_plate": Part(0.26, 0.18, 0.01, "rect", cooling_plate, 21),
    "battery": Part(0.033, 0.033, 0.06, "disc", battery_top, 22),
    "holder_lid": Part(*HOLDER_SIZE, 0.035, "rect", holder_lid, 23),
    "bolt": Part(0.06, 0.015, 0.015, "rect", bolt, 24),
    "storage_box": Part(0.16, 0.12, 0.06, "rect", labelled_box((150, 90, 40)), 25),
    # clutter: not part of any task, moved at random between scenes
    "note": Part(0.076, 0.076, 0.001, "rect", sticky_note, 31),
    "card": Part(0.085, 0.054, 0.001, "rect", printed_photo("rocket", (230, 230, 230)), 32),
    "coin": Part(0.025, 0.025, 0.002, "disc", lambda shape, rng: tx.photo("coins", shape, rng), 33),
    "pen": Part(0.14, 0.012, 0.012, "rect", pen, 34),
    "tape": Part(0.09, 0.09, 0.03, "disc", lambda shape, rng: tx.photo("text", shape, rng), 35),
}


def part(name: str) -> Part:
    """The catalogue entry ``name``; unknown names are an InputError listing the known ones."""
    if name not in PARTS:
        raise InputError(f"unknown part {name!r}; known parts: {', '.join(sorted(PARTS))}")
    return PARTS[name]


@functools.lru_cache(maxsize=64)
def part_texture(name: str, metres_per_pixel: float, look: str = "textured") -> tuple[np.ndarray, np.ndarray]:
    """The look of part ``name`` at the camera's resolution.

    look : "textured", "plain" or "mixed" (:mod:`tplfd.sim.looks`); a plain part keeps its outline
    returns : texture (h, w, 3) uint8 BGR, alpha (h, w) float32 in [0, 1]; columns along the
        part's +x, rows along its -y (read-only, cached)
    """
    spec = part(name)
    if spec.texture is None:
        raise InputError(f"part {name!r} has no texture (it is drawn by its own renderer)")
    w = max(4, int(round(spec.length / metres_per_pixel)))
    h = max(4, int(round(spec.width / metres_per_pixel)))
    drawn = spec.texture((h, w), np.random.default_rng(spec.seed))
    texture = np.ascontiguousarray(drawn[:, :, :3])
    if looks.is_plain(name, spec.seed, look):
        texture = looks.plain_texture(name, (h, w), np.random.default_rng(spec.seed))
    if drawn.shape[2] == 4:  # the texture carries its own outline
        alpha = drawn[:, :, 3].astype(np.float32) / 255
    elif spec.shape == "disc":
        mask = np.zeros((h, w), np.uint8)
        cv2.ellipse(mask, (((w - 1) / 2, (h - 1) / 2), (w, h), 0.0), 255, -1, cv2.LINE_AA)
        alpha = mask.astype(np.float32) / 255
    else:
        alpha = np.ones((h, w), np.float32)
    texture.setflags(write=False)
    alpha.setflags(write=False)
    return texture, alpha
