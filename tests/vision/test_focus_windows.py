"""The coarse-to-fine features of a new scene (tplfd.vision.focus) locate every object as the whole
image's features do, on the simulated scenes where the per-feature fine windows (c905915) did not
(issue 9): an imprecise coarse pose that left most of an object's features outside its windows,
and a localisation that took a pose fitted on one leftover match over the precise fit."""

import numpy as np
import pytest

from tplfd.demos import DemoSet
from tplfd.pipeline import TeachConfig, teach
from tplfd.sim import CellConfig, simulate_demos, simulate_scene
from tplfd.vision.config import VisionConfig
from tplfd.vision.features import detect_features
from tplfd.vision.focus import COARSE_SCALES, focused_features
from tplfd.vision.object_model import locate

POS_TOLERANCE_M = 5e-5               # the focused pose within 0.05 mm and 0.05 deg of the whole
ANG_TOLERANCE = np.radians(0.05)     # image's (they came 0.000-0.008 mm, 0.000-0.004 deg apart)

SCENES = [
    # glue seed 3, new scene 5 (pinhole), a half-resolution coarse pass: its table frame (11
    # features of 2-5 px, over 800 px of the image) placed coarsely by 3 keypoints, 15 px off; its
    # windows held 5 of the 11 and the table came 3.34 mm from the whole image's pose
    ("glue", 3, 4, "pinhole", (0.5,)),
    # pick_place seed 1, new scene 4 (top view): the box's poses fitted on one leftover match, 0.6
    # deg and 1.2 mm off, took 91 inliers against the precise fit's 90 (one more at the edge of the
    # angle tolerance) and won
    ("pick_place", 1, 3, "top_view", COARSE_SCALES),
]


@pytest.mark.slow
@pytest.mark.parametrize("task, seed, scene, projection, scales", SCENES)
def test_the_focused_features_locate_every_object_where_the_whole_image_does(task, seed, scene, projection, scales):
    cell = CellConfig(projection=projection)
    camera, images, paths, _ = simulate_demos(task, 5, seed, cell)
    model, _ = teach(DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(5)], [], []),
                     TeachConfig(), task=task, force=True)
    config = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    objects = [f.object_model for f in model.frames if f.kind == "object"]
    image, _, _ = simulate_scene(task, seed, scene, cell)
    whole = detect_features(image, config, "scene")
    focused = focused_features(image, objects, camera, config, "scene", scales)
    assert len(focused) < len(whole)                          # the windows left features out
    for obj in objects:
        pos, ang, _ = locate(obj, focused, camera, config)
        ref_pos, ref_ang, _ = locate(obj, whole, camera, config)
        assert np.linalg.norm(pos - ref_pos) < POS_TOLERANCE_M, obj.name
        assert abs(np.angle(np.exp(1j * (ang - ref_ang)))) < ANG_TOLERANCE, obj.name
