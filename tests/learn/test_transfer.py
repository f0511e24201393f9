"""The transfer frame between the grasp and the release (tplfd.learn.transfer)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tplfd.errors import InputError
from tplfd.learn import TPGMM, frames_from_poses
from tplfd.learn.config import GMMConfig
from tplfd.learn.synthetic import demonstrate, random_poses
from tplfd.learn.transfer import transfer_frame, transfer_points, transfer_window


def test_the_points_are_the_first_grasp_and_the_release_after_it():
    path = np.zeros((6, 5))
    path[:, 1] = np.arange(6) * 0.1
    path[:, 4] = [0, 0, 1, 1, 0, 1]                       # close at row 2, open at row 4, close again
    grasp, release = transfer_points(path)
    np.testing.assert_allclose(grasp, [0.2, 0, 0])
    np.testing.assert_allclose(release, [0.4, 0, 0])


@pytest.mark.parametrize("g", [[0, 0, 0, 0], [0, 1, 1, 1], [1, 1, 0, 0]])
def test_no_grasp_followed_by_a_release_gives_none(g):
    path = np.column_stack([np.arange(4.0), np.arange(4) * 0.1, np.zeros((4, 2)), g])
    assert transfer_points(path) is None


def test_grasp_and_release_at_one_place_give_none_and_no_frame():
    path = np.column_stack([np.arange(4.0), np.zeros((4, 3)), [0, 1, 1, 0]])
    assert transfer_points(path) is None
    with pytest.raises(InputError, match="1.0 mm apart: a transfer frame needs 10 mm"):
        transfer_frame(np.zeros(3), np.array([0.0, 0.001, 0.0]))


def test_the_frame_maps_grasp_to_origin_and_release_to_unit_x():
    grasp, release = np.array([0.4, -0.1, 0.05]), np.array([0.6, 0.2, 0.1])
    A, b = transfer_frame(grasp, release)
    local = np.linalg.solve(A, np.r_[0.0, release, 0.0] - b)
    np.testing.assert_allclose(local[1:3], [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(local[3], release[2] - grasp[2])          # heights are not scaled


def test_the_window_runs_from_the_lift_after_the_grasp_to_the_arrival_before_the_release():
    t = np.linspace(0.0, 10.0, 11)
    z = np.array([0.3, 0.2, 0.02, 0.02, 0.1, 0.2, 0.2, 0.1, 0.03, 0.03, 0.2])
    g = np.array([0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0])            # grasp at row 3, release at row 9
    path = np.column_stack([t, np.zeros((11, 2)), z, g])
    data = np.stack([path, path + [0, 0.01, 0, 0.001, 0]])
    assert transfer_window(data, table_z=0.0, work_height=0.07) == (4.0, 7.0)
    assert transfer_window(data[:, :, [0, 1, 2, 3, 1]] * 0, 0.0, 0.07) is None    # never closes


def test_a_window_fades_a_frame_out_and_is_saved_with_the_model():
    rng = np.random.default_rng(2)
    obj, box = random_poses(rng, 4)
    data = np.stack([demonstrate(o, b) for o, b in zip(obj, box)])
    A, b = frames_from_poses(np.stack([obj[:, :2], box[:, :2]], 1), np.stack([obj[:, 2], box[:, 2]], 1))
    model = TPGMM(config=GMMConfig(n_components=6, fusion="gaussian")).fit(data, A, b)
    t = data[0, :, 0]
    box_only, _ = model.reproduce(A[0, 1:], b[0, 1:], t, frames=[1])
    model.set_window(0, 20.0, 30.0)                          # the object's frame: after the path's end
    outside = t < 9.0                                        # the fade takes 5 % of the span around 20 s
    np.testing.assert_allclose(model.reproduce(A[0], b[0], t)[0][outside], box_only[outside], atol=1e-9)
    restored = TPGMM.from_dict(json.loads(json.dumps(model.to_dict())))
    np.testing.assert_array_equal(restored.windows, model.windows)
    with pytest.raises(InputError, match="window of frame 5"):
        model.set_window(5, 0.0, 1.0)


def test_with_the_transfer_frame_the_path_between_the_parts_heads_for_the_release():
    """Demonstrations whose box lies on one side of the object; a new scene puts it on another. The
    object's and the box's frames alone bend the transfer towards the demonstrated side; the transfer
    frame, windowed to the transfer, does not move the grasp."""
    rng = np.random.default_rng(5)
    obj, box = random_poses(rng, 5)
    data = np.stack([demonstrate(o, b) for o, b in zip(obj, box)])
    A, b = frames_from_poses(np.stack([obj[:, :2], box[:, :2]], 1), np.stack([obj[:, 2], box[:, 2]], 1))
    transfer = [transfer_frame(*transfer_points(d)) for d in data]
    A3 = np.concatenate([A, np.stack([t[0] for t in transfer])[:, None]], 1)
    b3 = np.concatenate([b, np.stack([t[1] for t in transfer])[:, None]], 1)
    config = GMMConfig(n_components=10)
    two, three = TPGMM(config=config).fit(data, A, b), TPGMM(config=config).fit(data, A3, b3)
    three.set_window(2, *transfer_window(data, table_z=0.0, work_height=0.07))

    new_obj, new_box = np.array([0.55, -0.1, 0.3]), np.array([0.35, 0.35, -0.8])
    truth = demonstrate(new_obj, new_box)
    A_new, b_new = frames_from_poses(np.stack([new_obj[:2], new_box[:2]]), np.array([new_obj[2], new_box[2]]))
    t = truth[:, 0]
    mu2, _ = two.reproduce(A_new, b_new, t)
    A_t, b_t = transfer_frame(*transfer_points(np.column_stack([t, mu2])))
    mu3, _ = three.reproduce(np.concatenate([A_new, A_t[None]]), np.concatenate([b_new, b_t[None]]), t)
    err2 = np.linalg.norm(mu2[:, :3] - truth[:, 1:4], axis=1)
    err3 = np.linalg.norm(mu3[:, :3] - truth[:, 1:4], axis=1)
    between, grasp = (t > 4.0) & (t < 6.0), t < 4.0         # the blend from the object to the box; the pick
    assert err3[between].mean() < 0.7 * err2[between].mean()  # 31 vs 76 mm when written
    assert err3[grasp].mean() < err2[grasp].mean() + 0.0003
