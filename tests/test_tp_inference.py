"""TP-inference (thesis ch. 3): inference by weighted Procrustes (§3.3), retrieval by product (§3.4)."""

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tpinfer import (
    Demonstration,
    Frame,
    MeanTrajectory,
    NotARotationError,
    NotFittedError,
    TPInference,
    UnknownFrameError,
    procrustes,
    rmse,
)
from tpinfer.gaussians import gaussian_product
from tpinfer.tp_inference import retrieve

T = 200
TIME = np.linspace(0.0, 1.0, T)
FIRST = TIME < 0.5  # first half of the movement


def curve(k, D, shift=0.0):
    c = np.stack([0.3 * np.sin(np.pi * TIME * k), 0.2 * np.sin(2 * np.pi * TIME) + 0.1 * TIME,
                  0.15 * TIME**2], axis=1) + shift
    return c[:, :D]


def rotation(rng, D, planar=False):
    if D == 3 and not planar:
        return Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    return Frame.from_yaw(rng.uniform(-np.pi, np.pi), np.zeros(D), dim=D).A


def exact_demos(rng, D, N=9, planar=False, scales=False, mirror=False):
    """Demonstrations that are exact transforms of one local movement per half.

    Human: first half the local curve ``hh`` in the human frame, second half ``ho``
    in the object frame. Robot: first half ``rr`` in the robot frame, second half
    ``ro`` in the object frame. So in each half one frame sees zero variance.
    """
    hh, ho, rr, ro = curve(1.0, D), curve(0.7, D, 0.05), curve(1.3, D, -0.02), curve(0.5, D)
    demos = []
    for n in range(N):
        fr = {}
        for name in ("human", "object", "robot"):
            A = rotation(rng, D, planar)
            if scales and name != "robot":
                A = A * rng.uniform(0.6, 1.6)
            if mirror and name != "robot":
                A = A @ np.diag([1.0] * (D - 1) + [-1.0])
            fr[name] = Frame(A, rng.normal(scale=0.5, size=D))
        human = np.where(FIRST[:, None], fr["human"].apply(hh), fr["object"].apply(ho))
        robot = np.where(FIRST[:, None], fr["robot"].apply(rr), fr["object"].apply(ro))
        demos.append(Demonstration(human, robot, fr, gripper=(TIME > 0.3 + 0.02 * n).astype(float),
                                   meta={"name": f"d{n}"}))
    return demos


def noisy_demos(rng, D, N=9, noise=0.005):
    """Realistic demonstrations: a smooth hand-over between frames, yaw-only frames, noise."""
    a = (0.5 - 0.5 * np.cos(np.pi * TIME))[:, None]
    hh, ho, rr, ro = curve(1.0, D), curve(0.7, D, 0.05), curve(1.3, D, -0.02), curve(0.5, D)
    demos = []
    for _ in range(N):
        fr = {k: Frame.from_yaw(rng.uniform(-0.5, 0.5), rng.normal(scale=0.3, size=D), dim=D)
              for k in ("human", "object", "robot")}
        human = (1 - a) * fr["human"].apply(hh) + a * fr["object"].apply(ho)
        robot = (1 - a) * fr["robot"].apply(rr) + a * fr["object"].apply(ro)
        demos.append(Demonstration(human + rng.normal(scale=noise, size=human.shape),
                                   robot + rng.normal(scale=noise, size=robot.shape), fr))
    return demos


@pytest.mark.parametrize("D", [2, 3])
def test_held_out_frames_and_movement_recovered_to_numerical_precision(D):
    rng = np.random.default_rng(10 + D)
    demos = exact_demos(rng, D)
    train, test = demos[:-1], demos[-1]  # Test 2: the test demonstration is held out
    m = TPInference(reg=1e-14).fit(train)
    inferred = m.infer_frames(test.human)
    assert set(inferred) == {"human", "object"}
    for name in ("human", "object"):
        assert inferred[name].allclose(test.frames[name], atol=1e-8), name
    p = m.predict(test.human, known_frames={"robot": test.frames["robot"]})
    np.testing.assert_allclose(p.robot, test.robot, atol=1e-8)
    assert set(p.frames) == {"human", "object", "robot"}
    assert set(p.info["inferred"]) == {"human", "object"}
    assert all(r < 1e-12 for r in p.info["residuals"].values())


def test_known_frames_are_used_not_inferred():
    rng = np.random.default_rng(20)
    demos = exact_demos(rng, 3)
    m = TPInference(reg=1e-14).fit(demos[:-1])
    test = demos[-1]
    wrong = Frame(np.eye(3), np.full(3, 9.0))
    p = m.predict(test.human, known_frames={"human": wrong, "robot": test.frames["robot"]})
    assert p.frames["human"] is wrong
    assert p.info["inferred"] == ("object",)
    assert p.frames["object"].allclose(test.frames["object"], atol=1e-8)
    # the second half of the robot movement lives in the (correct) object frame
    np.testing.assert_allclose(p.robot[~FIRST], test.robot[~FIRST], atol=1e-6)
    # a wrong robot frame moves the first half of the movement
    q = m.predict(test.human, known_frames={"robot": wrong})
    assert np.abs(q.robot[FIRST] - test.robot[FIRST]).max() > 0.1


@pytest.mark.parametrize("D", [2, 3])
def test_thesis_regularisation_blends_frames_within_the_stated_bound(D):
    """With λ = 1e-3 m² the product blends the frames; the bound, per step t:

    In the first half the robot frame r has zero raw variance, so its Gaussian is
    N(μ̂_r, λI) and μ̂_r is exactly the demonstrated point; the object frame o has
    Σ̂_o = R (C + λI) Rᵀ with raw eigenvalues c_i. Then
    μ - μ̂_r = (Σ̂_r⁻¹ + Σ̂_o⁻¹)⁻¹ Σ̂_o⁻¹ (μ̂_o - μ̂_r), whose matrix has eigenvalues
    λ / (c_i + 2λ), so
        λ/(c_max + 2λ) ||μ̂_o - μ̂_r|| <= ||μ - x_t|| <= λ/(c_min + 2λ) ||μ̂_o - μ̂_r|| <= ½ ||μ̂_o - μ̂_r||,
    and symmetrically in the second half.
    """
    rng = np.random.default_rng(30 + D)
    demos = exact_demos(rng, D)
    lam = 1e-3
    m = TPInference(reg=lam).fit(demos[:-1])
    test = demos[-1]
    p = m.predict(test.human, known_frames=test.frames)
    model = m.robot_model_
    mus, _ = model.world_gaussians(test.frames)
    err = np.linalg.norm(p.robot - test.robot, axis=1)
    gap = np.linalg.norm(mus[0] - mus[1], axis=1)
    # eigenvalues of the raw local covariance of the *other* frame at every step
    raw = np.linalg.eigvalsh(model.covs_ - lam * np.eye(D))  # (F, T, D)
    other = np.where(FIRST[:, None], raw[model.index("object")], raw[model.index("robot")])
    assert np.all(raw[model.index("robot")][FIRST] < 1e-12)
    assert np.all(raw[model.index("object")][~FIRST] < 1e-12)
    upper = lam / (other.min(axis=1) + 2 * lam) * gap
    lower = lam / (other.max(axis=1) + 2 * lam) * gap
    assert np.all(err <= upper + 1e-12)
    assert np.all(err >= lower - 1e-12)
    assert err.max() > 1e-3  # the blending is real at the thesis λ
    # with λ → 0 the same retrieval is exact
    m0 = TPInference(reg=1e-14).fit(demos[:-1])
    np.testing.assert_allclose(m0.predict(test.human, known_frames=test.frames).robot, test.robot, atol=1e-8)


@pytest.mark.parametrize("D", [2, 3])
def test_thesis_regularisation_full_pipeline_bound(D):
    """Inferred frames with the thesis λ on the exact demonstrations: a stated, empirical bound.

    Here the human model's frames are blended too, so the inferred frames are off by
    millimetres to centimetres; we state a bound of 5 cm RMSE and 10 cm at any step
    (the frames' spread is 50 cm), measured 0.4-1.5 cm RMSE.
    """
    rng = np.random.default_rng(40 + D)
    demos = exact_demos(rng, D)
    test = demos[-1]
    p = TPInference().fit(demos[:-1]).predict(test.human, known_frames={"robot": test.frames["robot"]})
    assert rmse(p.robot, test.robot) < 0.05
    assert np.linalg.norm(p.robot - test.robot, axis=1).max() < 0.10


@pytest.mark.parametrize("D", [2, 3])
def test_training_demo_with_true_frames_is_reproduced_closely(D):
    """Test 1 on realistic data (smooth hand-over between frames, 5 mm noise, frames 30 cm apart).

    The hand-over is a linear blend, which the product of Gaussians only
    approximates, so the floor is a few centimetres (measured median 5-7 cm, the
    thesis' own Test-1 RMSEs are 4.6-5.5 cm); the mean trajectory is off by ~40 cm.
    """
    rng = np.random.default_rng(50 + D)
    demos = noisy_demos(rng, D)
    tp = TPInference().fit(demos)
    tp_planar = TPInference(planar_axis="z" if D == 3 else None).fit(demos)
    mean = MeanTrajectory().fit(demos)
    ratios = []
    for d in demos:
        e_tp = rmse(tp.predict(d.human, known_frames=d.frames).robot, d.robot)
        e_mean = rmse(mean.predict(d.human).robot, d.robot)
        assert e_tp < 0.12
        assert e_tp < 0.3 * e_mean
        # inferring the frames instead of giving them (yaw-only frames: planar fit in 3-D)
        e_inf = rmse(tp_planar.predict(d.human, known_frames={"robot": d.frames["robot"]}).robot, d.robot)
        ratios.append(e_inf / e_mean)
    assert max(ratios) < 0.5
    assert np.median(ratios) < 0.3


def test_vectorised_retrieval_equals_per_step_product():
    """retrieve() = eq 3.3-3.6 step by step, for general (scaled, sheared) frames too."""
    rng = np.random.default_rng(60)
    demos = noisy_demos(rng, 3, N=5)
    m = TPInference().fit(demos)
    frames = {"robot": Frame(rng.normal(size=(3, 3)) + 2 * np.eye(3), rng.normal(size=3)),
              "object": Frame(np.diag([2.0, 0.5, 1.0]), rng.normal(size=3))}
    mean, cov = retrieve(m.robot_model_, frames)
    model = m.robot_model_
    for t in (0, 57, 199):
        mus = np.stack([frames[n].A @ model.means_[f, t] + frames[n].b for f, n in enumerate(model.frame_names_)])
        covs = np.stack([frames[n].A @ model.covs_[f, t] @ frames[n].A.T for f, n in enumerate(model.frame_names_)])
        mt, ct = gaussian_product(mus, covs)
        np.testing.assert_allclose(mean[t], mt, atol=1e-12)
        np.testing.assert_allclose(cov[t], ct, atol=1e-14)


def test_step_means_match_the_nt_point_formulation():
    """The documented equivalence: N·T weighted points vs T weighted means (rigid case)."""
    rng = np.random.default_rng(70)
    demos = noisy_demos(rng, 3)
    m = TPInference().fit(demos[:-1])
    model = m.human_model_
    f = model.index("object")
    y = demos[-1].human
    N = model.n_demos_
    X_all = model.local_[f].reshape(-1, 3)
    Y_all = np.tile(y, (N, 1))
    full = procrustes(X_all, Y_all, model.weights_[f].reshape(-1))
    short = procrustes(model.weighted_means_[f], y, model.step_weights_[f])
    np.testing.assert_allclose(full.A, short.A, atol=1e-10)
    np.testing.assert_allclose(full.b, short.b, atol=1e-10)
    np.testing.assert_allclose(m.infer_frames(y)["object"].A, short.A, atol=1e-12)
    # with scaling the N·T form shrinks the scale by the demos' spread (why the T-point form is used)
    assert procrustes(X_all, Y_all, model.weights_[f].reshape(-1), scaling=True).scale < \
        procrustes(model.weighted_means_[f], y, model.step_weights_[f], scaling=True).scale


def test_scaling_option_recovers_scaled_frames():
    rng = np.random.default_rng(80)
    demos = exact_demos(rng, 3, scales=True)
    test = demos[-1]
    with pytest.raises(NotARotationError, match="demonstration 0, frame 'human'"):
        TPInference(reg=1e-14).fit(demos[:-1]).infer_frames(test.human)
    m = TPInference(reg=1e-14, scaling=True).fit(demos[:-1])
    inferred = m.infer_frames(test.human)
    for name in ("human", "object"):
        assert inferred[name].allclose(test.frames[name], atol=1e-7)
    # given those frames, a rigid model still predicts (no inference needed)
    rigid = TPInference(reg=1e-14).fit(demos[:-1])
    p = rigid.predict(test.human, known_frames=test.frames)
    np.testing.assert_allclose(p.robot, test.robot, atol=1e-8)


def test_reflection_option_recovers_mirrored_frames():
    rng = np.random.default_rng(90)
    demos = exact_demos(rng, 3, mirror=True)
    test = demos[-1]
    with pytest.raises(NotARotationError, match="reflection=True"):
        TPInference(reg=1e-14).fit(demos[:-1]).infer_frames(test.human)
    inferred = TPInference(reg=1e-14, reflection=True).fit(demos[:-1]).infer_frames(test.human)
    assert inferred["object"].allclose(test.frames["object"], atol=1e-8)
    assert np.linalg.det(inferred["object"].A) == pytest.approx(-1.0)


def test_planar_axis_option():
    rng = np.random.default_rng(100)
    demos = exact_demos(rng, 3, planar=True)
    test = demos[-1]
    m = TPInference(reg=1e-14, planar_axis="z").fit(demos[:-1])
    inferred = m.infer_frames(test.human)
    for name in ("human", "object"):
        assert inferred[name].allclose(test.frames[name], atol=1e-8)
        np.testing.assert_allclose(inferred[name].A[2], [0, 0, 1], atol=1e-15)
    # with noise the planar fit still keeps z, the free fit tilts
    noisy = test.human + rng.normal(scale=0.01, size=test.human.shape)
    assert np.abs(m.infer_frames(noisy)["object"].A[2] - [0, 0, 1]).max() < 1e-15
    free = TPInference(reg=1e-14).fit(demos[:-1]).infer_frames(noisy)["object"]
    assert np.abs(free.A[2] - [0, 0, 1]).max() > 1e-6


def test_gripper_schedule_is_thresholded_training_mean():
    rng = np.random.default_rng(110)
    demos = exact_demos(rng, 2)
    p = TPInference().fit(demos).predict(demos[0].human, known_frames={"robot": demos[0].frames["robot"]})
    expected = (np.mean([d.gripper for d in demos], axis=0) >= 0.5).astype(float)
    np.testing.assert_array_equal(p.gripper, expected)
    assert 0 < p.gripper.sum() < T


def test_robot_only_frame_must_be_given_and_fit_comes_first():
    rng = np.random.default_rng(120)
    demos = exact_demos(rng, 3, N=4)
    with pytest.raises(NotFittedError):
        TPInference().predict(demos[0].human)
    m = TPInference().fit(demos)
    with pytest.raises(UnknownFrameError, match="known_frames=\\{'robot'"):
        m.predict(demos[0].human)
    assert set(m.infer_frames(demos[0].human)) == {"human", "object"}  # inference needs no robot frame


def test_mean_trajectory_is_the_training_mean():
    rng = np.random.default_rng(130)
    demos = noisy_demos(rng, 3, N=6)
    mt = MeanTrajectory().fit(demos)
    p = mt.predict(demos[0].human + 5.0)  # ignores the human entirely
    R = np.stack([d.robot for d in demos])
    np.testing.assert_allclose(p.robot, R.mean(axis=0))
    np.testing.assert_allclose(p.robot_cov[50], np.cov(R[:, 50].T) + 1e-6 * np.eye(3), atol=1e-15)
    assert p.frames == {}
    with pytest.raises(NotFittedError):
        MeanTrajectory().predict(demos[0].human)


@functools.cache
def _equivariance_model(D):
    demos = noisy_demos(np.random.default_rng(140 + D), D)
    return TPInference().fit(demos[:-1]), demos[-1]


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), D=st.sampled_from([2, 3]))
def test_property_inference_is_equivariant(seed, D):
    """Moving the new human movement rigidly by G moves every inferred frame by G: F -> G ∘ F."""
    m, test = _equivariance_model(D)
    rng = np.random.default_rng(seed)
    G = Frame(rotation(rng, D), rng.normal(size=D))
    base = m.infer_frames(test.human)
    moved = m.infer_frames(G.apply(test.human))
    for name in ("human", "object"):
        assert moved[name].allclose(G.compose(base[name]), atol=1e-9)
