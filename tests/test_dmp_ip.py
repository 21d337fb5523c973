"""DMPs (eq 2.13-2.18) and DMP interaction primitives (Amor 2014)."""

from __future__ import annotations

import numpy as np
import pytest

from tpinfer import (
    Demonstration,
    Frame,
    InsufficientDataError,
    MeanTrajectory,
    NonFiniteError,
    NotFittedError,
    ParameterError,
    ShapeError,
)
from tpinfer.dmp_ip import DMP, DMPInteractionPrimitive


def interaction(rng: np.random.Generator, T: int = 200, D: int = 3) -> Demonstration:
    """Human reaches a random goal; the robot reaches a point linearly related to it, with an arc."""
    s = np.linspace(0.0, 1.0, T)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    start = np.full(D, 0.4) + 0.01 * rng.standard_normal(D)
    goal = np.full(D, 0.1) + 0.05 * rng.standard_normal(D)
    human = start + mj[:, None] * (goal - start)
    r_goal = np.full(D, 0.3) - 1.2 * (goal - 0.1)
    arc = np.zeros(D)
    arc[-1] = 0.1 + 0.5 * (goal[0] - 0.1)
    robot = mj[:, None] * r_goal + np.sin(np.pi * s)[:, None] * arc
    return Demonstration(human, robot, {"human": Frame(np.eye(D), start)}, (s > 0.6).astype(float))


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


@pytest.mark.parametrize("D", [2, 3])
def test_dmp_reproduces_its_own_demonstration(D):
    rng = np.random.default_rng(D)
    a, b = interaction(rng, D=D), interaction(rng, D=D)
    dmp = DMP().fit(a.robot)
    out = dmp.rollout()
    assert out.shape == a.robot.shape
    assert rmse(out, a.robot) < 1e-3
    assert rmse(out, b.robot) > 5e-3  # it is a's movement, not any movement
    np.testing.assert_allclose(out[0], a.robot[0], atol=1e-12)


def test_dmp_goal_is_an_attractor():
    rng = np.random.default_rng(0)
    demo = interaction(rng)
    dmp = DMP().fit(demo.human)
    new_goal = demo.human[-1] + np.array([0.05, -0.03, 0.02])
    out = dmp.rollout(goal=new_goal)
    assert np.linalg.norm(out[-1] - new_goal) < 0.01
    assert np.linalg.norm(out[-1] - demo.human[-1]) > 0.04
    assert dmp.rollout(steps=101).shape == (101, 3)


def test_dmp_ip_conditioning_equals_closed_form():
    rng = np.random.default_rng(1)
    train = [interaction(rng, T=60, D=2) for _ in range(6)]
    model = DMPInteractionPrimitive(n_basis=8).fit(train)
    test = interaction(rng, T=60, D=2)
    mu_r, cov_r = model.robot_parameters(test.human)
    # eq 2.20-2.21 with plain numpy on the stored joint Gaussian
    n_h = model.params_.shape[1] // 2
    ph = model._dmp.parameters(test.human).reshape(-1)
    m, S = model.mean_, model.cov_
    # Σ_D of the human parameters: white noise σ² on the 60 x 2 positions, through the
    # (linear) trajectory -> parameter map, found here column by column by perturbation
    cols = []
    for t in range(60):
        for d in range(2):
            y = test.human.copy()
            y[t, d] += 1.0
            cols.append(model._dmp.parameters(y).reshape(-1) - ph)
    J = np.array(cols).T
    s_d = model.obs_noise * J @ J.T
    np.testing.assert_allclose(model.param_noise_, s_d, rtol=1e-6, atol=1e-9 * np.abs(s_d).max())
    k = S[n_h:, :n_h] @ np.linalg.inv(S[:n_h, :n_h] + s_d)
    np.testing.assert_allclose(mu_r.reshape(-1), m[n_h:] + k @ (ph - m[:n_h]), rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(cov_r, S[n_h:, n_h:] - k @ S[:n_h, n_h:], rtol=1e-6, atol=1e-9)
    # and predict rolls out exactly these parameters from the training mean start
    pred = model.predict(test.human)
    rmap = model._dmp.rollout_map(60)
    B1 = mu_r.shape[1]
    expect = (rmap[:, :B1] @ mu_r.T + rmap[:, B1, None] * model.robot_start_
              + rmap[:, B1 + 1, None] * model.robot_start_velocity_)
    np.testing.assert_allclose(pred.robot, expect, atol=1e-10)
    np.testing.assert_allclose(pred.robot[0], np.mean([d.robot[0] for d in train], axis=0), atol=1e-12)


@pytest.mark.parametrize("D", [2, 3])
def test_dmp_ip_beats_the_mean_on_held_out_correlated_data(D):
    rng = np.random.default_rng(10 + D)
    train = [interaction(rng, D=D) for _ in range(9)]
    test = [interaction(rng, D=D) for _ in range(5)]
    model = DMPInteractionPrimitive().fit(train)
    mean = MeanTrajectory().fit(train)
    e_ip = np.median([rmse(model.predict(t.human).robot, t.robot) for t in test])
    e_mean = np.median([rmse(mean.predict(t.human).robot, t.robot) for t in test])
    assert e_ip < 0.3 * e_mean, (e_ip, e_mean)
    pred = model.predict(test[0].human)
    assert pred.robot_cov.shape == (200, D, D)
    assert np.all(np.linalg.eigvalsh(pred.robot_cov[1:]) > 0)
    np.testing.assert_array_equal(pred.gripper, mean.gripper_)
    assert pred.frames == {}


def test_bad_inputs_raise_typed_errors():
    rng = np.random.default_rng(2)
    train = [interaction(rng) for _ in range(4)]
    with pytest.raises(ParameterError, match="n_basis"):
        DMPInteractionPrimitive(n_basis=201).fit(train)
    with pytest.raises(ParameterError, match="n_basis"):
        DMP(n_basis=300).fit(train[0].human)
    for kw in ({"alpha_y": 0.0}, {"alpha_x": -1.0}, {"substeps": 0}, {"n_basis": 1}, {"width_factor": np.nan}):
        with pytest.raises(ParameterError):
            DMP(**kw)
    for bad in (0.0, -1.0, "a"):
        with pytest.raises(ParameterError, match="cov_reg"):
            DMPInteractionPrimitive(cov_reg=bad)
        with pytest.raises(ParameterError, match="obs_noise"):
            DMPInteractionPrimitive(obs_noise=bad)
    with pytest.raises(NotFittedError):
        DMPInteractionPrimitive().predict(train[0].human)
    with pytest.raises(NotFittedError):
        DMP().rollout()
    with pytest.raises(InsufficientDataError):
        DMPInteractionPrimitive().fit(train[:1])
    model = DMPInteractionPrimitive().fit(train)
    with pytest.raises(ShapeError):
        model.predict(train[0].human[:100])
    with pytest.raises(ShapeError):
        model.predict(train[0].human[:, :2])
    bad = train[0].human.copy()
    bad[7, 2] = np.nan
    with pytest.raises(NonFiniteError):
        model.predict(bad)


def _loop_rollout_map(dmp: DMP, T: int) -> np.ndarray:
    """The roll-out map by the substep-by-substep semi-implicit Euler loop (the former implementation)."""
    from tpinfer.dmp_ip import _forcing_rows

    ay, by, B, S = dmp._ay, dmp._by, dmp.n_basis, dmp.substeps
    n = (T - 1) * S
    h = 1.0 / n
    forcing = _forcing_rows(dmp._ax, dmp._wf, B, np.arange(n) * h)
    y, z, g = np.zeros(B + 3), np.zeros(B + 3), np.zeros(B + 3)
    y[B + 1], z[B + 2], g[B] = 1.0, 1.0, 1.0
    out = [y]
    drive = np.zeros(B + 3)
    for k in range(n):
        drive[:B] = forcing[k]
        z = z + h * (ay * (by * (g - y) - z) + drive)
        y = y + h * z
        if (k + 1) % S == 0:
            out.append(y)
    return np.array(out)


def test_linear_time_formulation_matches_the_dense_one():
    """The O(T) parameter map and roll-out equal the former T x T / per-substep versions at T = 200."""
    dmp = DMP()
    T = 200
    dense = dmp.parameters(np.eye(T)[:, :, None])[:, 0, :].T  # former: the map applied to the T x T identity
    np.testing.assert_allclose(dmp.parameter_map(T), dense, rtol=0, atol=1e-12 * np.abs(dense).max())
    np.testing.assert_allclose(dmp.rollout_map(T), _loop_rollout_map(dmp, T), rtol=0, atol=1e-14)
    y = np.random.default_rng(3).normal(size=(T, 2))
    np.testing.assert_allclose(dmp.parameter_map(T) @ y, dmp.parameters(y).T, rtol=1e-12, atol=1e-9)


def test_dmp_ip_prediction_unchanged_on_fixed_data():
    """Values computed with the former dense implementation on the same data (to 1e-9 m: the last digits
    move with the BLAS build, measured 1.4e-12 m between numpy 2.x releases)."""
    rng = np.random.default_rng(42)
    demos = [interaction(rng) for _ in range(7)]
    test = interaction(rng)
    p = DMPInteractionPrimitive().fit(demos).predict(test.human)
    robot = [[0.013722021921402964, 0.011823634147684755, 0.07125329167973966],
             [0.20476788957204195, 0.17644072206141914, 0.30258849911456387],
             [0.28701511104841604, 0.24731003492750447, 0.2864946311262252]]
    cov = [[1.2602019327956126e-07, 2.8276540110037586e-11, 2.1313592631803033e-07, 2.6624798597034934e-07],
           [1.4821364947179394e-06, 6.294191848649557e-09, 1.6800841003479626e-06, 1.929984285646012e-06],
           [2.6920343180403526e-06, 1.236589680124856e-08, 2.9221150136346e-06, 2.7417604784444125e-06]]
    params = [[-39.86817165161023, -89.9210003148202, 19.718725597787294, 0.28705553649879584],
              [-34.35289134651245, -77.4815153445653, 16.9908779333878, 0.2473448680298328],
              [-33.964816383441494, -18.661180112250022, -621.5005065708051, 0.286557080318857]]
    idx = [37, 123, 199]
    np.testing.assert_allclose(p.robot[idx], robot, rtol=0, atol=1e-9)  # [m]
    np.testing.assert_allclose(p.robot_cov[idx].reshape(3, -1)[:, [0, 1, 4, 8]], cov, rtol=0, atol=1e-12)  # [m^2]
    np.testing.assert_allclose(p.info["robot_parameters"][:, [0, 10, 29, 30]], params, rtol=1e-8)


def test_dmp_ip_fit_is_linear_in_T():
    """T = 5000 fits without a T x T matrix: well under the 1.5 GB the dense map needed."""
    import tracemalloc

    rng = np.random.default_rng(1)
    demos = [interaction(rng, T=5000) for _ in range(3)]
    tracemalloc.start()
    try:
        DMPInteractionPrimitive(substeps=2).fit(demos)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 100e6, f"peak {peak / 1e6:.0f} MB"
