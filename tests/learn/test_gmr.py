"""TP-GMR: closed-form single Gaussians, product of frames, gmr cross-check, gripper, ring Gaussians."""

from __future__ import annotations

import gmr
import numpy as np
import pytest

from tplfd.learn import TPGMM, frames_from_poses
from tplfd.learn.ring import to_normal

REG = 1e-5


def spd(rng, d):
    m = rng.normal(size=(d, d))
    return m @ m.T + d * np.eye(d)


def model_from(mu, sigma, priors=(1.0,)):
    """A TPGMM over P oriented frames with given parameters.  mu (P, K, d), sigma (P, K, d, d)."""
    mu, sigma = np.asarray(mu), np.asarray(sigma)
    d = mu.shape[-1]
    return TPGMM.from_dict({
        "format": 1, "reg": REG, "n_dims": d - 1, "oriented": [True] * mu.shape[0],
        "priors": list(priors), "mu": [mu.tolist(), []], "sigma": [sigma.tolist(), []],
        "ring_bearing": [], "report": {"converged": True, "n_steps": 1, "log_likelihood": [0.0], "bic": {}},
    })


def conditional(mu, sigma, t):
    """Closed-form Gaussian conditioning of columns 1: on column 0."""
    gain = sigma[1:, 0] / sigma[0, 0]
    return mu[1:] + np.outer(t - mu[0], gain), sigma[1:, 1:] - np.outer(gain, sigma[0, 1:])


def test_single_gaussian_in_a_moved_frame_is_closed_form():
    rng = np.random.default_rng(0)
    mu, sigma = np.array([5.0, 1.0, 2.0]), spd(rng, 3)
    model = model_from(mu[None, None], sigma[None, None])
    A = np.eye(3)
    A[1:, 1:] = [[0.0, -1.5], [1.5, 0.0]]                 # rotate and scale
    b = np.array([0.0, 0.3, -0.2])
    t = np.linspace(0, 10, 7)
    got_mu, got_sigma = model.reproduce(A[None], b[None], t)
    cm, cs = conditional(mu, sigma, t)
    np.testing.assert_allclose(got_mu, cm @ A[1:, 1:].T + b[1:], rtol=1e-10)
    np.testing.assert_allclose(got_sigma, np.broadcast_to(A[1:, 1:] @ (cs + REG * np.eye(2)) @ A[1:, 1:].T,
                                                          (7, 2, 2)), rtol=1e-10)


def test_two_frames_fuse_by_the_product_of_gaussians():
    rng = np.random.default_rng(1)
    mu = rng.normal(size=(2, 1, 3))
    sigma = np.stack([spd(rng, 3), spd(rng, 3)])[:, None]
    model = model_from(mu, sigma)
    A, b = frames_from_poses(np.array([[0.1, 0.2], [-0.4, 0.5]]), np.array([0.3, -2.0]), n_dims=2)
    t = np.array([0.5])
    got_mu, got_sigma = model.reproduce(A, b, t)
    means, precisions = [], []
    for p in range(2):
        cm, cs = conditional(mu[p, 0], sigma[p, 0, ...], t)
        R = A[p, 1:, 1:]
        means.append(R @ cm[0] + b[p, 1:])
        precisions.append(np.linalg.inv(R @ (cs + REG * np.eye(2)) @ R.T))
    want_sigma = np.linalg.inv(sum(precisions))
    np.testing.assert_allclose(got_sigma[0], want_sigma, rtol=1e-10)
    np.testing.assert_allclose(got_mu[0], want_sigma @ sum(P @ m for P, m in zip(precisions, means)), rtol=1e-10)


def test_gmr_matches_the_gmr_package():
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0, 10, (3, 300)), axis=1)
    data = np.stack([t, np.sin(t) + rng.normal(0, 0.1, t.shape), np.cos(0.5 * t) * t / 5], -1)
    A = np.broadcast_to(np.eye(3), (3, 1, 3, 3)).copy()
    model = TPGMM(4).fit(data, A, np.zeros((3, 1, 3)))
    params = model.to_dict()
    peer = gmr.GMM(4, priors=np.asarray(params["priors"]), means=np.asarray(params["mu"][0][0]),
                   covariances=np.asarray(params["sigma"][0][0]))
    query = np.linspace(0.5, 9.5, 25)
    mu, sigma = model.reproduce(A[0], np.zeros((1, 3)), query)
    np.testing.assert_allclose(mu, peer.predict(np.array([0]), query[:, None]), rtol=1e-8, atol=1e-10)
    for i in (0, 12, 24):
        moment = peer.condition(np.array([0]), query[i:i + 1]).to_mvn().covariance
        np.testing.assert_allclose(sigma[i], moment + REG * np.eye(2), rtol=1e-6, atol=1e-12)


def test_gripper_is_regressed_but_not_moved_by_frames():
    rng = np.random.default_rng(3)
    sigma = spd(rng, 5)
    mu = np.array([2.0, 0.1, 0.2, 0.3, 0.8])               # (t, x, y, z, g)
    model = model_from(mu[None, None], sigma[None, None])
    A, b = frames_from_poses(np.array([[0.5, -0.3]]), np.array([1.2]))
    t = np.linspace(0, 4, 5)
    moved, _ = model.reproduce(A, b, t)
    in_frame, _ = conditional(mu, sigma, t)
    np.testing.assert_allclose(moved[:, 2:], in_frame[:, 2:], rtol=1e-10)          # z and g unchanged
    c, s = np.cos(1.2), np.sin(1.2)
    np.testing.assert_allclose(moved[:, :2], in_frame[:, :2] @ np.array([[c, s], [-s, c]]) + [0.5, -0.3])


def test_ring_is_cut_into_a_gaussian_tight_across_and_loose_along():
    mu = np.array([[[0.2, 0.05, 1.0]]])                    # r, z, g
    sigma = np.diag([1e-4, 1e-3, 1e-2])[None, None]
    u = np.array([[[0.6, 0.8]]])
    out_mu, out_sigma = to_normal(mu, sigma, u)
    np.testing.assert_allclose(out_mu[0, 0], [0.12, 0.16, 0.05, 1.0])
    plane = out_sigma[0, 0, :2, :2]
    np.testing.assert_allclose(u[0, 0] @ plane @ u[0, 0], 1e-4)
    v = np.array([-0.8, 0.6])
    np.testing.assert_allclose(v @ plane @ v, 0.2**2 + 1e-4)
    np.testing.assert_allclose(out_sigma[0, 0, 2:, 2:], sigma[0, 0, 1:, 1:])


def handover(obj, hand, n=120):
    """A path from the object to 0.1 m before the hand, arriving from the object's side.

    obj : (3,) x, y, angle;  hand : (2,). Columns (t, x, y, z, g).
    """
    s = np.linspace(0, 1, n)
    end = hand + 0.1 * (obj[:2] - hand) / np.linalg.norm(obj[:2] - hand)
    w = (3 * s**2 - 2 * s**3)[:, None]
    xy = (1 - w) * obj[:2] + w * end
    return np.column_stack([5 * s, xy, 0.1 + 0.05 * np.sin(np.pi * s), (s > 0.1).astype(float)])


@pytest.fixture
def handover_demos():
    rng = np.random.default_rng(4)
    objs = np.column_stack([rng.uniform(0.3, 0.6, 6), rng.uniform(-0.4, -0.1, 6), rng.uniform(-3, 3, 6)])
    hands = np.column_stack([rng.uniform(0.2, 0.7, 6), rng.uniform(0.2, 0.5, 6)])
    data = np.stack([handover(o, h) for o, h in zip(objs, hands)])
    pos = np.stack([objs[:, :2], hands], 1)
    ang = np.column_stack([objs[:, 2], np.zeros(6)])
    return data, pos, ang


def test_ring_frame_keeps_the_distance_to_the_hand_in_new_scenes(handover_demos):
    data, pos, ang = handover_demos
    A, b = frames_from_poses(pos[:5], ang[:5])
    ring = TPGMM(8).fit(data[:5], A, b, oriented=np.array([True, False]))
    oriented = TPGMM(8).fit(data[:5], A, b)
    A_new, b_new = frames_from_poses(pos[5], ang[5])
    t = data[5, :, 0]
    errors = {}
    for name, model in (("ring", ring), ("oriented", oriented)):
        mu, _ = model.reproduce(A_new, b_new, t)
        errors[name] = abs(np.linalg.norm(mu[-1, :2] - pos[5, 1]) - 0.1)
    assert errors["ring"] < 0.01
    assert errors["ring"] < errors["oriented"]
