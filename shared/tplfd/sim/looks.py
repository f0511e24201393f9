"""Looks of the simulated cell: how the parts and the table appear, and the light between scenes.

A part has a *textured* look (its labels, photographs or printed circuit, :mod:`tplfd.sim.objects`)
or a *plain* one: one matte colour with a light gradient across it, as industrial parts often are
(a grey board, a green plastic box, a bare metal plate). The cell's ``look`` picks one for every
part (``textured``, ``plain``) or a fixed mix (``mixed``: every other catalogue entry plain, by its
seed). The plain palette gives the two circuit boards of sort_boards the same grey, so that only
their sizes tell them apart. The table is wood (as before), stone or brick. Between scenes the light
changes brightness and colour temperature (``scene_light``), drawn from a generator spawned off the
scene's, so the other draws of a scene (poses, demonstrations) are the same for every look.
"""

from __future__ import annotations

import numpy as np

from tplfd.errors import InputError
from tplfd.sim import textures as tx

LOOKS = ("textured", "plain", "mixed")
TABLES = ("wood", "stone", "brick")

#: One matte colour (BGR) per catalogue entry for the plain look. The two boards share a grey.
PLAIN_COLOURS: dict[str, tuple[int, int, int]] = {
    "book": (120, 62, 40), "cube": (45, 45, 185), "box": (110, 120, 40), "board_large": (168, 168, 172),
    "board_small": (168, 168, 172), "green_box": (60, 160, 50), "red_box": (50, 50, 180),
    "package": (40, 125, 40), "battery_holder": (48, 48, 52), "cooling_plate": (182, 182, 178),
    "battery": (190, 110, 40), "holder_lid": (78, 78, 86), "bolt": (150, 152, 158),
    "storage_box": (150, 90, 40), "note": (120, 235, 250), "card": (232, 232, 232),
    "coin": (90, 160, 200), "pen": (160, 60, 30), "tape": (210, 210, 205),
}


def check_look(look: str, table: str) -> None:
    """InputError unless ``look`` is one of :data:`LOOKS` and ``table`` one of :data:`TABLES`."""
    if look not in LOOKS:
        raise InputError(f"look must be one of {', '.join(LOOKS)}, got {look!r}")
    if table not in TABLES:
        raise InputError(f"table must be one of {', '.join(TABLES)}, got {table!r}")


def is_plain(kind: str, seed: int, look: str) -> bool:
    """Whether catalogue entry ``kind`` (texture seed ``seed``) is drawn plain under ``look``."""
    if look == "mixed":
        return seed % 2 == 1
    return look == "plain"


def plain_texture(kind: str, shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """One matte colour with a linear light gradient (+-6 % across the part) and faint grain, (h, w, 3)."""
    if kind not in PLAIN_COLOURS:
        raise InputError(f"part {kind!r} has no plain colour; known: {', '.join(sorted(PLAIN_COLOURS))}")
    h, w = shape
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
    direction = rng.normal(size=2)
    direction /= np.linalg.norm(direction) + 1e-12
    ramp = direction[0] * (uu / max(1, w - 1) - 0.5) + direction[1] * (vv / max(1, h - 1) - 0.5)
    shade = 1.0 + 0.12 * ramp + 0.01 * tx.smooth_noise(shape, rng, 6.0)
    colour = np.array(PLAIN_COLOURS[kind], dtype=np.float32)
    return np.clip(colour * shade[:, :, None], 0, 255).astype(np.uint8)


def stone(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """A grey granite table top: speckles of several sizes and soft veins, (h, w, 3)."""
    value = (0.10 * tx.smooth_noise(shape, rng, 2.0) + 0.08 * tx.smooth_noise(shape, rng, 7.0)
             + 0.07 * tx.smooth_noise(shape, rng, 90.0))
    veins = np.abs(tx.smooth_noise(shape, rng, 140.0)) < 0.012
    base = np.array([112, 114, 118], dtype=np.float32)
    image = base * (1.0 + value[:, :, None])
    image[veins] *= 1.25
    return np.clip(image, 0, 255).astype(np.uint8)


def brick(shape: tuple[int, int], rng: np.random.Generator, brick_px: tuple[int, int] = (44, 120)) -> np.ndarray:
    """Red bricks in a running bond with light mortar joints, (h, w, 3)."""
    h, w = shape
    bh, bw = brick_px
    image = np.empty((h, w, 3), np.float32)
    image[:] = (165, 172, 178)                                        # mortar
    for row, v0 in enumerate(range(0, h, bh)):
        offset = (bw // 2) * (row % 2)
        for u0 in range(-offset, w, bw):
            colour = np.array([55, 75, 150], np.float32) * rng.uniform(0.85, 1.15)
            image[v0 + 2:v0 + bh - 2, max(0, u0 + 2):max(0, u0 + bw - 2)] = colour
    grain = 0.06 * tx.smooth_noise(shape, rng, 3.0) + 0.05 * tx.smooth_noise(shape, rng, 25.0)
    return np.clip(image * (1.0 + grain[:, :, None]), 0, 255).astype(np.uint8)


def table_look(table: str, shape: tuple[int, int], seed: int) -> np.ndarray:
    """The cell's table top (the same for every scene of a seed), (h, w, 3) uint8 BGR."""
    check_look("textured", table)
    if table == "wood":
        return tx.table_texture(shape, seed)
    rng = np.random.default_rng([seed, TABLES.index(table)])
    return stone(shape, rng) if table == "stone" else brick(shape, rng)


def scene_light(image: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """The light of one scene: brightness x (1 +- strength), colour temperature +- strength / 2.

    image : (H, W, 3) float32, changed in place and returned;  rng : the scene's generator (a child
    is spawned from it, so its own stream is not advanced)
    """
    if strength <= 0:
        return image
    light = rng.spawn(1)[0]
    gain = 1.0 + strength * light.uniform(-1, 1)
    warm = 0.5 * strength * light.uniform(-1, 1)
    image *= gain * np.array([1.0 - warm, 1.0, 1.0 + warm], dtype=np.float32)
    return image

