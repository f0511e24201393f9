"""Configuration fields, set to a value other than their default, take effect or are refused.

``CHANGES`` names every field (checked against TeachConfig) with a non-default value and the
settings it acts in. The fields the reproduce flow reads from a model (cut-in, approach height,
smoothing, localisation) are changed in one small taught model (pick_place, 3 demonstrations with
yaw, a fixed K, 60 points) and the located frames and cut-in path compared; ``relevance.n_relevant``
is refused by name; the hand threshold is checked on the hand detections. (A sweep re-teaching once
per field takes ~10 min on this machine: too long for the suite; run on 2026-12-15, it showed the
teach-stage fields all acting except grouping.eps/step/angle_floor, relevance_cost,
vision.ambiguity_fraction, min_cluster_size and gmm.tol, whose effect does not show on this task:
tests/test_stage_fields.py and tests/vision/test_object_model.py show each acting on an input where
it matters. gmm.tol with min_steps = 0 was an IndexError then: fixed.)
"""

import dataclasses
import json

import numpy as np
import pytest

from tplfd.errors import InputError, TplfdError
from tplfd.sim.demonstrator import DemonstratorConfig
from tplfd.observation import image_observation
from tplfd.reproduce_flow import localise, reproduce_from_poses
from tplfd.sim import CellConfig, simulate_demos, simulate_scene
from tplfd.teach_config import TeachConfig
from tplfd.teach_flow import teach_from_observations

# A deliberately small model (K=6, few features): the held-out model check (max_held_out_mm) is off here,
# as such a model misses its held-out demonstrations by centimetres; tests/test_outline_teach.py tests it.
BASE = {"gmm": {"n_components": 6}, "teach": {"hands": "off", "n_points": 60, "transfer_frame": False,
                                               "max_held_out_mm": 0},
        "vision": {"max_features": 500}}
START = (0.45, 0.1, 0.3)

# field -> (a value other than the default, the settings it acts in on top of BASE)
CHANGES = {
    "teach.n_points": (80, {}),
    "teach.n_relevant": (1, {}),
    "teach.auto_max": (1, {"teach": {"n_relevant": "auto"}}),
    "teach.auto_tolerance": (5.0, {"teach": {"n_relevant": "auto"}}),
    "teach.relevance_method": ("rl", {"relevance": {"seed": 0}}),
    "teach.relevance_cost": ("path", {"teach": {"n_relevant": "auto", "auto_tolerance": 0.0}}),
    "teach.components": ("bic", {"gmm": {"n_components": "auto", "auto_range": [4, 8]}}),
    "teach.hands": ("require", {}),
    "teach.work_height": (0.29, {}),           # the cut-in may not go past this approach height
    "teach.smoothing_accel": (0.0, {}),
    "teach.transfer_frame": (True, {}),        # BASE has it off (a frame less to fit)
    "teach.yaw": (False, {}),
    "teach.outline_frames": (False, {}),
    "teach.max_held_out_mm": (0.01, {}),
    "vision.detector": ("orb", {}),
    "vision.max_features": (300, {}),
    "vision.ratio": (0.6, {}),
    "vision.mutual": (False, {}),
    "vision.geometric_threshold_px": (0.5, {}),
    "vision.angle_tolerance_deg": (2.0, {}),
    "vision.scale_tolerance": (0.02, {}),
    "vision.min_cluster_size": (6, {}),
    "vision.object_radius_m": (0.03, {}),
    "vision.support_fraction": (0.95, {}),
    "vision.locate_candidates": (1, {}),
    "vision.locate_ratio": (1.01, {}),
    "vision.min_inliers": (40, {}),
    "vision.ambiguity_fraction": (0.9, {}),
    "vision.ambiguity_margin": (200, {}),
    "vision.max_hypotheses": (3, {}),
    "vision.hand_detector": ("none-such", {}),
    "vision.hand_threshold": (0.99, "hands"),   # pick_place has no hands: see the test below
    "gmm.n_components": (9, {}),
    "gmm.reg": (1e-2, {}),
    "gmm.min_steps": (60, {"gmm": {"tol": 1.0}}),
    "gmm.max_steps": (2, {}),
    "gmm.tol": (1.0, {"gmm": {"min_steps": 0}}),
    "gmm.auto_range": ([5, 6], {"gmm": {"n_components": "auto"}}),
    "gmm.fusion": ("gaussian", {}),
    "gmm.fusion_dof": (30.0, {}),
    "gmm.fusion_smoothing": (0.5, {}),
    "grouping.eps": (0.08, {}),
    "grouping.step": (0.05, {"grouping": {"maxlead": 3}}),
    "grouping.maxlead": (1, {}),
    "grouping.angle_floor": (0.2, {}),
    "relevance.n_relevant": (3, {}),
    "relevance.iter_period": (1, {"teach": {"relevance_method": "rl"}, "relevance": {"seed": 0}}),
    "relevance.iter_tot": (2, {"teach": {"relevance_method": "rl"}, "relevance": {"seed": 0}}),
    "relevance.seed": (5, {"teach": {"relevance_method": "rl"}}),
    "cut_in.n_spatial": (2, {}),
    "cut_in.min_speed": (50.0, {}),
}


def all_fields() -> set[str]:
    """Every field of the teach configuration, as "table.field" (what `tplfd config` prints)."""
    fields = set()
    for key, value in TeachConfig().to_dict().items():
        fields |= {f"{key}.{f}" for f in value} if isinstance(value, dict) else {f"teach.{key}"}
    return fields


def test_the_table_names_every_config_field():
    assert set(CHANGES) == all_fields()


@pytest.fixture(scope="module")
def task():
    """Three demonstrations with the tool's yaw, and a new scene, through the top view: there every
    field read at reproduction shows on scene 0 (through the pinhole its fit is the same with one
    candidate or ratio 1.01: no twin features compete)."""
    cell = CellConfig(projection="top_view")
    camera, images, paths, _ = simulate_demos("pick_place", 3, 0, cell, demonstrator=DemonstratorConfig(yaw=True))
    scene, _, _ = simulate_scene("pick_place", 0, 0, cell)
    return camera, images, paths, scene


def test_relevance_n_relevant_is_refused_by_name():
    with pytest.raises(InputError, match="relevance.n_relevant = 3 is not read by the teach flow"):
        TeachConfig.from_tables({"relevance": {"n_relevant": 3}})


def same(a: dict, b: dict) -> bool:
    if "error" in a or "error" in b:
        return a == b
    return (a["located"] == b["located"]
            and a["path"].shape == b["path"].shape and np.allclose(a["path"], b["path"], atol=1e-12))


# the fields the reproduce flow reads from the model's configuration: changed there, no teaching again
AT_REPRODUCE = ["cut_in.min_speed", "cut_in.n_spatial", "teach.work_height", "teach.smoothing_accel",
                "vision.locate_candidates", "vision.locate_ratio", "vision.min_inliers"]


def reproduced(model, scene, config: dict) -> dict:
    changed = dataclasses.replace(model, config=config)
    try:
        located = localise(changed, image_observation(scene, TeachConfig.from_tables(BASE).vision, "scene",
                                                      with_hands=False))
        path = reproduce_from_poses(changed, located, start=START)
    except TplfdError as error:
        return {"error": f"{type(error).__name__}: {error}"}
    return {"located": np.round(np.concatenate([located.pos.ravel(), located.ang]),
                                                           9).tolist(), "path": path}


@pytest.fixture(scope="module")
def taught(task):
    camera, images, paths, scene = task
    config = TeachConfig.from_tables(BASE)
    observations = [image_observation(im, config.vision, f"demo {i}", with_hands=False) for i, im in enumerate(images)]
    model, _ = teach_from_observations(observations, paths, camera, config, task="pick_place")
    return model, scene


@pytest.mark.parametrize("field", AT_REPRODUCE)
def test_a_field_read_at_reproduction_takes_effect_or_is_refused(taught, field):
    model, scene = taught
    value, _ = CHANGES[field]
    table, name = field.split(".")
    config = json.loads(json.dumps(model.config))
    (config if table == "teach" else config[table])[name] = value
    base = reproduced(model, scene, model.config)
    assert "error" not in base
    changed = reproduced(model, scene, config)
    if "error" in changed:       # refused: by name, or the field's own consequence named
        assert name in changed["error"] or "start" in changed["error"] or "not found" in changed["error"], changed
        return
    assert not same(changed, base), f"{field} = {value!r} changed nothing"


def test_the_hand_threshold_filters_the_detections():
    from tplfd.vision import VisionConfig

    image, _, _ = simulate_scene("handover", 0, 0)
    default = image_observation(image, VisionConfig(max_features=100), "handover scene").hands
    assert default, "the hand detector found no hand in the handover scene"
    best = max(h.confidence for h in default)
    above = image_observation(image, VisionConfig(max_features=100, hand_threshold=min(0.999, best + 1e-3)),
                              "handover scene").hands
    assert len(above) < len(default)
