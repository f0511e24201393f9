"""TP-GMM EM: known mixtures, monotone log-likelihood, PbDlib's reproductions, persistence, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io as sio

from tplfd.errors import InputError
from tplfd.learn import TPGMM, GMMConfig, frames_from_poses

TRUE_MEANS = np.array([[1.0, 0.0, 2.0], [5.0, 3.0, -1.0], [9.0, -2.0, 0.5]])     # (t, x, y) per component
TRUE_SCALES = np.array([0.6, 0.3, 0.5])


def mixture_demos(n_demos=4, per_component=300, seed=0):
    """Demonstrations whose points are drawn from a known 3-component mixture, sorted by time."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        pts = np.concatenate([mu + rng.normal(0, s, (per_component, 3)) for mu, s in zip(TRUE_MEANS, TRUE_SCALES)])
        demos.append(pts[np.argsort(pts[:, 0])])
    return np.stack(demos)


def identity_frames(n_demos, n_frames, dim):
    A = np.broadcast_to(np.eye(dim), (n_demos, n_frames, dim, dim)).copy()
    return A, np.zeros((n_demos, n_frames, dim))


def test_em_recovers_a_known_mixture():
    data = mixture_demos()
    A, b = identity_frames(len(data), 1, 3)
    model = TPGMM(3).fit(data, A, b)
    mu = model.to_dict()["mu"][0][0]
    order = np.argsort(np.asarray(mu)[:, 0])
    np.testing.assert_allclose(np.asarray(mu)[order], TRUE_MEANS, atol=0.06)
    sigma = np.asarray(model.to_dict()["sigma"][0][0])[order]
    np.testing.assert_allclose(np.sqrt(np.diagonal(sigma, axis1=1, axis2=2)),
                               np.repeat(TRUE_SCALES[:, None], 3, 1), rtol=0.08)
    np.testing.assert_allclose(model.to_dict()["priors"], 1 / 3, atol=0.01)
    assert model.report.converged


def test_auto_picks_the_true_number_of_components_by_bic():
    data = mixture_demos(per_component=150)
    A, b = identity_frames(len(data), 1, 3)
    model = TPGMM(config=GMMConfig(n_components="auto", auto_range=(1, 6))).fit(data, A, b)
    assert model.n_components == 3
    assert {2, 3, 4} <= set(model.report.bic)                  # the minimum was bracketed
    assert model.n_components == min(model.report.bic, key=model.report.bic.get)


@pytest.mark.parametrize("reg", [1e-5, 1e-8])
def test_log_likelihood_never_decreases(reg):
    data = mixture_demos(seed=3)
    A, b = identity_frames(len(data), 2, 3)
    A[:, 1, 1:, 1:] = [[0.0, -2.0], [0.5, 0.0]]           # a scaled, rotated second frame
    b[:, 1, 1:] = [0.3, -0.7]
    model = TPGMM(4, reg=reg).fit(data, A, b)
    assert model.report.n_steps > 6
    assert np.all(np.diff(model.report.log_likelihood) >= -1e-10)


def test_projection_uses_the_inverse_of_a_scaled_reflected_frame():
    """A point p seen from (A, b) is A^-1 (p - b): with A = diag(1, 2, -0.5) the means follow."""
    data = mixture_demos(n_demos=2)
    A, b = identity_frames(2, 1, 3)
    A[:, 0] = np.diag([1.0, 2.0, -0.5])
    b[:, 0] = [0.0, 1.0, 1.0]
    mu = np.asarray(TPGMM(3).fit(data, A, b).to_dict()["mu"][0][0])
    seen = (TRUE_MEANS - [0.0, 1.0, 1.0]) / [1.0, 2.0, -0.5]
    np.testing.assert_allclose(mu[np.argsort(mu[:, 0])], seen, atol=0.06)


def test_many_frames_do_not_underflow():
    """100 copies of one frame: each point's likelihood is below 1e-400, which is 0.0 in floats."""
    data = mixture_demos(n_demos=2, per_component=100)
    data[..., 1:] *= 100.0                                # low densities
    A, b = identity_frames(2, 100, 3)
    model = TPGMM(3).fit(data, A, b)
    ll = model.report.log_likelihood
    assert np.all(np.isfinite(ll)) and np.exp(ll[-1]) == 0.0
    assert np.all(np.diff(ll) >= -1e-10)
    mu_many = np.asarray(model.to_dict()["mu"][0])
    np.testing.assert_allclose(mu_many[0], mu_many[-1])   # the frames agree


def _pbdlib(path):
    m = sio.loadmat(path / "Data02.mat", simplify_cells=True)
    data = np.stack([s["Data0"].T for s in m["s"]])
    data[..., 0] *= 0.1                                   # PbDlib's demo_TPGMR01 time scaling
    A = np.stack([[p["A"] for p in s["p"]] for s in m["s"]])
    b = np.stack([[p["b"] for p in s["p"]] for s in m["s"]])
    tp = sio.loadmat(path / "taskParams.mat", simplify_cells=True)["taskParams"]
    A_new = np.stack([[p["A"] for p in s["p"]] for s in tp])
    b_new = np.stack([[p["b"] for p in s["p"]] for s in tp])
    return data, A, b, np.concatenate([A, A_new]), np.concatenate([b, b_new])


@pytest.mark.parametrize("k, em_steps", [(3, 6), (5, 16), (8, 99)])
def test_reproduces_pbdlib_reference(pbdlib_data, k, em_steps):
    data, A, b, A_all, b_all = _pbdlib(pbdlib_data)
    paper = GMMConfig(n_components=k, reg=1e-4, fusion="gaussian")     # PbDlib's product, eqs. 17-18
    model = TPGMM(config=paper).fit(data, A, b)
    assert model.report.n_steps == em_steps
    for n in range(8):
        reference = np.loadtxt(pbdlib_data / "reference" / f"repro_K{k}_{n + 1}.csv", delimiter=",")
        mu, sigma = model.reproduce(A_all[n], b_all[n], data[0, :, 0])
        np.testing.assert_allclose(mu, reference, atol=1e-3)
        assert np.all(np.linalg.eigvalsh(sigma) > 0)


def test_round_trip_through_json():
    data = mixture_demos(n_demos=3, per_component=80)
    A, b = identity_frames(3, 2, 3)
    A[:, 1], b[:, 1] = frames_from_poses(np.array([0.2, 0.1]), np.array(0.4), n_dims=2)
    model = TPGMM(3).fit(data, A, b, oriented=np.array([True, False]))
    restored = TPGMM.from_dict(json.loads(json.dumps(model.to_dict())))
    t = np.linspace(0, 10, 50)
    for got, want in zip(restored.reproduce(A[0], b[0], t), model.reproduce(A[0], b[0], t)):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert restored.report.n_steps == model.report.n_steps
    with pytest.raises(InputError, match="malformed"):
        TPGMM.from_dict({"format": 1, "priors": [1.0]})


@pytest.mark.parametrize("mutate, match", [
    (lambda d, A, b: (np.where(np.arange(d.size).reshape(d.shape) == 7, np.nan, d), A, b), "data has a NaN"),
    (lambda d, A, b: (d[:1], A[:1], b[:1]), "at least 2 demonstrations"),
    (lambda d, A, b: (d, A[:, :, :2, :2], b), "A must have shape"),
    (lambda d, A, b: (d, A, b[:, :, :2]), "b must have shape"),
    (lambda d, A, b: (d, np.where(np.eye(3, dtype=bool) & (np.arange(3) == 2), 0.0, A), b), "singular"),
    (lambda d, A, b: (d, A, b + 1.0), "must not move time"),
])
def test_bad_input_names_the_argument(mutate, match):
    data = mixture_demos(n_demos=2, per_component=30)
    A, b = identity_frames(2, 1, 3)
    with pytest.raises(InputError, match=match):
        TPGMM(2).fit(*mutate(data, A, b))


def test_bad_oriented_and_unfitted_model():
    data = mixture_demos(n_demos=2, per_component=30)
    A, b = identity_frames(2, 2, 3)
    with pytest.raises(InputError, match="oriented must be a bool array of shape"):
        TPGMM(2).fit(data, A, b, oriented=np.array([1, 0]))
    with pytest.raises(InputError, match="not fitted"):
        TPGMM(2).reproduce(A[0], b[0], np.zeros(3))
    with pytest.raises(InputError, match="n_components"):
        TPGMM(0)
    with pytest.raises(InputError, match="too many"):
        TPGMM(500).fit(data, A, b)


def test_fit_reports_progress_per_em_step():
    data = mixture_demos(n_demos=2, per_component=40)
    A, b = identity_frames(2, 1, 3)
    calls = []
    model = TPGMM(3).fit(data, A, b, progress=lambda step, total, message: calls.append(step))
    assert calls == list(range(1, model.report.n_steps + 1))


def test_auto_over_the_default_range_brackets_its_choice_with_worse_neighbours():
    from tplfd.learn.synthetic import make_task

    task = make_task(n_demos=3, n_features=1, n_irrelevant=0, n_points=100, seed=0)
    model = TPGMM("auto").fit(task.data, *task.frames())
    lo, hi = GMMConfig().auto_range
    scores, k = model.report.bic, model.n_components
    assert hi in scores and len(scores) < (hi - lo + 1) // 2          # coarse from the top, not every K
    assert k == min(scores, key=scores.get)
    assert all(scores[n] > scores[k] for n in (k - 1, k + 1) if lo <= n <= hi)
