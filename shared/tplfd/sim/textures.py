"""Textures for the simulated cell: crops of real photographs and procedural surfaces.

Every function returns a BGR ``uint8`` image of shape ``(h, w, 3)`` and draws its randomness from
the ``numpy.random.Generator`` it is given, so a texture is reproducible from its seed. The
photographs are the ones scikit-image bundles (no download at run time).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from tplfd.errors import InputError

#: scikit-image's bundled photographs used as textures (all load offline).
PHOTOS = ("astronaut", "coffee", "chelsea", "rocket", "camera", "brick", "grass", "gravel", "text",
          "coins", "moon", "page", "immunohistochemistry", "hubble_deep_field", "clock")


@functools.lru_cache(maxsize=None)
def _photo(name: str) -> np.ndarray:
    """The photograph ``name`` of skimage.data as BGR uint8, shape (H, W, 3); read-only."""
    if name not in PHOTOS:
        raise InputError(f"unknown photograph {name!r}; choose one of {', '.join(PHOTOS)}")
    import skimage.data  # imported here: only the renderer needs it

    image = np.asarray(getattr(skimage.data, name)())
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    image = np.ascontiguousarray(image[:, :, 2::-1])
    image.setflags(write=False)
    return image


def photo(name: str, shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """A random crop of photograph ``name`` resized to ``shape`` (h, w) -> (h, w, 3) uint8."""
    h, w = shape
    src = _photo(name)
    H, W = src.shape[:2]
    aspect = w / h
    ch = int(min(H, W / aspect) * rng.uniform(0.6, 1.0))
    cw = int(ch * aspect)
    v0 = int(rng.integers(0, H - ch + 1))
    u0 = int(rng.integers(0, W - cw + 1))
    return cv2.resize(src[v0:v0 + ch, u0:u0 + cw], (w, h), interpolation=cv2.INTER_AREA)


def smooth_noise(shape: tuple[int, int], rng: np.random.Generator, scale_px: float) -> np.ndarray:
    """Band-limited noise in [-1, 1], shape (h, w), with features about ``scale_px`` pixels wide."""
    h, w = shape
    gh, gw = max(2, int(h / scale_px) + 2), max(2, int(w / scale_px) + 2)
    coarse = rng.standard_normal((gh, gw)).astype(np.float32)
    field = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
    return field / max(1e-6, float(np.abs(field).max()))


def wood(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """A light wooden table top with grain along u, shape (h, w, 3)."""
    h, w = shape
    v = np.arange(h, dtype=np.float32)[:, None]
    warp = 25.0 * smooth_noise(shape, rng, 180.0)
    grain = np.sin((v + warp) * (2 * np.pi / rng.uniform(9.0, 14.0)))
    fine = smooth_noise(shape, rng, 3.0)
    blotch = smooth_noise(shape, rng, 60.0)
    value = 0.08 * grain + 0.05 * fine + 0.06 * blotch
    base = np.array([120, 165, 200], dtype=np.float32)  # BGR of light oak
    return np.clip(base * (1.0 + value[:, :, None]), 0, 255).astype(np.uint8)


def brushed_metal(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Brushed aluminium: streaks along u, almost no corners (a part with few features)."""
    h, w = shape
    streaks = cv2.blur(rng.standard_normal((h, w)).astype(np.float32), (max(3, w // 4), 1))
    value = 175.0 + 40.0 * streaks + 10.0 * smooth_noise(shape, rng, 80.0)
    return np.clip(np.repeat(value[:, :, None], 3, axis=2) * [1.0, 0.99, 0.97], 0, 255).astype(np.uint8)


def cardboard(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Brown corrugated cardboard, shape (h, w, 3)."""
    base = np.array([95, 140, 180], dtype=np.float32)
    value = 0.05 * smooth_noise(shape, rng, 4.0) + 0.06 * smooth_noise(shape, rng, 50.0)
    return np.clip(base * (1.0 + value[:, :, None]), 0, 255).astype(np.uint8)


def draw_text(canvas: np.ndarray, text: str, org: tuple[int, int], height_px: float,
          color: tuple[int, int, int], thickness: int = 1) -> None:
    """Draw ``text`` with its baseline at ``org`` and a cap height of about ``height_px``."""
    scale = max(0.2, height_px / 22.0)
    cv2.putText(canvas, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color,
                max(1, int(round(thickness * scale))), cv2.LINE_AA)


_WORDS = ("TPLFD", "LOT 42", "ISO 9001", "FRAGILE", "R-7", "QC PASS", "V2.1", "UR5", "CELL 3",
          "MADE IN EU", "HANDLE", "X-12", "ROHS", "9V", "NO 18", "THIS SIDE UP", "B-04")


def _random_word(rng: np.random.Generator) -> str:
    return _WORDS[int(rng.integers(len(_WORDS)))]


def barcode(canvas: np.ndarray, box: tuple[int, int, int, int], rng: np.random.Generator) -> None:
    """Draw a barcode into ``canvas`` inside ``box`` (u0, v0, u1, v1), in place."""
    u0, v0, u1, v1 = box
    u = u0
    while u < u1:
        width = int(rng.integers(1, 4))
        if rng.random() < 0.55:
            canvas[v0:v1, u:min(u1, u + width)] = 20
        u += width


def printed_label(shape: tuple[int, int], rng: np.random.Generator,
                  paper_bgr: tuple[int, int, int] = (235, 238, 240)) -> np.ndarray:
    """A printed label: text lines, a barcode, a logo block; rich in corners. (h, w, 3)."""
    h, w = shape
    label = np.empty((h, w, 3), np.uint8)
    label[:] = paper_bgr
    line = max(6, h // 7)
    for row in range(1, 6):
        draw_text(label, _random_word(rng), (int(0.06 * w), row * line), 0.55 * line, (30, 30, 30))
    barcode(label, (int(0.55 * w), int(0.65 * h), int(0.95 * w), int(0.92 * h)), rng)
    color = tuple(int(c) for c in rng.integers(0, 200, 3))
    cv2.rectangle(label, (int(0.7 * w), int(0.08 * h)), (int(0.92 * w), int(0.4 * h)), color, -1)
    cv2.circle(label, (int(0.81 * w), int(0.24 * h)), max(2, int(0.08 * min(h, w))), (240, 240, 240), -1)
    return label


def pcb(shape: tuple[int, int], rng: np.random.Generator,
        substrate_bgr: tuple[int, int, int] = (60, 110, 30)) -> np.ndarray:
    """A circuit board: traces, pads, vias, chips with markings, silkscreen. (h, w, 3)."""
    h, w = shape
    board = np.empty((h, w, 3), np.uint8)
    board[:] = substrate_bgr
    copper, gold, chip = (70, 160, 60), (60, 170, 210), (25, 25, 25)
    unit = max(2, min(h, w) // 40)
    for _ in range(int(h * w / (18 * unit) ** 2) + 8):  # Manhattan traces
        p = np.array([rng.integers(0, w), rng.integers(0, h)])
        for _ in range(3):
            step = rng.integers(-8 * unit, 8 * unit, 2) * (np.arange(2) == rng.integers(2))
            q = np.clip(p + step, 0, [w - 1, h - 1])
            cv2.line(board, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), copper, max(1, unit // 2))
            p = q
        cv2.circle(board, tuple(int(c) for c in p), unit, gold, -1)
    for _ in range(int(rng.integers(2, 5))):  # chips with pins and a marking
        cw, chh = int(rng.integers(6, 14)) * unit, int(rng.integers(4, 9)) * unit
        u0, v0 = int(rng.integers(0, max(1, w - cw))), int(rng.integers(0, max(1, h - chh)))
        for k in range(u0 + unit, u0 + cw - unit, 2 * unit):
            cv2.rectangle(board, (k, v0 - unit), (k + unit // 2 + 1, v0 + chh + unit), gold, -1)
        cv2.rectangle(board, (u0, v0), (u0 + cw, v0 + chh), chip, -1)
        cv2.circle(board, (u0 + unit, v0 + unit), max(1, unit // 2), (90, 90, 90), -1)
        draw_text(board, _random_word(rng), (u0 + unit, v0 + chh - unit), min(chh * 0.4, cw * 0.12),
              (200, 200, 200))
    for _ in range(int(rng.integers(3, 7))):  # silkscreen references
        org = (int(rng.integers(0, w - 4 * unit)), int(rng.integers(2 * unit, h)))
        draw_text(board, f"{'RCUJ'[int(rng.integers(4))]}{int(rng.integers(1, 99))}", org, 2.5 * unit,
              (235, 235, 235))
    return board


def table_texture(shape: tuple[int, int], seed: int = 7) -> np.ndarray:
    """The cell's table top: wood with a few fixed marks (the same for every scene of a seed)."""
    rng = np.random.default_rng(seed)
    table = wood(shape, rng)
    h, w = shape
    for _ in range(6):  # stains and pen marks: static features of the table
        centre = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        axes = (int(rng.integers(8, 30)), int(rng.integers(4, 15)))
        cv2.ellipse(table, centre, axes, float(rng.uniform(0, 180)), 0, 360,
                    tuple(int(c) for c in rng.integers(60, 120, 3)), 1, cv2.LINE_AA)
    return table


def random_background(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """A random cluttered background: wood, cardboard, metal, a photograph or a board. (h, w, 3)."""
    kind = int(rng.integers(5))
    if kind == 0:
        return wood(shape, rng)
    if kind == 1:
        return cardboard(shape, rng)
    if kind == 2:
        return brushed_metal(shape, rng)
    if kind == 3:
        return photo(PHOTOS[int(rng.integers(len(PHOTOS)))], shape, rng)
    return pcb(shape, rng)
