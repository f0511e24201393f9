"""The coarse-to-fine features of a new scene (tplfd.vision.focus) on a simulated scene whose coarse
pass places an object wrongly: the object is then looked for in the whole image, as without focus."""

import numpy as np
import pytest

from tplfd.demos import DemoSet
from tplfd.evaluate import compare_to_truth
from tplfd.pipeline import TeachConfig, reproduce, teach
from tplfd.sim import CellConfig, simulate_demos, simulate_scene
from tplfd.vision.config import VisionConfig
from tplfd.vision.focus import coarse_features, coarse_model, focused_features
from tplfd.vision.image import as_gray
from tplfd.vision.object_model import locate

# battery_contact seed 2 through the top view, new scene 2: its table frame (a frame that stood
# still in every demonstration, 19 small features over the whole image) fits 4 half-resolution
# keypoints of the wood grain 0.3 m from where it is; the evaluation found it once in 280 top-view
# scenes (the 0.4 pass that runs first since places it 13 mm off, within its fine windows: the
# trap is set with the half-resolution pass alone)
TASK, SEED, SCENE = "battery_contact", 2, 1
CELL = CellConfig(projection="top_view")
HALF = 0.5


@pytest.mark.slow
def test_an_object_the_coarse_pass_places_wrongly_is_found_in_the_whole_image():
    camera, images, paths, _ = simulate_demos(TASK, 5, SEED, CELL)
    model, _ = teach(DemoSet(camera, images, paths, [f"demo_{m + 1:02d}" for m in range(5)], [], []),
                     TeachConfig(), task=TASK)
    config = VisionConfig(**{**model.config.get("vision", {}), "detector": model.detector})
    objects = [f.object_model for f in model.frames if f.kind == "object"]
    [table] = [o for o in objects if np.ptp(o.demo_poses, axis=0).max() < 1e-3]     # it never moved
    image, truth, _ = simulate_scene(TASK, SEED, SCENE, CELL)
    coarse = coarse_features(as_gray(image, "scene"), config, "scene", HALF)
    wrong, _, _ = locate(coarse_model(table, coarse, config), coarse, camera, config)
    assert np.linalg.norm(wrong - table.demo_poses[0, :2]) > 0.05, "the scene no longer sets the trap"
    features = focused_features(image, objects, camera, config, "scene", (HALF,))
    for o in objects:
        locate(o, features, camera, config)                  # every object is found in them
    found, _, _ = locate(table, features, camera, config)
    assert np.linalg.norm(found - table.demo_poses[0, :2]) < 5e-4
    path, _ = reproduce(model, image)                         # and the scene is reproduced on the lid
    assert compare_to_truth(path, truth, camera.table_z)["parts"] < 1e-3
