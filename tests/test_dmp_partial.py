"""DMP interaction primitive from the first part of a human movement (DMPInteractionPrimitive.predict(..., phase=))."""

import numpy as np
import pytest

from scenarios.bench.methods import synthetic_demos
from tpinfer import DMPInteractionPrimitive, NonFiniteError, ParameterError, ShapeError


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(0)
    train = synthetic_demos(rng, pattern=0)
    tests = synthetic_demos(rng, n=6, pattern=0)
    return DMPInteractionPrimitive().fit(train), train, tests


def test_the_mean_human_roll_out_conditions_to_the_mean_robot_roll_out(fitted):
    """An observation equal to the roll-out of the mean human parameters leaves them (almost) there."""
    model, train, _ = fitted
    D, B1, n_h = model.dim_, model._rmap_wg.shape[1], model._n_h
    y0 = np.mean([d.human[0] for d in train], axis=0)
    human = model._rmap_wg @ model.mean_[:n_h].reshape(D, B1).T + model._rmap_start @ np.stack(
        [y0, model.human_start_velocity_])
    pred = model.predict(human[:121], phase=120 / 199)  # the first 121 of 200 steps, no resampling
    mean_robot = model._rmap_wg @ model.mean_[n_h:].reshape(D, B1).T + model._start_traj
    assert np.abs(pred.robot - mean_robot).max() < 1e-6
    assert np.abs(pred.info["human"] - human).max() < 1e-6


def test_a_partial_movement_predicts_better_than_the_mean_and_approaches_the_whole(fitted):
    model, train, tests = fitted
    mean_robot = np.mean([d.robot for d in train], axis=0)
    err = {"mean": [], "0.7": [], "1.0": []}
    for d in tests:
        err["mean"].append(np.linalg.norm(mean_robot[-1] - d.robot[-1]))
        err["0.7"].append(np.linalg.norm(model.predict(d.human[:140], phase="auto").robot[-1] - d.robot[-1]))
        err["1.0"].append(np.linalg.norm(model.predict(d.human).robot[-1] - d.robot[-1]))
    assert np.median(err["0.7"]) < 0.5 * np.median(err["mean"]), err
    assert np.median(err["1.0"]) < np.median(err["mean"]), err


def test_partial_prediction_shapes_phase_and_errors(fitted):
    model, _, tests = fitted
    d = tests[0]
    pred = model.predict(d.human[:100], phase="auto", sample_dt=0.01)
    assert pred.robot.shape == d.robot.shape and pred.robot_cov.shape == (200, 3, 3)
    assert pred.info["phase_estimated"] and 0.3 < pred.info["phase"] < 0.7 and pred.info["n_observed"] == 100
    assert np.all(np.linalg.eigvalsh(pred.robot_cov) > -1e-12)
    with pytest.raises(ParameterError, match="phase"):
        model.predict(d.human[:50], phase="later")
    with pytest.raises(ParameterError, match=r"\(0, 1\]"):
        model.predict(d.human[:50], phase=2.0)
    with pytest.raises(ShapeError):
        model.predict(d.human[:1], phase=0.5)
    bad = d.human[:50].copy()
    bad[5, 0] = np.inf
    with pytest.raises(NonFiniteError):
        model.predict(bad, phase=0.5)
