"""TP-GMM + GMR (Calinon 2016): EM, K selection, frame inference, retrieval, units, typed errors, registry."""

import numpy as np
import pytest

from tpinfer import (
    TPGMM,
    Demonstration,
    Frame,
    InsufficientDataError,
    NonFiniteError,
    NotFittedError,
    ParameterError,
    ShapeError,
    TPInferError,
    UnknownFrameError,
    gripper_schedule,
)
from tpinfer.gaussians import condition_gaussian
from tpinfer.tp_gmm import ViewData, approx_heldout_score, gmr, heldout_score, run_em, view_floors

T = 100
S = np.linspace(0.0, 1.0, T)
MJ = 10 * S**3 - 15 * S**4 + 6 * S**5  # minimum-jerk profile
#: The robot's target in the object frame, in [m] (off the origin, so the frame's yaw matters).
TARGET = np.array([0.03, 0.0, 0.1])


def reach_demos(rng, N=9, D=3, noise=0.001, scale=1.0):
    """Human and robot reach the object frame; the robot's target moves rigidly with it.

    The object's yaw points away from the human seat (plus 0.03 rad noise), so the
    human's approach seen from the object frame has a consistent shape (the yaw
    can be inferred). Positions in [m] times ``scale``.
    """
    out = []
    for n in range(N):
        seat = np.concatenate([rng.normal(scale=0.03, size=2), np.zeros(D - 2)])  # seats on the floor plane
        hb = np.array([0.0, -0.5, 0.0])[:D] + seat
        rb = np.array([0.0, 0.5, 0.0])[:D] - seat
        ob = np.array([0.0, 0.0, 0.0])[:D] + np.concatenate([rng.uniform(-0.2, 0.2, 2), np.zeros(D - 2)])
        yaw = np.arctan2(*(ob - hb)[:2][::-1]) + rng.normal(scale=0.03)
        fr = {"human": Frame.from_yaw(np.pi / 2, hb * scale, dim=D),
              "robot": Frame.from_yaw(-np.pi / 2, rb * scale, dim=D),
              "object": Frame.from_yaw(yaw, ob * scale, dim=D)}
        lift = np.sin(np.pi * S)[:, None] * np.eye(D)[-1] * 0.1
        h_end = fr["object"].apply(np.zeros(D)) / scale
        r_end = fr["object"].apply(TARGET[:D] * scale) / scale
        human = hb + MJ[:, None] * (h_end - hb) + lift
        robot = rb + MJ[:, None] * (r_end - rb) + lift
        human = (human + rng.normal(scale=noise, size=human.shape)) * scale
        robot = (robot + rng.normal(scale=noise, size=robot.shape)) * scale
        out.append(Demonstration(human, robot, fr, gripper=(S > 0.4 + 0.01 * n).astype(float)))
    return out


def known(demo, *names):
    return {n: demo.frames[n] for n in names}


# ------------------------------------------------------------------ EM
def known_components(rng, per=400):
    """Points of 3 components (phase means 0.08, 0.35, 0.85, sd 0.04: the equal phase bins start them wrong)
    in 2 views; the truth is each component's sample mean and covariance per view (known labels)."""
    comps = [(0.08, [0.0, 0.0], [0.5, 0.2]), (0.35, [0.3, -0.2], [-0.4, 0.1]), (0.85, [-0.2, 0.4], [0.0, -0.6])]
    noise = [np.diag([4e-4, 1e-4]), np.diag([1e-4, 9e-4])]
    z = [[], []]
    truth = []
    for ms, m1, g in comps:
        s = ms + 0.04 * rng.standard_normal(per)
        means, covs = [], []
        for j, (mu, gain) in enumerate(((np.array(m1), np.array(g)), (-np.array(m1), np.array(g[::-1])))):
            pts = np.column_stack([s, mu + np.outer(s - ms, gain)
                                   + rng.multivariate_normal(np.zeros(2), noise[j], size=per)])
            z[j].append(pts)
            means.append(pts.mean(axis=0))
            covs.append(np.cov(pts.T, bias=True))
        truth.append((means, covs))
    return ViewData.of(np.stack([np.concatenate(v) for v in z])), truth


def test_em_is_monotone_converges_and_recovers_known_components():
    data, truth = known_components(np.random.default_rng(1))
    res = run_em(data, 3, view_floors(data.z, 1e-4), max_iter=200, tol=1e-7, rng=np.random.default_rng(0))
    h = res.history
    assert res.converged and len(h) > 3
    assert np.all(np.diff(h) >= -1e-9 * np.abs(h[1:])), "EM lowered its (penalised) log-likelihood"
    order = np.argsort(res.state.means[0, :, 0])  # match components by their phase mean
    np.testing.assert_allclose(res.state.priors[order], 1 / 3, atol=0.02)
    for k, (means, covs) in zip(order, truth, strict=True):
        for v in range(2):
            np.testing.assert_allclose(res.state.means[v, k], means[v], atol=1e-3)
            np.testing.assert_allclose(res.state.covs[v, k], covs[v], atol=5e-5)  # entries up to 1.6e-3


def test_gmr_of_one_component_is_gaussian_conditioning():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 4))
    cov = A @ A.T + 0.1 * np.eye(4)
    mu = rng.normal(size=4)
    mean, c = gmr(np.ones(1), mu[None], cov[None], slice(1, None), S)
    for t in (0, 37, T - 1):
        m_ref, c_ref = condition_gaussian(mu, cov, np.array([0]), np.array([S[t]]))
        np.testing.assert_allclose(mean[t], m_ref, atol=1e-12)
        np.testing.assert_allclose(c[t], c_ref, atol=1e-12)


def test_approximate_heldout_score_tracks_the_exact_refit():
    demos = reach_demos(np.random.default_rng(3), N=5)
    model = TPGMM(n_components=4, planar_axis="z").fit(demos)
    from tpinfer.tp_gmm import local_data

    data = ViewData.of(local_data(demos, model.views_))
    res = run_em(data, 4, view_floors(data.z, 1e-3), max_iter=100, tol=1e-5, rng=np.random.default_rng(0))
    exact = heldout_score(data, 5, 4, 1e-3, max_iter=100, tol=1e-5, rng=np.random.default_rng(0))
    approx = approx_heldout_score(data, 5, res, 1e-3)
    train = float(res.history[-1]) / data.z.shape[1]
    assert abs(approx - exact) < 0.25 * abs(train - exact)  # much closer to the refit than the training fit


# ------------------------------------------------------------ retrieval
@pytest.fixture(scope="module")
def reach():
    rng = np.random.default_rng(4)
    train, tests = reach_demos(rng), reach_demos(rng, N=4)
    return TPGMM(planar_axis="z", n_components=11).fit(train), train, tests  # K search: tested below


def test_retrieval_with_the_true_object_frame_places_the_end_point_within_mm(reach):
    model, _, tests = reach
    for test in tests:
        p = model.predict(test.human, known(test, "human", "robot", "object"))
        assert np.linalg.norm(p.robot[-1] - test.robot[-1]) < 0.005
        assert p.robot.shape == (T, 3) and p.robot_cov.shape == (T, 3, 3) and p.gripper.shape == (T,)
        assert np.all(np.linalg.eigvalsh(p.robot_cov) > 0)


def test_inferred_object_frame_and_retrieval(reach):
    model, train, tests = reach
    for test in tests:
        p = model.predict(test.human, known(test, "human", "robot"))
        assert set(p.frames) == {"human", "robot", "object"} and p.info["inferred"] == ("object",)
        assert np.linalg.norm(p.frames["object"].b - test.frames["object"].b) < 0.01
        assert abs(p.frames["object"].yaw() - test.frames["object"].yaw()) < 0.08
        assert np.linalg.norm(p.robot[-1] - test.robot[-1]) < 0.008
        np.testing.assert_array_equal(p.gripper, gripper_schedule(train))
        assert p.frames["human"] is test.frames["human"]


def test_a_wrong_object_frame_moves_the_prediction(reach):
    """The retrieval follows the object frame (a test that can fail: not the training mean)."""
    model, _, tests = reach
    test = tests[0]
    fr = known(test, "human", "robot", "object")
    moved = dict(fr, object=Frame(fr["object"].A, fr["object"].b + np.array([0.1, 0.0, 0.0])))
    delta = model.predict(test.human, moved).robot[-1] - model.predict(test.human, fr).robot[-1]
    np.testing.assert_allclose(delta, [0.1, 0.0, 0.0], atol=0.005)


def test_two_d_data_in_pixels_scales_the_prediction():
    metres = reach_demos(np.random.default_rng(5), N=6, D=2)
    pixels = reach_demos(np.random.default_rng(5), N=6, D=2, scale=1000.0)
    test_m, test_p = reach_demos(np.random.default_rng(6), N=1, D=2), reach_demos(np.random.default_rng(6), N=1,
                                                                                     D=2, scale=1000.0)
    m = TPGMM().fit(metres[:-1])
    p = TPGMM().fit(pixels[:-1])
    assert m.n_components_ == p.n_components_
    pm = m.predict(test_m[0].human, known(test_m[0], "human", "robot"))
    pp = p.predict(test_p[0].human, known(test_p[0], "human", "robot"))
    np.testing.assert_allclose(pp.robot, 1000.0 * pm.robot, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(pp.robot_cov, 1e6 * pm.robot_cov, rtol=1e-5, atol=1e-9)
    assert np.linalg.norm(pm.robot[-1] - test_m[0].robot[-1]) < 0.02


# ---------------------------------------------------------- K selection
def segment_demos(rng, n_segments, N=6):
    """A movement through ``n_segments`` straight segments with stops (x in [m]), one frame per part.

    Each demonstration varies its timing (knots ±0.03 of the phase) and its via
    points (2 cm), so that more components stop generalising to a held-out one.
    """
    via0 = np.array([[0.0, 0.0], [0.3, 0.2], [0.0, 0.4], [0.3, 0.6], [0.0, 0.8], [0.3, 1.0], [0.0, 1.2]])
    out = []
    for _ in range(N):
        knots = np.linspace(0.0, 1.0, n_segments + 1)
        knots[1:-1] += rng.uniform(-0.03, 0.03, n_segments - 1)
        via = via0 + rng.normal(scale=0.02, size=via0.shape)
        idx = np.minimum(np.searchsorted(knots, S, side="right") - 1, n_segments - 1)
        u = (S - knots[idx]) / (knots[idx + 1] - knots[idx])
        u = 10 * u**3 - 15 * u**4 + 6 * u**5
        path = via[idx] + u[:, None] * (via[idx + 1] - via[idx])
        fr = {k: Frame.from_yaw(rng.uniform(-0.3, 0.3), rng.normal(scale=0.2, size=2), dim=2)
              for k in ("human", "robot")}
        out.append(Demonstration(fr["human"].apply(path + rng.normal(scale=0.002, size=path.shape)),
                                 fr["robot"].apply(path + rng.normal(scale=0.002, size=path.shape)), fr))
    return out


def test_k_selection_follows_the_segments_and_is_deterministic():
    kw = dict(human_frames=("human",), robot_frames=("robot",), random_state=7)
    two = TPGMM(**kw).fit(segment_demos(np.random.default_rng(8), 2))
    six = TPGMM(**kw).fit(segment_demos(np.random.default_rng(8), 6))
    assert two.n_components_ >= 2
    assert six.n_components_ > two.n_components_
    assert two.k_scores_ is not None and max(two.k_scores_, key=two.k_scores_.get) == two.n_components_
    again = TPGMM(**kw).fit(segment_demos(np.random.default_rng(8), 2))
    assert again.n_components_ == two.n_components_ and again.k_scores_ == two.k_scores_
    np.testing.assert_array_equal(again.priors_, two.priors_)
    for view in two.views_:
        np.testing.assert_array_equal(again.means_[view], two.means_[view])
        np.testing.assert_array_equal(again.covs_[view], two.covs_[view])
    test = segment_demos(np.random.default_rng(9), 2, N=1)[0]
    np.testing.assert_array_equal(again.predict(test.human, test.frames).robot,
                                  two.predict(test.human, test.frames).robot)


# --------------------------------------------------------------- errors
def test_typed_errors_for_bad_input(reach):
    model, train, tests = reach
    test = tests[0]
    with pytest.raises(InsufficientDataError):
        TPGMM().fit(train[:1])
    no_object = [Demonstration(d.human, d.robot, known(d, "human", "robot")) for d in train]
    with pytest.raises(UnknownFrameError, match="object"):
        TPGMM().fit(no_object)
    bad = test.human.copy()
    bad[5, 1] = np.nan
    with pytest.raises(NonFiniteError):
        model.predict(bad, known(test, "human", "robot"))
    with pytest.raises(ShapeError):
        model.predict(test.human[:, :2], known(test, "human", "robot"))
    with pytest.raises(ShapeError):
        model.predict(test.human[:50], known(test, "human", "robot"))
    with pytest.raises(UnknownFrameError, match="robot"):
        model.predict(test.human, known(test, "human"))
    with pytest.raises(ShapeError):
        model.predict(test.human, {"robot": "not a frame"})
    with pytest.raises(NotFittedError):
        TPGMM().predict(test.human)
    for kw in ({"reg": -1.0}, {"n_components": 0}, {"n_components": T + 1}, {"gripper_threshold": 2.0},
               {"human_frames": "human"}, {"planar_axis": "w"}, {"random_state": -3}):
        with pytest.raises(ParameterError):
            TPGMM(**kw).fit(train)
    two_d = segment_demos(np.random.default_rng(10), 2)
    with pytest.raises(ParameterError, match="planar_axis"):
        TPGMM(human_frames=("human",), robot_frames=("robot",), planar_axis="z").fit(two_d)
    for exc in (InsufficientDataError, NonFiniteError, ShapeError, UnknownFrameError, NotFittedError, ParameterError):
        assert issubclass(exc, TPInferError)


# ------------------------------------------------------------- registry
def test_tp_gmm_is_registered_with_the_task_frames_and_yaw_only_inference():
    from scenarios import methods
    from scenarios.tasks import get_task

    entry = methods.method_entry("tp-gmm")
    assert entry.help.startswith("TP-GMM + GMR (Calinon 2016)") and "chosen in fit" in entry.help
    assert entry.color == "tab:pink"
    assert entry.color not in {e.color for n, e in methods.REGISTRY.items() if n != "tp-gmm"}
    assert entry.group == "method"
    task = get_task("cuppile")
    model = methods.make_method("tp-gmm", task, seed=5).model
    assert isinstance(model, TPGMM) and model.planar_axis == "z" and model.random_state == 5
    assert tuple(model.human_frames) == ("human", "object")  # the task's facts, read as every TP method does
    assert tuple(model.robot_frames) == ("robot", "robot_cup", "object")
