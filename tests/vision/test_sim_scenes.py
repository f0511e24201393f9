"""The vision flow on the simulated cell's scenes: teach-time groups, new-scene localisation, on the
table plane, through the ideal top view (through the pinhole the parts' heights show, and the teach
flow infers them: tests/test_pinhole_teach.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tplfd.learn import group_redundant
from tplfd.sim.cell import simulate_demos, simulate_scene
from tplfd.sim.scene import CellConfig
from tplfd.vision import (VisionConfig, build_object_models, candidate_frames, detect_features, fitted_lead_poses,
                          locate, match_across)

CONFIG = VisionConfig()
TOP_VIEW = CellConfig(projection="top_view")


def in_part(pose: np.ndarray, pos: np.ndarray, ang: float) -> np.ndarray:
    """A table frame (pos (2,), ang) in the coordinates of a part at pose (x, y, theta): (x, y, angle)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    local = np.array([[c, s], [-s, c]]) @ (pos - pose[:2])
    return np.array([*local, np.angle(np.exp(1j * (ang - pose[2])))])


@pytest.fixture(scope="module")
def pick_place():
    camera, images, _, poses = simulate_demos("pick_place", 5, seed=3, cell=TOP_VIEW)
    features = [detect_features(image, CONFIG, f"demo_{m + 1:02d}.png") for m, image in enumerate(images)]
    tracks = match_across(features, CONFIG)
    frames = candidate_frames(features, tracks, camera)
    labels, leads = group_redundant(frames.pos, frames.ang, frames.conf)
    models = build_object_models(features, tracks, labels, leads, camera, CONFIG)
    return camera, poses, models


@pytest.mark.parametrize("part", ["cube", "box"])
def test_parts_are_located_sub_millimetre_in_new_scenes(pick_place, part):
    camera, poses, models = pick_place
    pos, ang = fitted_lead_poses(models)
    # the group that belongs to the part: its lead frame stays at one place on the part
    on_part = np.array([[in_part(poses[m][part], pos[m, g], ang[m, g]) for m in range(5)] for g in range(len(models))])
    spread = on_part[:, :, :2].std(axis=1).max(axis=1)
    g = int(np.argmin(spread))
    assert spread[g] < 0.0005
    lead_on_part = on_part[g].mean(axis=0)
    for index in range(2):
        image, _, truth = simulate_scene("pick_place", seed=3, index=index, cell=TOP_VIEW)
        found_pos, found_ang, _ = locate(models[g], detect_features(image, CONFIG, "scene.png"), camera, CONFIG)
        error = in_part(truth[part], found_pos, found_ang) - lead_on_part
        assert np.hypot(*error[:2]) < 0.001 and abs(error[2]) < np.radians(0.5)
