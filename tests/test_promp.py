"""InteractionProMP: conditioning (eq 4.2 vs eq 2.20-2.21), mixture, partial observation, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from tpinfer import (
    DegenerateInputError,
    Demonstration,
    Frame,
    InsufficientDataError,
    NonFiniteError,
    NotFittedError,
    ParameterError,
    ShapeError,
    TPInferError,
)
from tpinfer.promp import InteractionProMP, condition_weights


def min_jerk(T: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, T)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def interaction(rng: np.random.Generator, pattern: int = 0, T: int = 200, D: int = 3) -> Demonstration:
    """A human reaches a random goal; the robot's goal depends linearly on it (map set by ``pattern``)."""
    s, mj = np.linspace(0.0, 1.0, T), min_jerk(T)
    start = np.full(D, 0.4) + 0.01 * rng.standard_normal(D)
    goal = np.full(D, 0.1) + 0.05 * rng.standard_normal(D)
    goal[0] += 0.5 * pattern  # the two patterns are far apart in the human's movement
    human = start + mj[:, None] * (goal - start)
    r_start = np.zeros(D)
    if pattern == 0:
        r_goal = goal + 0.1
    else:
        r_goal = np.full(D, 0.3) - 1.5 * (goal - goal.mean())  # a different, mirrored relation
    bump = np.zeros(D)
    bump[-1] = 0.1
    robot = r_start + mj[:, None] * (r_goal - r_start) + np.sin(np.pi * s)[:, None] * bump
    frames = {"human": Frame(np.eye(D), start)}
    gripper = (s > 0.5).astype(float)
    return Demonstration(human, robot, frames, gripper)


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


@pytest.fixture(scope="module")
def demos():
    rng = np.random.default_rng(3)
    return [interaction(rng) for _ in range(9)]


def test_small_form_equals_eq_4_2_big_form():
    rng = np.random.default_rng(0)
    n, m = 8, 30
    a = rng.standard_normal((n, n))
    cov = a @ a.T + 0.1 * np.eye(n)
    mean = rng.standard_normal(n)
    H = rng.standard_normal((m, n))
    obs = rng.standard_normal(m)
    s2 = 0.05
    mu, sig = condition_weights(mean, cov, H, obs, s2)
    # eq 4.2 literally: invert the (m, m) matrix Σ_D + H Σ_w Hᵀ
    k = cov @ H.T @ np.linalg.inv(s2 * np.eye(m) + H @ cov @ H.T)
    np.testing.assert_allclose(mu, mean + k @ (obs - H @ mean), rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(sig, cov - k @ H @ cov, rtol=1e-9, atol=1e-10)


def test_prediction_equals_closed_form_gaussian_conditioning():
    """Model's robot mean and covariance = eq 2.20-2.21 on the joint Gaussian of [weights, observation]."""
    rng = np.random.default_rng(1)
    T, D, B, s2 = 12, 2, 4, 1e-3
    train = [interaction(rng, T=T, D=D) for _ in range(5)]
    model = InteractionProMP(n_basis=B, obs_noise=s2, cov_reg=1e-3).fit(train)
    test = interaction(rng, T=T, D=D)
    pred = model.predict(test.human)

    phi = model.basis(np.linspace(0.0, 1.0, T))
    n_w = 2 * D * B
    H = np.zeros((T * D, n_w))
    for d in range(D):  # observation y = vec_d(human) = H w
        H[d * T:(d + 1) * T, d * B:(d + 1) * B] = phi
    mu_w, cov_w = model.weight_mean_[0], model.weight_cov_[0]
    # joint Gaussian over [w, y] and eq 2.20-2.21, solved with plain numpy
    s_yy = H @ cov_w @ H.T + s2 * np.eye(T * D)
    s_wy = cov_w @ H.T
    y = test.human.T.reshape(-1)
    mu_post = mu_w + s_wy @ np.linalg.solve(s_yy, y - H @ mu_w)
    cov_post = cov_w - s_wy @ np.linalg.solve(s_yy, s_wy.T)
    w_r = mu_post[D * B:].reshape(D, B)
    np.testing.assert_allclose(pred.robot, phi @ w_r.T, atol=1e-9)
    c_rr = cov_post[D * B:, D * B:].reshape(D, B, D, B)
    expect_cov = np.einsum("tb,dbec,tc->tde", phi, c_rr, phi)
    np.testing.assert_allclose(pred.robot_cov, expect_cov, atol=1e-10)
    # and the posterior is tighter than the prior
    prior_cov = np.einsum("tb,dbec,tc->tde", phi, cov_w[D * B:, D * B:].reshape(D, B, D, B), phi)
    assert np.all(np.trace(pred.robot_cov, axis1=1, axis2=2) < np.trace(prior_cov, axis1=1, axis2=2))


def test_retrieves_training_and_predicts_held_out(demos):
    model = InteractionProMP().fit(demos)
    pred = model.predict(demos[4].human)  # Test 1: a training demonstration
    assert rmse(pred.robot, demos[4].robot) < 0.003
    rng = np.random.default_rng(11)
    errs, base = [], []
    for _ in range(5):  # Test 2: held-out demonstrations
        t = interaction(rng)
        errs.append(rmse(model.predict(t.human).robot, t.robot))
        base.append(rmse(model.robot_mean_, t.robot))
    assert np.median(errs) < 0.2 * np.median(base)
    assert pred.frames == {}
    np.testing.assert_array_equal(pred.gripper, np.mean([d.gripper for d in demos], axis=0) >= 0.5)
    evals = np.linalg.eigvalsh(pred.robot_cov)
    assert np.all(evals > 0)


def test_mixture_of_two_beats_single_on_two_patterns():
    rng = np.random.default_rng(5)
    train = [interaction(rng, pattern=i % 2) for i in range(18)]
    test = [interaction(rng, pattern=i % 2) for i in range(8)]
    k1 = InteractionProMP(n_components=1).fit(train)
    k2 = InteractionProMP(n_components=2, random_state=np.random.default_rng(0)).fit(train)
    e1 = np.mean([rmse(k1.predict(t.human).robot, t.robot) for t in test])
    e2 = np.mean([rmse(k2.predict(t.human).robot, t.robot) for t in test])
    assert e2 < 0.5 * e1, (e1, e2)
    # the mixture separates the two patterns in training
    labels = k2.responsibilities_.argmax(axis=1)
    assert len(set(labels[0::2])) == 1 and len(set(labels[1::2])) == 1 and labels[0] != labels[1]
    resp = k2.predict(test[0].human).info["responsibilities"]
    assert resp.shape == (2,) and resp.max() > 0.99


def test_mixture_is_deterministic_for_a_seed():
    rng = np.random.default_rng(6)
    train = [interaction(rng, pattern=i % 2) for i in range(10)]
    a = InteractionProMP(n_components=2, random_state=7).fit(train)
    b = InteractionProMP(n_components=2, random_state=7).fit(train)
    np.testing.assert_array_equal(a.weight_mean_, b.weight_mean_)


@pytest.mark.parametrize("D", [2, 3])
def test_works_in_2d_and_3d(D):
    rng = np.random.default_rng(D)
    train = [interaction(rng, D=D) for _ in range(9)]
    t = interaction(rng, D=D)
    pred = InteractionProMP().fit(train).predict(t.human)
    assert pred.robot.shape == (200, D) and pred.robot_cov.shape == (200, D, D)
    assert rmse(pred.robot, t.robot) < 0.02


def test_partial_observation_conditions_on_observed_steps_only(demos):
    model = InteractionProMP().fit(demos)
    rng = np.random.default_rng(12)
    t = interaction(rng)
    part = t.human[:120]
    pred = model.predict(part, phase=119 / 199)
    assert pred.robot.shape == (200, 3) and pred.info["n_observed"] == 120
    # a different continuation of the human movement does not change the prediction
    other = t.human.copy()
    other[120:] += 0.2
    np.testing.assert_allclose(model.predict(other[:120], phase=119 / 199).robot, pred.robot)
    # the observed part still carries the information: better than the training mean
    assert rmse(pred.robot, t.robot) < 0.5 * rmse(model.robot_mean_, t.robot)
    # the predicted human completes the observed part
    assert rmse(pred.info["human"][:120], part) < 0.003
    auto = model.predict(part, phase="auto")
    assert abs(auto.info["phase"] - 119 / 199) < 0.05


@pytest.mark.parametrize("D", [2, 3])
def test_partial_posterior_by_one_factorisation_equals_the_explicit_inverse(D):
    """The partial observation's lean posterior (Cholesky factor, robot block by the triangular
    inverse) gives the explicit inverse's means, step covariances and component likelihoods."""
    rng = np.random.default_rng(20 + D)
    train = [interaction(rng, pattern=i % 2, D=D) for i in range(12)]
    model = InteractionProMP(n_components=2, random_state=0).fit(train)
    y = interaction(rng, pattern=1, D=D).human[:90]
    phi_o = model.basis(np.linspace(0.0, 0.45, y.shape[0]))
    gram = phi_o.T @ phi_o
    u = (phi_o.T @ y).T.reshape(-1) / model.obs_noise
    lean, full = model._factorise(gram), model._precompute(phi_o, gram)
    for a, b in zip(lean, full, strict=True):
        np.testing.assert_allclose(a.mean(u), b.mean(u), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(a.robot_cov, b.robot_cov, rtol=1e-9, atol=1e-14)
        assert a.logdet == pytest.approx(b.logdet, rel=1e-12)
        r = rng.normal(size=u.shape[0])
        np.testing.assert_allclose(a.human_gram(r), b.human_gram(r), rtol=1e-12)
        assert a.human_quad(r) == pytest.approx(b.human_quad(r), rel=1e-10)
    yy, m = float(np.sum(y * y)), y.size
    np.testing.assert_allclose(model._log_likelihoods(lean, u, yy, m), model._log_likelihoods(full, u, yy, m),
                               rtol=1e-10)


def test_bad_inputs_raise_typed_errors(demos):
    for bad in (0.0, -1e-5, float("nan"), "x"):
        with pytest.raises(ParameterError, match="obs_noise"):
            InteractionProMP(obs_noise=bad)
    with pytest.raises(ParameterError, match="n_basis"):
        InteractionProMP(n_basis=1)
    with pytest.raises(ParameterError, match="n_basis"):
        InteractionProMP(n_basis=201).fit(demos)
    with pytest.raises(ParameterError):
        InteractionProMP(cov_reg=0.0)
    with pytest.raises(ParameterError, match="random_state"):
        InteractionProMP(random_state="seed")
    with pytest.raises(NotFittedError):
        InteractionProMP().predict(demos[0].human)
    with pytest.raises(InsufficientDataError):
        InteractionProMP().fit(demos[:1])
    with pytest.raises(InsufficientDataError):
        InteractionProMP(n_components=4).fit(demos[:3])
    same = [Demonstration(demos[0].human, demos[0].robot, demos[0].frames) for _ in range(4)]
    with pytest.raises(DegenerateInputError):
        InteractionProMP(n_components=2).fit(same)
    model = InteractionProMP().fit(demos)
    with pytest.raises(ShapeError, match="D in"):
        model.predict(demos[0].human[:, :2])
    with pytest.raises(ShapeError, match="phase"):
        model.predict(demos[0].human[:150])
    nan = demos[0].human.copy()
    nan[3, 1] = np.nan
    with pytest.raises(NonFiniteError):
        model.predict(nan)
    for bad in (0.0, 1.5, "later"):
        with pytest.raises(ParameterError, match="phase"):
            model.predict(demos[0].human[:50], phase=bad)
    with pytest.raises(ShapeError):
        model.predict(demos[0].human, known_frames=[1, 2])
    with pytest.raises(TPInferError):
        condition_weights(np.zeros(2), np.eye(2), np.ones((3, 2)), np.zeros(3), 0.0)


def test_bench_methods_reports_its_figures():
    from scenarios.bench.methods import bench_methods

    figs = bench_methods(quick=True)  # raises if the small form and eq 4.2 disagree
    for key in ("promp_fit_ms", "promp_predict_ms", "dmp_fit_ms", "dmp_predict_ms", "tp_em_predict_ms",
                "tp_ml_predict_ms", "tp_auto_fit_ms", "tp_auto_predict_ms", "tp_partial_predict_ms"):
        assert np.isfinite(figs[key]) and figs[key] > 0
