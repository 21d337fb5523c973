"""Metrics of thesis ch. 6: task-point error, trajectory RMSE, jerk."""

import numpy as np
import pytest

from tpinfer import NonFiniteError, ParameterError, ShapeError, event_step, jerk, rmse, task_point_error


def test_task_point_error_is_euclidean_at_the_step():
    ref = np.zeros((10, 3))
    pred = ref.copy()
    pred[-1] = [0.03, 0.04, 0.0]
    pred[4] = [0.0, 0.0, 0.01]
    assert task_point_error(pred, ref, -1) == pytest.approx(0.05)
    assert task_point_error(pred, ref, 9) == pytest.approx(0.05)
    assert task_point_error(pred, ref, 4) == pytest.approx(0.01)
    assert task_point_error(pred, ref, 0) == 0.0
    assert task_point_error(pred, ref, event_step(4 / 9, 10)) == pytest.approx(0.01)  # the event at step 4
    assert event_step(0.5, 11) == 5
    assert event_step(1.0, 200) == 199 and event_step(0.0, 200) == 0 and event_step(0.25, 201) == 50


def test_rmse_definition():
    ref = np.zeros((4, 2))
    pred = np.array([[3.0, 4.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])  # one step 5 m off
    assert rmse(pred, ref) == pytest.approx(np.sqrt(25.0 / 4.0))
    assert rmse(ref + [0.01, 0.0], ref) == pytest.approx(0.01)  # a constant offset is its RMSE
    assert rmse(ref, ref) == 0.0


def test_jerk_of_a_cubic_is_constant_and_scales_with_time():
    T, dur = 101, 2.0
    t = np.linspace(0.0, dur, T)
    x = np.stack([t**3, 0.5 * t**3, np.zeros(T)], axis=1)  # d³x/dt³ = (6, 3, 0)
    profile, rms = jerk(x, dur)
    assert profile.shape == (T - 3,)
    np.testing.assert_allclose(profile, np.hypot(6.0, 3.0), rtol=1e-6)
    assert rms == pytest.approx(np.hypot(6.0, 3.0), rel=1e-6)
    # the same samples played twice as fast: 8 times the jerk
    assert jerk(x, dur / 2)[1] == pytest.approx(8 * rms, rel=1e-9)
    # a straight line at constant speed has none; a quadratic neither
    assert jerk(np.stack([t, t], axis=1), dur)[1] == pytest.approx(0.0, abs=1e-6)
    assert jerk(np.stack([t**2, t], axis=1), dur)[1] == pytest.approx(0.0, abs=1e-6)


def test_jerk_sees_a_peak():
    T = 200
    t = np.linspace(0, 1, T)
    x = np.stack([t, np.zeros(T), np.zeros(T)], axis=1)
    x[100, 2] += 0.01  # a 1 cm glitch
    profile, _ = jerk(x, 2.0)
    assert 96 <= int(np.argmax(profile)) <= 100


def test_metric_bad_input():
    a = np.zeros((10, 3))
    with pytest.raises(ShapeError):
        rmse(a, np.zeros((9, 3)))
    with pytest.raises(ShapeError):
        task_point_error(a, np.zeros((10, 2)), 0)
    with pytest.raises(NonFiniteError):
        rmse(np.full((10, 3), np.nan), a)
    with pytest.raises(ParameterError):
        task_point_error(a, a, 10)
    with pytest.raises(ParameterError):
        task_point_error(a, a, 0.5)
    with pytest.raises(ParameterError):
        jerk(a, 0.0)
    with pytest.raises(ParameterError):
        jerk(a, np.nan)
    with pytest.raises(ShapeError):
        jerk(a[:3], 1.0)
    with pytest.raises(ParameterError):
        event_step(1.5, 200)
