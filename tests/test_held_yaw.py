"""Frames whose yaw is held (tpinfer.held_yaw): the yaw is the reference's plus the training offset,
the origin is fitted, bad settings are typed errors, and on Cuppile it removes the yaw failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tpinfer import Demonstration, Frame, ParameterError, TPInference, TPInferenceEM, UnknownFrameError
from tpinfer.held_yaw import yaw_of


def demos(rng: np.random.Generator, n: int = 10, steps: int = 120) -> list[Demonstration]:
    """A human and a robot moving to an object whose yaw is the human frame's + U(-0.3, 0.3)."""
    s = np.linspace(0.0, 1.0, steps)
    out = []
    for _ in range(n):
        hy = rng.uniform(-0.5, 0.5)
        fr = {"human": Frame.from_yaw(hy, rng.normal(scale=0.3, size=3)),
              "object": Frame.from_yaw(hy + rng.uniform(-0.3, 0.3), rng.normal(scale=0.3, size=3)),
              "robot": Frame.from_yaw(rng.uniform(-0.5, 0.5), rng.normal(scale=0.3, size=3))}
        a = (0.5 - 0.5 * np.cos(np.pi * s))[:, None]
        local = np.stack([0.3 * np.sin(np.pi * s), 0.2 * np.sin(2 * np.pi * s), 0.15 * s**2], axis=1)
        human = (1 - a) * fr["human"].apply(local) + a * fr["object"].apply(local + 0.05)
        robot = (1 - a) * fr["robot"].apply(local) + a * fr["object"].apply(0.5 * local)
        out.append(Demonstration(human + rng.normal(scale=0.003, size=human.shape),
                                 robot + rng.normal(scale=0.003, size=robot.shape), fr))
    return out


@pytest.mark.parametrize("frame_fit", ["match", "likelihood"])
def test_held_frame_has_the_reference_yaw_plus_the_training_offset_and_a_fitted_origin(frame_fit):
    data = demos(np.random.default_rng(3))
    train, test = data[:9], data[9]
    known = {k: test.frames[k] for k in ("human", "robot")}
    model = TPInference(planar_axis="z", frame_fit=frame_fit, held_yaw={"object": "human"}).fit(train)
    rel = [yaw_of(d.frames["object"].A, 2) - yaw_of(d.frames["human"].A, 2) for d in train]
    offset = math.atan2(np.mean(np.sin(rel)), np.mean(np.cos(rel)))
    pred = model.predict(test.human, known_frames=known)
    theta = yaw_of(test.frames["human"].A, 2) + offset
    assert pred.info["held_yaw"]["object"] == pytest.approx(theta, abs=1e-12)
    assert yaw_of(pred.frames["object"].A, 2) == pytest.approx(theta, abs=1e-12)
    # the origin is fitted at that yaw: near the truth, and not the free fit's origin
    true_b = test.frames["object"].b
    assert np.linalg.norm(pred.frames["object"].b - true_b) < 0.03
    free = TPInference(planar_axis="z", frame_fit=frame_fit).fit(train).predict(test.human, known_frames=known)
    assert "held_yaw" not in free.info
    assert not np.allclose(free.frames["object"].b, pred.frames["object"].b)


def test_held_yaw_on_a_partial_movement_and_with_em():
    data = demos(np.random.default_rng(4))
    train, test = data[:9], data[9]
    known = {k: test.frames[k] for k in ("human", "robot")}
    model = TPInferenceEM(planar_axis="z", held_yaw={"object": "human"}).fit(train)
    for pred in (model.predict(test.human, known_frames=known),
                 model.predict(test.human[:80], known_frames=known, phase="auto")):
        assert pred.info["held_yaw"]["object"] == pytest.approx(yaw_of(pred.frames["object"].A, 2), abs=1e-12)
        assert np.all(np.isfinite(pred.robot))


@pytest.mark.parametrize("kw", [{"held_yaw": {"object": "human"}},  # no planar axis
                                {"planar_axis": "z", "held_yaw": {"cup": "human"}},
                                {"planar_axis": "z", "held_yaw": {"object": "object"}},
                                {"planar_axis": "z", "held_yaw": ["object"]}])
def test_bad_held_yaw_is_a_parameter_error(kw):
    with pytest.raises(ParameterError):
        TPInference(**kw).fit(demos(np.random.default_rng(5), n=3))


def test_a_reference_missing_from_the_training_frames_is_a_typed_error():
    with pytest.raises(UnknownFrameError, match="held_yaw reference 'table'"):
        TPInference(planar_axis="z", held_yaw={"object": "table"}).fit(demos(np.random.default_rng(6), n=3))


def test_cuppile_round_cup_yaw_held_removes_the_dip_the_free_likelihood_makes():
    """Cuppile, Test 2, seed 0, position 4, demonstration 6: tp-ml's free yaw of the round cup turns the
    robot model's Gaussians and its transfer dips 7.6 cm below the demonstration's lowest point; with
    the yaw held the dip is under 1 cm."""
    from scenarios import episode as P
    from scenarios.methods import make_method
    from scenarios.tasks import get_task

    task = get_task("cuppile")
    train, test = P.episode_split(task, 4, 6, "test2", 0)
    known = P.known_frames(task, test)
    dips = []
    for held in (None, {"object": "human"}):
        bound = make_method("tp-ml", task, 0)
        bound.model.held_yaw = held
        pred = bound.fit(train).predict(test, known)
        dips.append(test.robot[:, 2].min() - pred.robot[:, 2].min())
    assert dips[0] > 0.05 and dips[1] < 0.01, dips


def test_every_yaw_only_tp_method_holds_a_yaw_symmetric_objects_yaw():
    """The round cups of Cuppile and Drink are yaw-symmetric objects (a task fact): every TP method with
    yaw-only frames holds their yaw, the 3-D thesis method cannot; Tower and Signature hold none."""
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method

    for task in ("cuppile", "drink"):
        t = resolve_task(task)
        assert t.facts.yaw_symmetric() == {"object": "human"}
        for name in ("tp-auto-rec", "tp-auto", "tp-em", "tp-ml", "tp-planar"):
            assert make_method(name, t).model.held_yaw == {"object": "human"}, (task, name)
        assert make_method("tp", t).model.held_yaw is None
    for task in ("tower", "signature"):
        assert make_method("tp-auto", resolve_task(task)).model.held_yaw is None
    assert make_method("tp-auto(held_yaw=None)", resolve_task("cuppile")).model.held_yaw is None  # a spec wins
