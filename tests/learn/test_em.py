"""The EM's expanded Gaussian terms (tplfd.learn.gaussian.log_density, em._weighted_scatter) against
the terms computed from the differences x - mu, on points far from the origin with millimetre spreads."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from tplfd.learn.em import _weighted_scatter, e_step, init_time_based
from tplfd.learn.gaussian import log_density


@pytest.fixture(scope="module")
def points():
    rng = np.random.default_rng(0)
    P, K, N, d = 2, 3, 50, 4
    offset = np.array([5.0, 0.4, -0.3, 0.8])                       # seconds and metres from the origin
    X = offset + rng.normal(scale=[1.0, 1e-3, 1e-3, 1e-3], size=(P, N, d))
    mu = offset + rng.normal(scale=[1.0, 1e-3, 1e-3, 1e-3], size=(P, K, d))
    root = rng.normal(size=(P, K, d, d)) * np.array([1.0, 1e-3, 1e-3, 1e-3])[:, None]
    sigma = root @ np.swapaxes(root, -1, -2) + 1e-7 * np.eye(d)
    return X, mu, sigma


def test_log_density_equals_the_frames_summed_densities_of_the_differences(points):
    X, mu, sigma = points
    got = log_density(X, mu, sigma)
    want = sum(np.array([multivariate_normal(mu[p, k], sigma[p, k]).logpdf(X[p]) for k in range(mu.shape[1])])
               for p in range(X.shape[0]))                                  # (K, N), summed over the frames
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-6)


def test_weighted_scatter_equals_the_sum_of_the_differences_outer_products(points):
    X, mu, _ = points
    weights = np.random.default_rng(1).random((mu.shape[1], X.shape[1]))
    diff = X[:, None] - mu[:, :, None]                                  # (P, K, N, d)
    want = np.einsum("kn,pkni,pknj->pkij", weights, diff, diff)
    got = _weighted_scatter(X, mu, weights)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(got, np.swapaxes(got, -1, -2))


def test_e_step_responsibilities_sum_to_one_and_the_log_likelihood_is_their_normaliser(points):
    X, _, _ = points
    t = X[0, :, 0]
    mix = init_time_based([X], t, 3, 1e-6)
    resp, ll = e_step([X], mix)
    np.testing.assert_allclose(resp.sum(0), 1.0, rtol=1e-12)
    log_l = np.log(mix.priors)[:, None] + log_density(X, mix.mu[0], mix.sigma[0])
    np.testing.assert_allclose(ll, np.mean(np.log(np.exp(log_l).sum(0))), rtol=1e-12)
