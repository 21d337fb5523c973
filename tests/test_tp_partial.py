"""Frame inference from the first part of a movement (tpinfer.tp_partial, TPInference.predict(..., phase=...))."""

import numpy as np
import pytest
from test_tp_em import demo, known

from tpinfer import Frame, NonFiniteError, ParameterError, ShapeError, TPInference, TPInferenceEM, retrieve
from tpinfer.tp_partial import PRIOR_FLOOR_RAD, Prior, infer_partial_frames, mean_frame


def fitted(cls=TPInference, seed=0, **kw):
    rng = np.random.default_rng(seed)
    train = [demo(rng) for _ in range(8)]
    return cls(reg=1e-4, planar_axis="z", **kw).fit(train), rng


@pytest.mark.parametrize("frac", [0.4, 0.7, 1.0])
def test_recovers_the_frame_that_generated_the_model_mean(frac):
    """y = the model's own product mean under a frame: that frame is a fixed point and the maximum-likelihood one."""
    model, rng = fitted()
    true = {"human": Frame.from_yaw(0.2, [0.1, -0.1, 0.0]), "object": Frame.from_yaw(1.1, [0.3, 0.2, 0.05])}
    mean, _ = retrieve(model.human_model_, true)
    m = int(round(frac * (model.steps_ - 1))) + 1
    hm = model.human_model_
    near = {"human": true["human"], "object": Frame.from_yaw(1.3, [0.35, 0.15, 0.0])}
    frames, _, trace = infer_partial_frames(hm.frame_names_, hm.means_, hm.precisions_, mean[:m], near, ["object"],
                                            scaling=False, reflection=False, axis=2, max_iter=500, tol_m=1e-9,
                                            tol_rad=1e-9)
    assert trace.converged and trace.cost < 1e-6, trace
    assert np.linalg.norm(frames["object"].b - true["object"].b) < 1e-4
    assert np.abs(frames["object"].A - true["object"].A).max() < 1e-4
    # from the estimator's own start and tolerances, with its prior on the origin (the training frames':
    # spread 0.3 m here, so it only decides where the observed steps say little, at 40 %)
    frames, _, trace = model.partial_frames(mean[:m], {"human": true["human"]})
    if frac >= 0.7:
        assert np.linalg.norm(frames["object"].b - true["object"].b) < 5e-3, trace


@pytest.mark.parametrize("cls", [TPInference, TPInferenceEM])
def test_partial_prediction_returns_the_whole_movement_and_its_phase(cls):
    model, rng = fitted(cls)
    test = demo(rng)
    prefix = test.human[:120]
    pred = model.predict(prefix, known(test), phase="auto")
    assert pred.robot.shape == (model.steps_, 3) and pred.info["human"].shape == (model.steps_, 3)
    assert abs(pred.info["phase"] - 119 / 199) < 0.15 and pred.info["phase_estimated"]
    assert pred.info["n_observed"] == 120 and "object" in pred.frame_quality
    given = model.predict(prefix, known(test), phase=119 / 199)
    assert not given.info["phase_estimated"] and given.info["matched_steps"] == 120


def test_partial_prediction_input_errors_are_typed():
    model, rng = fitted()
    test = demo(rng)
    with pytest.raises(ParameterError, match="phase"):
        model.predict(test.human[:50], known(test), phase="soon")
    with pytest.raises(ParameterError, match=r"\(0, 1\]"):
        model.predict(test.human[:50], known(test), phase=1.5)
    with pytest.raises(ShapeError, match="at least 2"):
        model.predict(test.human[:1], known(test), phase=0.5)
    bad = test.human[:50].copy()
    bad[3, 1] = np.nan
    with pytest.raises(NonFiniteError):
        model.predict(bad, known(test), phase="auto")
    with pytest.raises(ParameterError, match="sample_dt"):
        model.predict(test.human[:50], known(test), phase="auto", sample_dt=-1.0)


def test_mean_frame_of_planar_rotations():
    frames = [Frame.from_yaw(a, [a, 0.0, 1.0]) for a in (-0.2, 0.1, 0.4)]
    mf = mean_frame(frames, axis=2)
    assert np.allclose(mf.A, Frame.from_yaw(0.1, [0, 0, 0]).A, atol=1e-3) and np.allclose(mf.b, [0.1, 0.0, 1.0])
    assert mf.is_rotation()


def test_the_origin_prior_holds_what_every_training_frame_shares():
    """Training object frames all at z = 0: a prefix that says little about z leaves it there."""
    rng = np.random.default_rng(3)
    train = []
    for _ in range(8):
        d = demo(rng)
        fr = dict(d.frames)
        lift = np.array([0.0, 0.0, -fr["object"].b[2]])
        fr["object"] = Frame(fr["object"].A, fr["object"].b + lift)
        train.append(type(d)(d.human + lift * np.linspace(0, 1, d.steps)[:, None] ** 4, d.robot, fr))
    model = TPInference(reg=1e-4, planar_axis="z").fit(train)
    prior = model.frame_priors_["object"]
    assert abs(prior.mean[2]) < 1e-12 and prior.precision[2, 2] > 1e4 * prior.precision[0, 0]
    test = train[0]
    m = int(round(0.5 * (model.steps_ - 1))) + 1
    pred = model.predict(test.human[:m], known(test), phase=0.5)
    assert abs(pred.frames["object"].b[2]) < 0.01


def test_the_angle_prior_is_the_training_angles_circular_spread():
    frames = [Frame.from_yaw(a, [0.0, 0.0, 0.0]) for a in (np.pi - 0.1, -np.pi + 0.1, np.pi)]  # around ±π
    prior = Prior.from_frames(frames, axis=2)
    assert abs(abs(prior.yaw_mean) - np.pi) < 1e-9
    assert prior.yaw_var == pytest.approx(np.mean(np.array([0.1, 0.1, 0.0]) ** 2) + PRIOR_FLOOR_RAD ** 2)
    assert prior.yaw_cost(np.array([prior.yaw_mean + 0.1]))[0] == pytest.approx(0.01 / prior.yaw_var)
    assert Prior.from_frames(frames).yaw_mean is None and Prior.from_frames(frames).yaw_cost(np.zeros(3)).sum() == 0


def test_tp_gmm_recovers_the_frame_that_generated_its_human_mean():
    from tpinfer import TPGMM

    rng = np.random.default_rng(0)
    train = [demo(rng) for _ in range(8)]
    model = TPGMM(planar_axis="z", n_components=4, random_state=0).fit(train)
    true = {"human": Frame.from_yaw(0.2, [0.1, -0.1, 0.0]), "object": model.mean_frames_["object"]}
    names = tuple(model.human_gmr_)
    means = np.stack([model.human_gmr_[n][0] for n in names])
    precs = np.stack([np.linalg.inv(model.human_gmr_[n][1]) for n in names])
    from tpinfer.retrieval import retrieve_arrays

    mean = retrieve_arrays(names, means, precs, true)[0]
    pred = model.predict(mean[:141], {"human": true["human"], "robot": train[0].frames["robot"]}, phase=140 / 199)
    assert np.linalg.norm(pred.frames["object"].b - true["object"].b) < 2e-3
    assert pred.robot.shape == (model.steps_, 3) and pred.info["human"].shape == (model.steps_, 3)
    with pytest.raises(ParameterError, match="phase"):
        model.predict(mean[:50], phase="eventually")


def test_yaw_cost_curve_is_least_at_the_yaw_that_generated_the_movement():
    from tpinfer.tp_partial import yaw_cost_curve

    model, _ = fitted()
    true = {"human": Frame.from_yaw(0.2, [0.1, -0.1, 0.0]), "object": Frame.from_yaw(1.1, [0.3, 0.2, 0.05])}
    mean, _ = retrieve(model.human_model_, true)
    hm = model.human_model_
    thetas = 1.1 + np.radians(np.arange(-180, 180, 15))
    costs, origins = yaw_cost_curve(hm.frame_names_, hm.means_, hm.precisions_, mean, true, "object", thetas, 2)
    assert int(np.argmin(costs)) == 12 and costs[12] < 1e-6 and costs.max() > 1.0
    assert np.linalg.norm(origins[12] - true["object"].b) < 1e-6


@pytest.mark.parametrize("seed", [100, 101, 102])
def test_3d_search_never_raises_the_objective(seed):
    """Rigid 3-D frames (no planar axis): the re-linearised step holds the precisions that turn with the
    frame, so it can overshoot; a step that would raise the data cost plus the prior is not taken. Started
    at a held-out demonstration's true frame, the search ends no worse than there (before the check it
    ended at 4-17 times the true frame's data cost, 10-24 cm away)."""
    rng = np.random.default_rng(seed)
    train, test = [demo(rng) for _ in range(8)], demo(rng)
    model = TPInference(reg=1e-4, frame_fit="likelihood").fit(train)
    hm, given = model.human_model_, known(test)
    prior = model.frame_priors_["object"]

    def objective(frames, cost):
        d = frames["object"].b - prior.mean
        return cost + float(d @ prior.precision @ d)

    true = {**given, "object": test.frames["object"]}
    _, _, at_true = infer_partial_frames(hm.frame_names_, hm.means_, hm.precisions_, test.human, true, [],
                                         scaling=False, reflection=False, axis=None)
    frames, _, trace = infer_partial_frames(hm.frame_names_, hm.means_, hm.precisions_, test.human, true, ["object"],
                                            scaling=False, reflection=False, axis=None, priors=model.frame_priors_)
    assert objective(frames, trace.cost) <= objective(true, at_true.cost) * (1 + 1e-9)
    # and the estimator, from its own starts, is no worse than the better start (the thesis' match)
    pred = model.predict(test.human, given)
    match = TPInference(reg=1e-4).fit(train).predict(test.human, given)
    _, _, at_match = infer_partial_frames(hm.frame_names_, hm.means_, hm.precisions_, test.human,
                                          {**given, "object": match.frames["object"]}, [], scaling=False,
                                          reflection=False, axis=None)
    assert objective(pred.frames, pred.info["likelihood"]["cost"]) <= objective(match.frames, at_match.cost) + 1e-6
