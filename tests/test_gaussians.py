"""Gaussian utilities: eq 3.1, eq 3.2, product eq 3.5-3.6, conditioning eq 2.20-2.21."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from tpinfer import DegenerateInputError, NonFiniteError, ParameterError, ShapeError
from tpinfer.gaussians import condition_gaussian, gaussian_logpdf, gaussian_product, regularize_covariance


def spd(rng, D, scale=1.0):
    L = rng.normal(size=(D, D))
    return scale * (L @ L.T + 0.1 * np.eye(D))


def test_product_of_two_gaussians_equals_closed_form_1d():
    m, c = gaussian_product(np.array([[0.0], [2.0]]), np.array([[[1.0]], [[3.0]]]))
    # closed form: σ² = σ1²σ2²/(σ1²+σ2²), μ = (μ1σ2² + μ2σ1²)/(σ1²+σ2²)
    assert c[0, 0] == pytest.approx(3.0 / 4.0)
    assert m[0] == pytest.approx((0.0 * 3.0 + 2.0 * 1.0) / 4.0)


@pytest.mark.parametrize("D", [2, 3])
def test_product_of_two_gaussians_closed_form_matrix(D):
    rng = np.random.default_rng(0)
    S1, S2 = spd(rng, D), spd(rng, D)
    m1, m2 = rng.normal(size=D), rng.normal(size=D)
    m, c = gaussian_product(np.stack([m1, m2]), np.stack([S1, S2]))
    # closed form of two: Σ = Σ1 (Σ1 + Σ2)⁻¹ Σ2, μ = Σ2 (Σ1+Σ2)⁻¹ μ1 + Σ1 (Σ1+Σ2)⁻¹ μ2
    K = np.linalg.inv(S1 + S2)
    np.testing.assert_allclose(c, S1 @ K @ S2, atol=1e-12)
    np.testing.assert_allclose(m, S2 @ K @ m1 + S1 @ K @ m2, atol=1e-12)
    # the product density is proportional to N(m, c): log N1 + log N2 - log N(m, c) is constant
    xs = rng.normal(size=(5, D))
    diff = gaussian_logpdf(xs, m1, S1) + gaussian_logpdf(xs, m2, S2) - gaussian_logpdf(xs, m, c)
    np.testing.assert_allclose(diff, diff[0], atol=1e-10)


def test_product_vectorised_over_steps_matches_loop():
    rng = np.random.default_rng(1)
    P, T, D = 3, 7, 3
    means = rng.normal(size=(P, T, D))
    covs = np.stack([np.stack([spd(rng, D) for _ in range(T)]) for _ in range(P)])
    m, c = gaussian_product(means, covs)
    for t in range(T):
        mt, ct = gaussian_product(means[:, t], covs[:, t])
        np.testing.assert_allclose(m[t], mt, atol=1e-12)
        np.testing.assert_allclose(c[t], ct, atol=1e-12)


def test_product_with_singular_covariance_is_typed():
    with pytest.raises(DegenerateInputError, match="singular"):
        gaussian_product(np.zeros((2, 3)), np.zeros((2, 3, 3)))
    with pytest.raises(ShapeError):
        gaussian_product(np.zeros((2, 3)), np.zeros((2, 2, 2)))
    with pytest.raises(NonFiniteError):
        gaussian_product(np.full((2, 2), np.nan), np.stack([np.eye(2)] * 2))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), D=st.sampled_from([2, 3]))
def test_logpdf_matches_scipy(seed, D):
    rng = np.random.default_rng(seed)
    S, mu, x = spd(rng, D), rng.normal(size=D), rng.normal(size=(4, D))
    np.testing.assert_allclose(gaussian_logpdf(x, mu, S), multivariate_normal(mu, S).logpdf(x), rtol=1e-10)


def test_logpdf_broadcasts_and_rejects_non_pd():
    rng = np.random.default_rng(2)
    covs = np.stack([spd(rng, 3) for _ in range(5)])
    means = rng.normal(size=(5, 3))
    x = rng.normal(size=(4, 5, 3))
    out = gaussian_logpdf(x, means, covs)
    assert out.shape == (4, 5)
    assert out[2, 3] == pytest.approx(multivariate_normal(means[3], covs[3]).logpdf(x[2, 3]))
    with pytest.raises(ParameterError, match="positive definite"):
        gaussian_logpdf(x[0, 0], means[0], -np.eye(3))
    with pytest.raises(ShapeError):
        gaussian_logpdf(x[0, 0], means[0], np.eye(2))


def test_regularisation_eq_3_1():
    rng = np.random.default_rng(3)
    V = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    C = V @ np.diag([4.0, 1.0, 0.0]) @ V.T  # rank 2: singular
    full = regularize_covariance(C, reg=1e-3)
    np.testing.assert_allclose(full, C + 1e-3 * np.eye(3), atol=1e-12)
    assert np.linalg.eigvalsh(full).min() == pytest.approx(1e-3)
    top1 = regularize_covariance(C, n_keep=1, reg=1e-3)
    np.testing.assert_allclose(top1, 4.0 * np.outer(V[:, 0], V[:, 0]) + 1e-3 * np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(top1)), [1e-3, 1e-3, 4.001], atol=1e-12)
    batch = regularize_covariance(np.stack([C, 2 * C]), n_keep=2, reg=0.0)
    np.testing.assert_allclose(batch[1], 2 * C, atol=1e-12)


def test_regularisation_bad_parameters():
    for kw in ({"reg": -1.0}, {"reg": np.nan}, {"n_keep": 0}, {"n_keep": 4}):
        with pytest.raises(ParameterError):
            regularize_covariance(np.eye(3), **kw)
    with pytest.raises(ShapeError):
        regularize_covariance(np.ones((3, 2)))
    with pytest.raises(NonFiniteError):
        regularize_covariance(np.full((3, 3), np.inf))


def test_conditioning_eq_2_20_2_21():
    rng = np.random.default_rng(4)
    S = spd(rng, 4)
    mu = rng.normal(size=4)
    obs_idx = np.array([3, 1])
    obs = np.array([0.5, -0.2])
    m, c = condition_gaussian(mu, S, obs_idx, obs)
    u = np.array([0, 2])
    Suo, Soo = S[np.ix_(u, obs_idx)], S[np.ix_(obs_idx, obs_idx)]
    np.testing.assert_allclose(m, mu[u] + Suo @ np.linalg.solve(Soo, obs - mu[obs_idx]), atol=1e-12)
    np.testing.assert_allclose(c, S[np.ix_(u, u)] - Suo @ np.linalg.solve(Soo, Suo.T), atol=1e-12)
    # observation noise: scalar, vector of variances and matrix agree
    a = condition_gaussian(mu, S, obs_idx, obs, 0.3)
    b = condition_gaussian(mu, S, obs_idx, obs, np.array([0.3, 0.3]))
    d = condition_gaussian(mu, S, obs_idx, obs, 0.3 * np.eye(2))
    np.testing.assert_allclose(a[0], b[0])
    np.testing.assert_allclose(a[1], d[1])
    assert np.trace(a[1]) > np.trace(c)  # noisier observation, less certain


def test_conditioning_bad_input():
    S = np.eye(3)
    with pytest.raises(DegenerateInputError):
        condition_gaussian(np.zeros(3), np.zeros((3, 3)), [0], [1.0])
    with pytest.raises(ShapeError):
        condition_gaussian(np.zeros(3), S, [5], [1.0])
    with pytest.raises(ShapeError):
        condition_gaussian(np.zeros(3), S, [0, 0], [1.0, 1.0])
    with pytest.raises(ShapeError):
        condition_gaussian(np.zeros(3), S, [0], [1.0], np.eye(3))
    with pytest.raises(NonFiniteError):
        condition_gaussian(np.zeros(3), S, [0], [np.nan])
