"""A static textured table: hundreds of features that never move, beside a part that does."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest
import skimage.data

from conftest import BOOK, true_group
from synthetic import CAMERA, IMAGE_SIZE, Placement, lead_in_object, render
from tplfd.vision import VisionConfig, build_object_model, detect_features, locate, match_across
from tplfd.vision.geometry import to_complex

CONFIG = VisionConfig()


def table_texture() -> np.ndarray:
    """A photograph as the table top, shape (H, W, 3) uint8 BGR."""
    photo = skimage.data.coffee()[:, :, ::-1]
    return cv2.resize(photo, (IMAGE_SIZE[1], IMAGE_SIZE[0]), interpolation=cv2.INTER_AREA)


@pytest.fixture(scope="module")
def table_demos():
    rng = np.random.default_rng(11)
    placements = [[Placement(BOOK, (rng.uniform(150, 500), rng.uniform(150, 330)), rng.uniform(-np.pi, np.pi))]
                  for _ in range(4)]
    table = table_texture()
    images = [render(p, seed=50 + m, background=table) for m, p in enumerate(placements)]
    features = [detect_features(image, CONFIG, f"demo_{m + 1:02d}.png") for m, image in enumerate(images)]
    return placements, features, match_across(features, CONFIG), table


def table_rows(features, tracks, tol_px: float = 1.5) -> np.ndarray:
    """Tracks that stay at the same pixel in every demonstration: shape (G,) int."""
    uv = np.stack([f.uv[tracks[:, m]] for m, f in enumerate(features)])
    return np.flatnonzero(np.linalg.norm(uv - uv[:1], axis=-1).max(axis=0) < tol_px)


def test_many_static_features_are_tracked_and_located(table_demos):
    placements, features, tracks, table = table_demos
    static = table_rows(features, tracks)
    assert len(tracks) >= 300 and len(static) >= 0.8 * len(tracks)
    lead = int(static[np.argmax(features[0].response[tracks[static, 0]])])
    clock = time.perf_counter()
    model = build_object_model(features, tracks, static, lead, CAMERA, CONFIG, name="table")
    new = detect_features(render([Placement(BOOK, (300.0, 200.0), 2.0)], seed=99, background=table), CONFIG,
                          "scene.png")
    pos, ang, n_inliers = locate(model, new, CAMERA, CONFIG)
    elapsed = time.perf_counter() - clock       # reported, never asserted
    print(f"table model of {len(model)} features from {len(static)} tracks, built and located in {elapsed:.2f} s")
    # the table did not move: the lead frame is where it was in every demonstration
    assert np.abs(model.demo_poses[:, :2] - model.demo_poses[0, :2]).max() < 1e-4
    assert np.linalg.norm(pos - model.demo_poses[0, :2]) < 2e-4
    assert abs(np.angle(np.exp(1j * (ang - model.demo_poses[0, 2])))) < np.radians(0.1)
    assert n_inliers >= 200


def test_moving_part_on_a_textured_table(table_demos):
    placements, features, tracks, table = table_demos
    members = true_group([p[0] for p in placements], features, tracks)
    lead = int(members[np.argmax(features[0].response[tracks[members, 0]])])
    model = build_object_model(features, tracks, members, lead, CAMERA, CONFIG, name="book")
    # no table feature slipped into the book's model: every model feature lies on the book
    poses = [lead_in_object(p[0], d[:2], d[2]) for p, d in zip(placements, model.demo_poses)]
    lead_pose = np.mean(poses, axis=0)
    on_book = to_complex(model.xy) * np.exp(1j * lead_pose[2]) + complex(*lead_pose[:2])
    assert np.all(np.abs(on_book.real) < 150 / 2 * 0.0007 + 0.002)
    assert np.all(np.abs(on_book.imag) < 110 / 2 * 0.0007 + 0.002)
    new_place = Placement(BOOK, (420.0, 300.0), -2.5)
    new = detect_features(render([new_place], seed=98, background=table), CONFIG, "scene.png")
    pos, ang, _ = locate(model, new, CAMERA, CONFIG)
    error = lead_in_object(new_place, pos, ang) - lead_pose
    assert np.hypot(*error[:2]) < 0.0005 and abs(error[2]) < np.radians(0.5)
