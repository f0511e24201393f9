"""Synthetic demonstrations shared by the vision tests (built once per session: they are pure)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synthetic import Placement, photo_patch, render, symmetric_patch

BOOK = photo_patch("astronaut", (110, 150))
CUP = photo_patch("coffee", (90, 90))
SMALL = photo_patch("chelsea", (26, 26), corner=(60, 100))
SYMMETRIC = symmetric_patch("immunohistochemistry", (100, 140), mark=photo_patch("coffee", (40, 40), corner=(150, 200)))


@dataclasses.dataclass(frozen=True)
class DemoSet:
    """Five demonstrations: images (H, W, 3) uint8 and the true placements [book, cup, small, symmetric]."""

    images: list
    placements: list


def random_placements(rng: np.random.Generator) -> list[Placement]:
    """The four parts at random poses in four separate quarters of the image."""
    return [Placement(BOOK, (rng.uniform(130, 190), rng.uniform(110, 150)), rng.uniform(-np.pi, np.pi)),
            Placement(CUP, (rng.uniform(430, 530), rng.uniform(100, 150)), rng.uniform(-np.pi, np.pi)),
            Placement(SMALL, (rng.uniform(130, 200), rng.uniform(350, 400)), rng.uniform(-np.pi, np.pi)),
            Placement(SYMMETRIC, (rng.uniform(440, 520), rng.uniform(330, 370)), rng.uniform(-np.pi, np.pi))]


@pytest.fixture(scope="session")
def demo_set() -> DemoSet:
    rng = np.random.default_rng(7)
    placements = [random_placements(rng) for _ in range(5)]
    return DemoSet([render(p, seed=m) for m, p in enumerate(placements)], placements)


def inside(placement: Placement, uv: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Which pixels uv (N, 2) fall on the placed texture (shrunk by ``margin`` pixels)."""
    M = np.vstack([placement.object_to_image(), [0, 0, 1]])
    local = (np.c_[uv, np.ones(len(uv))] @ np.linalg.inv(M).T)[:, :2]
    h, w = placement.texture.shape[:2]
    return (np.abs(local[:, 0]) < w / 2 - margin) & (np.abs(local[:, 1]) < h / 2 - margin)


def texture_coords(placement: Placement, uv: np.ndarray) -> np.ndarray:
    """Pixels uv (N, 2) in the placed texture's own centred coordinates (N, 2)."""
    M = np.vstack([placement.object_to_image(), [0, 0, 1]])
    return (np.c_[uv, np.ones(len(uv))] @ np.linalg.inv(M).T)[:, :2]


def true_group(placements_per_demo: list[Placement], features, tracks: np.ndarray, tol_px: float = 2.0) -> np.ndarray:
    """The tracks that lie on one placed part, at the same texture point in every demonstration
    (what grouping redundant frames finds): array, shape (G,), int rows of ``tracks``."""
    coords = np.stack([texture_coords(p, f.uv[tracks[:, m]]) for m, (p, f) in enumerate(zip(placements_per_demo,
                                                                                           features))])
    on_part = inside(placements_per_demo[0], features[0].uv[tracks[:, 0]])
    same_point = np.linalg.norm(coords - coords[:1], axis=-1).max(axis=0) < tol_px
    return np.flatnonzero(on_part & same_point)
