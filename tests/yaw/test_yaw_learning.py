"""TP-GMM with the tool's yaw: relative to each oriented frame, fused like the position."""

import numpy as np
import pytest

from tplfd.learn import TPGMM, frames_from_poses
from tplfd.learn.synthetic import demonstrate, random_poses
from tplfd.learn.transfer import transfer_frame, transfer_points, transfer_window
from tplfd.learn.yaw import (circular_mean, decode, encode, equivalent_error, hold_free, symmetry_order,
                             with_yaw)
from tplfd.reproduce_flow import free_yaw_rows

GRIP = 0.3        # the tool's yaw relative to the object at the grasp, rad
PLACE = -0.5      # relative to the box at the release


def _yaw_track(t, obj_angle, box_angle, grip_turns, place_turns, order):
    """Yaw relative to the object until mid-path, then relative to the box, blended smoothly;
    the demonstrator grips whichever symmetric equivalent it likes (grip_turns x 2 pi / order)."""
    s = t / t[-1]
    w = 0.5 * (1 - np.cos(np.pi * np.clip((s - 0.4) / 0.2, 0.0, 1.0)))
    period = 2 * np.pi / order
    grasp = obj_angle + GRIP + grip_turns * period
    release = box_angle + PLACE + place_turns * period
    release += np.round((grasp - release) / period) * period          # the nearest equivalent
    return (1 - w) * grasp + w * release


def _demos(n, order, seed, turns=True):
    rng = np.random.default_rng(seed)
    obj, box = random_poses(rng, n)
    data, ang = [], []
    for k, (o, b) in enumerate(zip(obj, box)):
        path = demonstrate(o, b, 120)
        turn_g, turn_p = (k % 2, (k // 2) % 2) if turns else (0, 0)
        yaw = _yaw_track(path[:, 0], o[2], b[2], turn_g, turn_p, order)
        data.append(np.column_stack([path, yaw]))
        ang.append([o[2], b[2]])
    pos = np.stack([np.stack([o[:2], b[:2]]) for o, b in zip(obj, box)])
    return np.stack(data), pos, np.array(ang)


def _fit(data, pos, ang, order):
    A, b = with_yaw(*frames_from_poses(pos, ang), order)
    x = np.concatenate([data[..., :5], encode(data[..., 5], order)], axis=-1)
    return TPGMM(n_components=8).fit(x, A, b, n_yaw=2), A, b


@pytest.mark.parametrize("order", [2, 4])
def test_yaw_follows_the_object_then_the_box_in_a_new_scene(order):
    data, pos, ang = _demos(6, order, seed=order)
    assert symmetry_order(data[:, [48, 100], 5], ang) == order
    model, _, _ = _fit(data, pos, ang, order)
    new, new_pos, new_ang = _demos(1, order, seed=10 + order, turns=False)
    A, b = with_yaw(*frames_from_poses(new_pos[0], new_ang[0]), order)
    mu, _ = model.reproduce(A, b, new[0, :, 0])
    yaw = decode(mu[:, 4:6], order, circular_mean(data[..., 5]))
    period = 2 * np.pi / order
    grasp, release = yaw[20], yaw[-5]
    assert equivalent_error(grasp, new_ang[0, 0] + GRIP, period) < np.radians(1)
    assert equivalent_error(release, new_ang[0, 1] + PLACE, period) < np.radians(1)
    assert np.abs(np.diff(yaw)).max() < 0.2                       # no spin (a quarter turn) between samples
    at_parts = [20, 110]                                           # grasp, release
    np.testing.assert_allclose(mu[at_parts, :3], new[0, at_parts, 1:4], atol=0.003)


def test_symmetry_order_needs_a_quarter_turn_only_where_the_demonstrations_show_one():
    data, _, ang = _demos(6, 4, seed=3)
    half = data[..., 5] - (np.arange(6) % 2)[:, None] * np.pi / 2      # the same face pair each time
    assert symmetry_order(data[:, [48, 100], 5], ang) == 4
    assert symmetry_order(half[:, [48]], ang) == 2
    assert symmetry_order(np.random.default_rng(0).uniform(-3, 3, (6, 2)), ang) == 4   # none agrees


def test_the_same_equivalent_in_every_scene():
    """The decoded yaw is the equivalent nearest the demonstrations' mean, scene after scene."""
    data, pos, ang = _demos(6, 4, seed=4)
    model, _, _ = _fit(data, pos, ang, 4)
    reference = circular_mean(data[..., 5])
    means = []
    for seed in range(20, 26):
        _, new_pos, new_ang = _demos(1, 4, seed=seed, turns=False)
        A, b = with_yaw(*frames_from_poses(new_pos[0], new_ang[0]), 4)
        mu, _ = model.reproduce(A, b, data[0, :, 0])
        means.append(decode(mu[:, 4:6], 4, reference).mean())
    assert np.all(np.abs(np.array(means) - reference) <= np.pi / 4 + 1e-9)


def test_ring_frames_carry_no_yaw():
    data, pos, ang = _demos(5, 2, seed=5)
    A, b = with_yaw(*frames_from_poses(pos, ang * [1, 0]), 2)
    x = np.concatenate([data[..., :5], encode(data[..., 5], 2)], axis=-1)
    model = TPGMM(n_components=6).fit(x, A, b, oriented=np.array([True, False]), n_yaw=2)
    assert model._mix.mu[1].shape[-1] == 4                        # t, r, z, g: no yaw columns
    restored = TPGMM.from_dict(model.to_dict())
    mu_ring, precision_ring = restored._frame_gaussians(A[0, 1:], b[0, 1:], data[0, :, 0], np.array([1]))
    assert np.all(precision_ring[..., 4:, 4:] < 1e-5)             # no say on the yaw
    mu, _ = restored.reproduce(A[0], b[0], data[0, :, 0])
    np.testing.assert_allclose(mu, model.reproduce(A[0], b[0], data[0, :, 0])[0])


def test_without_yaw_the_model_is_the_position_only_one():
    data, pos, ang = _demos(5, 2, seed=6)
    A, b = frames_from_poses(pos, ang)
    plain = TPGMM(n_components=6).fit(data[..., :5], A, b)
    assert plain.n_yaw == 0 and "n_yaw" in plain.to_dict()
    legacy = plain.to_dict()
    del legacy["n_yaw"]                                            # models saved before yaw
    mu, _ = TPGMM.from_dict(legacy).reproduce(A[0], b[0], data[0, :, 0])
    np.testing.assert_array_equal(mu, plain.reproduce(A[0], b[0], data[0, :, 0])[0])


@pytest.mark.parametrize("oriented", [None, np.array([True, False])])
def test_the_yaw_leaves_the_position_model_as_it_is_without_it(oriented):
    """EM runs on the position; the yaw is regressed within its Gaussians (TPGMM.fit): the mixture's
    position blocks and the reproduced position are those of the position-only model."""
    data, pos, ang = _demos(5, 4, seed=7)
    A5, b5 = frames_from_poses(pos, ang if oriented is None else ang * [1, 0])
    A, b = with_yaw(A5, b5, 4)
    x = np.concatenate([data[..., :5], encode(data[..., 5], 4)], axis=-1)
    with_yaw_model = TPGMM(n_components=7).fit(x, A, b, oriented=oriented, n_yaw=2)
    plain = TPGMM(n_components=7).fit(data[..., :5], A5, b5, oriented=oriented)
    np.testing.assert_array_equal(with_yaw_model._mix.mu[0][..., :5], plain._mix.mu[0])
    np.testing.assert_array_equal(with_yaw_model._mix.sigma[0][..., :5, :5], plain._mix.sigma[0])
    assert np.all(np.linalg.eigvalsh(with_yaw_model._mix.sigma[0]) > 0)
    _, new_pos, new_ang = _demos(1, 4, seed=30, turns=False)
    new_A5, new_b5 = frames_from_poses(new_pos[0], new_ang[0] if oriented is None else new_ang[0] * [1, 0])
    mu, _ = with_yaw_model.reproduce(*with_yaw(new_A5, new_b5, 4), data[0, :, 0])
    np.testing.assert_allclose(mu[:, :4], plain.reproduce(new_A5, new_b5, data[0, :, 0])[0], atol=1e-9)


def _new_scene(order, seed):
    new, new_pos, new_ang = _demos(1, order, seed=seed, turns=False)
    return new[0, :, 0], (*with_yaw(*frames_from_poses(new_pos[0], new_ang[0]), order),), new_ang[0]


def test_a_yaw_the_task_leaves_free_does_not_turn_the_wrist():
    """Each demonstrator grips at a yaw of its own, whatever the parts' angles (an upright battery):
    no frame sees the yaws agree, so the reproduced yaw holds the robot's, and the mean without it."""
    data, pos, ang = _demos(6, 2, seed=11)
    data[..., 5] = np.random.default_rng(11).uniform(-0.6, 0.6, (6, 1))    # one yaw per demonstration
    model, _, _ = _fit(data, pos, ang, 2)
    t, (A, b), _ = _new_scene(2, seed=12)
    mu, _ = model.reproduce(A, b, t)
    free = free_yaw_rows(model, 2, t)
    assert free.all()
    reference = circular_mean(data[..., 5])
    assert np.degrees(np.ptp(decode(mu[:, 4:6], 2, reference))) > 5      # the decoded noise would turn it
    np.testing.assert_array_equal(decode(mu[:, 4:6], 2, reference, free), reference)
    held = hold_free(decode(mu[:, 4:6], 2, reference, free), free, np.pi, start=0.25)
    np.testing.assert_array_equal(held, 0.25)


def test_a_yaw_the_frames_set_is_reproduced_and_the_tool_turns_to_it_the_shortest_way():
    data, pos, ang = _demos(6, 4, seed=13)
    model, _, _ = _fit(data, pos, ang, 4)
    t, (A, b), new_ang = _new_scene(4, seed=14)
    mu, _ = model.reproduce(A, b, t)
    free = free_yaw_rows(model, 4, t)
    assert 0 < free.mean() < 0.3 and not free[[20, 110]].any()            # the grasp and release are set
    yaw = decode(mu[:, 4:6], 4, circular_mean(data[..., 5]), free)
    start = float(yaw[20]) + np.pi / 2 + 0.3                                # a quarter turn and a bit away
    held = hold_free(yaw, free | (np.arange(len(t)) < 15), np.pi / 2, start=start)   # turning on the way
    assert held[0] == start
    for row, target in ((20, new_ang[0] + GRIP), (110, new_ang[1] + PLACE)):
        assert equivalent_error(held[row], target, np.pi / 2) < np.radians(1)
    np.testing.assert_allclose(held[20], start - 0.3, atol=np.radians(1))  # 0.3 rad, not a quarter turn
    assert np.abs(np.diff(held)).max() < 0.2


def test_hold_free_turns_between_constrained_stretches_and_holds_around_them():
    yaw = np.array([9.0, 9.0, 0.1, 0.2, 9.0, 9.0, 3.0, 3.0, 9.0])
    free = np.array([1, 1, 0, 0, 1, 1, 0, 0, 1], dtype=bool)
    out = hold_free(yaw, free, np.pi)
    np.testing.assert_allclose(out[[0, 1, 2, 3]], [0.1, 0.1, 0.1, 0.2])            # held before the first
    np.testing.assert_allclose(out[[6, 7, 8]], 3.0 - np.pi)                         # the nearer equivalent
    assert out[3] > out[4] > out[5] > out[6]                                        # turned in between
    np.testing.assert_allclose(hold_free(yaw, np.ones(9, bool), np.pi, start=0.5), 0.5)


def test_a_hand_over_keeps_the_grasped_yaw_at_the_release():
    """The part is handed to an orientation-less frame (a hand, a ring frame) at the yaw it was
    gripped at, relative to the object; the transfer frame (tplfd.learn.transfer) acts between the
    two. In a new scene with the hand beyond the demonstrated places, the object's frame is far off
    on the position at the release, and still alone in knowing the yaw: the yaw is fused with its
    own Student-t weights, not the position's (with those, the transfer frame's yaw relative to the
    grasp-release chord pulled it off by degrees)."""
    rng = np.random.default_rng(11)
    obj, hand = random_poses(rng, 5)
    new_obj, new_hand = np.array([0.45, -0.20, 0.9]), np.array([0.75, 0.45, 0.0])

    def frames(o, h, path=None):
        """The object's and the hand's frames, and the transfer frame of ``path``'s grasp and release."""
        A, b = frames_from_poses(np.stack([o[:2], h[:2]]), np.array([o[2], 0.0]))
        if path is not None:
            A_t, b_t = transfer_frame(*transfer_points(path))
            A, b = np.concatenate([A, A_t[None]]), np.concatenate([b, b_t[None]])
        return with_yaw(A, b, 2)

    data = np.stack([demonstrate(o, h, 120) for o, h in zip(obj, hand)])
    yaw = obj[:, 2:3] + GRIP + 0 * data[..., 0]                            # held from the grasp on
    A, b = (np.stack(x) for x in zip(*[frames(o, h, p) for o, h, p in zip(obj, hand, data)]))
    x = np.concatenate([data[..., :5], encode(yaw, 2)], axis=-1)
    model = TPGMM(n_components=8).fit(x, A, b, oriented=np.array([True, False, True]), n_yaw=2)
    model.set_window(2, *transfer_window(data, 0.0, 0.05))                # it fades out at the release
    t = data[0, :, 0]
    first, _ = model.reproduce(*frames(new_obj, new_hand), t, frames=[0, 1])   # as reproduce_flow does
    mu, _ = model.reproduce(*frames(new_obj, new_hand, np.column_stack([t, first[:, :4]])), t)
    switches = np.flatnonzero(np.diff(mu[:, 3] > 0.5)) + 1
    yaw_new = decode(mu[:, 4:6], 2, circular_mean(yaw))
    assert len(switches) == 2
    assert np.all(equivalent_error(yaw_new[switches], new_obj[2] + GRIP, np.pi) < np.radians(0.3))   # 8.4 deg at the release with the position's weights
