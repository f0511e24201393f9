"""TP-GMR's fusion of frames: the paper's product of Gaussians vs the Student-t weighting (GMMConfig.fusion)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn import TPGMM, frames_from_poses
from tplfd.learn.config import GMMConfig
from tplfd.learn.gaussian import product, student_t_weights
from tplfd.learn.synthetic import demonstrate, random_poses

# A new scene beyond every demonstrated relative pose of object and box (synthetic.random_poses
# puts the box at x 0.30-0.60, y 0.10-0.40, turned by at most 1 rad).
NEW_OBJECT = np.array([0.45, -0.20, 0.0])
NEW_BOX = np.array([0.75, 0.45, 1.5])


def test_frames_that_agree_keep_equal_weights_and_the_plain_product():
    rng = np.random.default_rng(0)
    mu = np.repeat(rng.normal(size=(1, 4, 3)), 2, axis=0)                  # (Q=2, T=4, D=3)
    precision = np.stack([np.eye(3) * 4.0, np.diag([1.0, 9.0, 2.0])])[:, None].repeat(4, axis=1)
    w = student_t_weights(mu, precision, dof=1.0)
    np.testing.assert_allclose(w, 4.0)                                       # (dof + D) / dof
    np.testing.assert_allclose(product(mu, precision * w[..., None, None])[0], product(mu, precision)[0])


def test_a_frame_far_from_a_confident_one_loses_its_pull():
    # frame 0: 1 mm at the origin; frame 1: 15 cm away, thin (5 mm) across the line between them
    mu = np.array([[[0.0, 0.0]], [[0.15, 0.0]]])
    precision = np.array([[np.eye(2) / 0.001**2], [np.diag([1 / 0.005**2, 1 / 0.05**2])]])
    gaussian, _ = product(mu, precision)
    w = student_t_weights(mu, precision, dof=1.0)
    robust, _ = product(mu, precision * w[..., None, None])
    assert np.linalg.norm(gaussian[0]) > 0.005                               # the plain product is pulled 5+ mm
    assert np.linalg.norm(robust[0]) < 0.2 * np.linalg.norm(gaussian[0])
    assert w[1, 0] < 0.05 * w[0, 0]


def _fit_and_reproduce(fusion: str, rng: np.random.Generator):
    obj, box = random_poses(rng, 5)
    data = np.stack([demonstrate(o, b) for o, b in zip(obj, box)])
    A, b = frames_from_poses(np.stack([obj[:, :2], box[:, :2]], 1), np.stack([obj[:, 2], box[:, 2]], 1))
    model = TPGMM(config=GMMConfig(n_components=8, fusion=fusion)).fit(data, A, b)
    truth = demonstrate(NEW_OBJECT, NEW_BOX)
    A_new, b_new = frames_from_poses(np.stack([NEW_OBJECT[:2], NEW_BOX[:2]]), np.array([NEW_OBJECT[2], NEW_BOX[2]]))
    mu, _ = model.reproduce(A_new, b_new, truth[:, 0])
    return np.linalg.norm(mu[:, :3] - truth[:, 1:4], axis=1), truth[:, 0]


def test_student_t_fusion_keeps_grasp_and_release_on_the_parts_beyond_the_demonstrations():
    worst = {"gaussian": 0.0, "student_t": 0.0}
    for fusion in worst:
        rng = np.random.default_rng(3)                                       # the same demonstrations
        for _ in range(4):
            err, t = _fit_and_reproduce(fusion, rng)
            at_parts = (t < 4.0) | (t > 6.0)                                # grasp in the object, release in the box
            worst[fusion] = max(worst[fusion], err[at_parts].mean())
    assert worst["gaussian"] > 0.004                                        # the case is hard for the paper's product
    assert worst["student_t"] < 0.003


def test_fusion_is_saved_with_the_model_and_old_models_keep_the_paper_product():
    data = np.stack([demonstrate(o, b) for o, b in zip(*random_poses(np.random.default_rng(1), 3))])
    A, b = frames_from_poses(np.zeros((3, 2, 2)), np.zeros((3, 2)))
    config = GMMConfig(n_components=3, fusion_dof=2.5, fusion_smoothing=0.1)
    saved = json.loads(json.dumps(TPGMM(config=config).fit(data, A, b).to_dict()))
    restored = TPGMM.from_dict(saved)
    assert (restored.config.fusion, restored.config.fusion_dof, restored.config.fusion_smoothing) == ("student_t", 2.5, 0.1)
    del saved["fusion"]
    assert TPGMM.from_dict(saved).config.fusion == "gaussian"


@pytest.mark.parametrize("field, value", [("fusion", "mean"), ("fusion_dof", 0.0), ("fusion_dof", True),
                                          ("fusion_smoothing", -0.1), ("fusion_smoothing", 1.0)])
def test_bad_fusion_settings_name_the_field(field, value):
    with pytest.raises(InputError, match=field):
        GMMConfig(**{field: value})
