"""Demonstrations, predictions, time normalisation, gripper schedules."""

import numpy as np
import pytest

from tpinfer import (
    Demonstration,
    Frame,
    InsufficientDataError,
    NonFiniteError,
    Prediction,
    ShapeError,
    UnknownFrameError,
    check_demonstrations,
    gripper_schedule,
    resample,
)


def demo(T=50, D=3, **kw):
    t = np.linspace(0, 1, T)[:, None]
    return Demonstration(t * np.ones(D), 2 * t * np.ones(D), {"object": Frame.identity(D)}, **kw)


def test_resample_keeps_ends_and_is_linear():
    x = np.stack([np.linspace(0, 1, 37), np.linspace(0, 1, 37) * 2 + 1], axis=1)
    y = resample(x, 200)
    assert y.shape == (200, 2)
    np.testing.assert_allclose(y[0], x[0])
    np.testing.assert_allclose(y[-1], x[-1])
    np.testing.assert_allclose(y[:, 1], 2 * y[:, 0] + 1, atol=1e-12)  # linear stays linear
    np.testing.assert_allclose(resample(np.array([0.0, 1.0, 0.0]), 5), [0, 0.5, 1, 0.5, 0])
    for bad, err in ((np.zeros((1, 3)), ShapeError), (np.zeros((3, 3, 3)), ShapeError),
                     (np.array([0.0, np.nan]), NonFiniteError)):
        with pytest.raises(err):
            resample(bad)
    with pytest.raises(ShapeError):
        resample(x, 1)


def test_demonstration_defaults_and_resampling():
    d = demo(duration=3.0, meta={"name": "p1d2"})
    assert d.steps == 50 and d.dim == 3
    np.testing.assert_array_equal(d.gripper, 0.0)
    g = np.zeros(50)
    g[20:] = 1.0
    d = demo(gripper=g, duration=3.0)
    r = d.resampled(200)
    assert r.steps == 200 and r.duration == 3.0
    np.testing.assert_allclose(r.human[-1], d.human[-1])
    # the gripper switch stays at the same normalised time (nearest sample), within one sample
    t_switch = np.argmax(r.gripper > 0.5) / 199
    assert abs(t_switch - 20 / 49) <= 0.5 / 49 + 1e-12
    assert d.resampled(50) is d
    assert d.frame("object").allclose(Frame.identity(3))


def test_demonstration_bad_fields_name_the_demo_and_field():
    t = np.zeros((10, 3))
    fr = {"object": Frame.identity(3)}
    cases = [
        (dict(human=t, robot=t[:9], frames=fr), ShapeError, "same"),
        (dict(human=t[:, :2], robot=t[:, :2], frames=fr), ShapeError, "D = 3"),
        (dict(human=np.where(t == 0, np.nan, t), robot=t, frames=fr), NonFiniteError, "human"),
        (dict(human=t, robot=t, frames={}), ShapeError, "frames"),
        (dict(human=t, robot=t, frames={"object": np.eye(3)}), ShapeError, "frames\\['object'\\]"),
        (dict(human=t, robot=t, frames=fr, gripper=np.full(10, 2.0)), ShapeError, "gripper"),
        (dict(human=t, robot=t, frames=fr, gripper=np.zeros(9)), ShapeError, "gripper"),
        (dict(human=t, robot=t, frames=fr, duration=-1.0), ShapeError, "duration"),
        (dict(human=t[:, :1], robot=t[:, :1], frames=fr), ShapeError, "human"),
        (dict(human="abc", robot=t, frames=fr), ShapeError, "human"),
    ]
    for kw, err, match in cases:
        with pytest.raises(err, match=match) as info:
            Demonstration(**kw, meta={"name": "p3d7"})
        assert "p3d7" in str(info.value)
    d = Demonstration(t, t, fr)
    with pytest.raises(UnknownFrameError, match="no frame 'robot'; it has \\['object'\\]"):
        d.frame("robot")


def test_check_demonstrations():
    assert check_demonstrations([demo(), demo()]) == (50, 3)
    with pytest.raises(InsufficientDataError, match="at least 2"):
        check_demonstrations([demo()])
    with pytest.raises(ShapeError, match="demonstration 1: 40 steps"):
        check_demonstrations([demo(), demo(T=40)])
    with pytest.raises(ShapeError, match="demonstration 2: D = 2"):
        check_demonstrations([demo(), demo(), demo(D=2)])
    with pytest.raises(UnknownFrameError, match="demonstration 0: missing frame 'robot'"):
        check_demonstrations([demo(), demo()], frames=("robot",))
    with pytest.raises(ShapeError, match="demonstration 1: expected a tpinfer.Demonstration"):
        check_demonstrations([demo(), np.zeros((50, 3))])


def test_gripper_schedule_thresholds_the_mean():
    g = [np.r_[np.zeros(25), np.ones(25)], np.r_[np.zeros(30), np.ones(20)], np.r_[np.zeros(40), np.ones(10)]]
    demos = [demo(gripper=gi) for gi in g]
    s = gripper_schedule(demos)
    np.testing.assert_array_equal(s, np.r_[np.zeros(30), np.ones(20)])  # closed where >= 2 of 3 are
    np.testing.assert_array_equal(gripper_schedule(demos, threshold=0.1), np.r_[np.zeros(25), np.ones(25)])
    # a tie (half the demonstrations closed) counts as closed: mean >= threshold
    tie = gripper_schedule([demo(gripper=g[0]), demo(gripper=g[2])])
    np.testing.assert_array_equal(tie, np.r_[np.zeros(25), np.ones(25)])
    with pytest.raises(InsufficientDataError):
        gripper_schedule([])


def test_prediction_validates():
    p = Prediction(np.zeros((5, 2)), np.zeros((5, 2, 2)))
    np.testing.assert_array_equal(p.gripper, 0.0)
    with pytest.raises(ShapeError):
        Prediction(np.zeros((5, 2)), np.zeros((5, 3, 3)))
    with pytest.raises(NonFiniteError):
        Prediction(np.zeros((5, 2)), np.full((5, 2, 2), np.nan))
    with pytest.raises(ShapeError):
        Prediction(np.zeros((5, 2)), np.zeros((5, 2, 2)), gripper=np.zeros(4))
