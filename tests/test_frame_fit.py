"""Maximum-likelihood frames of a whole movement (TPInference(frame_fit="likelihood"), the tp-ml method)."""

import numpy as np
import pytest
from test_tp_em import demo, known
from test_tp_partial import fitted

from tpinfer import Frame, ParameterError, TPInference, TPInferenceEM, retrieve


@pytest.mark.parametrize("cls", [TPInference, TPInferenceEM])
def test_likelihood_recovers_the_frame_that_generated_the_model_mean(cls):
    """A human movement that is the model's own product mean under a frame: the likelihood finds that frame
    (a training demonstration's frame, where the origin and angle priors agree with the data)."""
    model, rng = fitted(cls, frame_fit="likelihood")
    train_frame = model.mean_frames_["object"]
    true = {"human": Frame.from_yaw(0.2, [0.1, -0.1, 0.0]), "robot": Frame.from_yaw(-0.1, [0.5, 0.1, 0.0]),
            "object": train_frame}
    human, _ = retrieve(model.human_model_, true)
    pred = model.predict(human, {k: true[k] for k in ("human", "robot")})
    assert np.linalg.norm(pred.frames["object"].b - true["object"].b) < 1e-3
    assert np.abs(pred.frames["object"].A - true["object"].A).max() < 2e-3
    assert pred.info["likelihood"]["cost"] < 1e-3 and "object" in pred.frame_quality
    # and the robot movement retrieved under it is the one under the true frames
    assert np.abs(pred.robot - retrieve(model.robot_model_, true)[0]).max() < 2e-3


def test_the_match_stays_the_default_and_the_two_estimators_differ():
    match, rng = fitted()
    lik, _ = fitted(frame_fit="likelihood")
    test = demo(rng)
    assert match.frame_fit_ == "match" and lik.frame_fit_ == "likelihood"
    a, b = match.predict(test.human, known(test)), lik.predict(test.human, known(test))
    assert "likelihood" not in a.info and "likelihood" in b.info
    assert not np.array_equal(a.frames["object"].b, b.frames["object"].b)
    # both land near the test demonstration's frame (the data determine it)
    for p in (a, b):
        assert np.linalg.norm(p.frames["object"].b - test.frames["object"].b) < 0.02


@pytest.mark.parametrize("bad", ["Auto", "ml", None, 1])
def test_bad_frame_fit_is_a_typed_error(bad):
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="frame_fit"):
        TPInference(planar_axis="z", frame_fit=bad).fit([demo(rng) for _ in range(3)])


def test_registry_tp_ml_is_tp_em_alignment_with_the_likelihood():
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method, method_entry

    tower, cuppile = resolve_task("tower"), resolve_task("cuppile")
    ml = make_method("tp-ml", tower).model
    assert isinstance(ml, TPInferenceEM) and ml.frame_fit == "likelihood" and ml.align == "dtw"
    assert tuple(ml.human_frames) == ("human", "object") and tuple(ml.robot_frames) == ("robot", "robot_cup", "object")
    assert "robot_cup" in make_method("tp-ml", cuppile).model.robot_frames
    assert make_method("tp-em", tower).model.frame_fit == "match"
    assert "likelihood" in method_entry("tp-ml").help


def test_tp_ml_on_tower_infers_the_pair_frame_itself():
    """Tower, Test 2, one position: tp-ml's object frame is the pair's (a few mm), and so is the placement.

    With a frame per cup as well (Tower's two part frames, rigidly linked to the pair's) the likelihood
    determines the three frames only together: the object frame wanders by centimetres while the
    product stays right, which is why no built-in method puts a part frame in its models.
    """
    from scenarios import episode as P
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method
    from tpinfer import metrics

    tower = resolve_task("tower")
    frame_err, task_err, cup_frames_err = [], [], []
    for k in (1, 4, 7):
        train, test = P.episode_split(tower, 1, k, "test2", 0)
        known = P.known_frames(tower, test)
        pred = make_method("tp-ml", tower, 0).fit(train).predict(test, known)
        frame_err.append(np.linalg.norm(pred.frames["object"].b - test.frames["object"].b))
        task_err.append(metrics.task_point_error(pred.robot, test.robot, int(tower.task_point(test))))
        with_cups = make_method("tp-ml", tower, 0)
        with_cups.model.set_params(human_frames=("human", "object", *tower.facts.parts()))
        pred = with_cups.fit(train).predict(test, known)
        cup_frames_err.append(np.linalg.norm(pred.frames["object"].b - test.frames["object"].b))
    assert max(frame_err) < 0.01 and np.median(task_err) < 0.006
    assert np.median(cup_frames_err) > 0.03


def test_auto_fits_from_two_demonstrations():
    rng = np.random.default_rng(0)
    m = TPInference(planar_axis="z", frame_fit="auto").fit([demo(rng) for _ in range(2)])
    assert m.frame_fit_choice_.scores.shape == (2, 2)  # two estimators, two folds of one demonstration


def _auto_on(task_name: str, position: int, k: int = 1):
    from scenarios import episode as P
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method

    task = resolve_task(task_name)
    train, test = P.episode_split(task, position, k, "test2", 0)
    known = P.known_frames(task, test)
    auto = make_method("tp-auto", task, 0).fit(train)
    return task, train, test, known, auto


@pytest.mark.parametrize(("task_name", "position", "chosen"), [("drink", 1, "match"), ("signature", 1, "likelihood")])
def test_auto_chooses_the_estimator_of_lower_leave_one_out_frame_error_both_ways(task_name, position, chosen):
    """Dev seed 0: Drink's round cup is matched better (tp-em 1.1 mm against tp-ml 2.8 mm, seeds 0-1), the
    Signature sheet's orientation found better by the likelihood (1.4 against 1.9 mm); tp-auto picks each,
    and then predicts exactly what the registered method with that estimator predicts at tp-auto's λ."""
    from scenarios.methods import make_method
    from tpinfer.tp_inference import one_se_choice

    task, train, test, known, auto = _auto_on(task_name, position)
    c = auto.model.frame_fit_choice_
    assert auto.model.frame_fit == "auto" and auto.model.frame_fit_ == c.frame_fit == chosen
    assert c.candidates == ("match", "likelihood") and c.scores.shape == (2, len(train))
    assert np.all(np.isfinite(c.scores)) and c.candidates[one_se_choice(c.scores)[0]] == chosen
    fixed = make_method("tp-ml" if chosen == "likelihood" else "tp-em", task, 0)
    if task_name == "drink":
        assert fixed.model.robot_frames == auto.model.robot_frames
    fixed.model.human_frames, fixed.model.robot_frames = auto.model.human_frames, auto.model.robot_frames
    fixed.model.reg = auto.model.reg_  # tp-auto's λ (chosen with the estimator), given
    held = auto.model.held_yaw_choice_ is None or auto.model.held_yaw_choice_["held"]
    fixed.model.set_params(align_robot=auto.model.align_robot, held_yaw_choice="fixed",
                           held_yaw=auto.model.held_yaw if held else None)  # the same alignment and held yaw
    a, b = auto.predict(test, known), fixed.fit(train).predict(test, known)
    assert np.array_equal(a.robot, b.robot)


def test_auto_scores_the_frames_not_the_held_out_movement():
    """The leave-one-out score is the retrieval's distance to the retrieval under the held-out frames:
    a held-out demonstration's own variability (common to both estimators) is left out, so on Tower the
    likelihood is told apart from the match (against the movement itself it is not: measured, dev seeds
    0-1, the match then won all 90 fits with the likelihood's task-point error 2.4 mm against 4.7)."""
    task, train, test, known, auto = _auto_on("tower", 1)
    m = auto.model
    frame_scores = m.frame_fit_choice_.scores
    movement = np.array([[m._loo_score(train, k, m.scaling_, m.reflection_, m.reg_weights_, m.reg_product_,
                                       frame_fit=ff) for k in range(len(train))] for ff in ("match", "likelihood")])
    assert np.all(frame_scores < movement)
    gap = lambda s: (s[0] - s[1]).mean() / s[1].std(ddof=1)  # noqa: E731
    assert gap(frame_scores) > 2 * gap(movement)


def test_tower_error_budget_the_yaw_of_the_pair_does_not_move_the_release():
    """studies/frame_error_budget/frame_error_budget.py on one Tower episode: with the pair's true origin the
    task-point error is the ceiling's whatever the inferred yaw (the release lies on the frame's vertical axis),
    and the inferred height is part of the error (study frame_error_budget, tp-ml's Tower error budget)."""
    import importlib.util
    from pathlib import Path

    from scenarios.tasks import get_task

    path = Path(__file__).resolve().parents[1] / "studies" / "frame_error_budget" / "frame_error_budget.py"
    spec = importlib.util.spec_from_file_location("frame_error_budget", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    b = mod.episode_budget(get_task("tower"), "tp-ml", "object", 0, 1, 1)
    assert b["|yaw error| [deg]"] > 1.0 and b["origin error in height"] > 1.0
    assert abs(b["true origin, inferred yaw"] - b["every frame true (ceiling)"]) < 1e-3
    assert abs(b["true yaw, inferred origin"] - b["error"]) < 1e-3
    assert b["inferred, true height"] < b["error"] - 0.1


@pytest.mark.parametrize("kw", [{"reg_score": "rmse"}, {"reg_score": None}, {"reg_score": "frames", "reg": 1e-4},
                                {"reg_score": "frames", "reg": "auto", "reg_product": 1e-5}])
def test_bad_reg_score_is_a_typed_error(kw):
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="reg_score"):
        TPInference(planar_axis="z", **{"reg": "auto", **kw}).fit([demo(rng) for _ in range(3)])


def test_frames_score_chooses_a_smaller_lambda_on_tower_and_a_better_task_point():
    """Tower, dev seed 0, position 1: scored by the frame inference, λ falls to the grid's bottom (the
    held-out robot movement's RMSE, about 25 mm, hides the 1-2 mm frame errors that set λ's effect at the
    task point) and tp-ml's task-point error falls (measured, seeds 0-1: 2.4 -> 1.0 mm median)."""
    from scenarios import episode as P
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method
    from tpinfer import metrics
    from tpinfer.tp_inference import FRAMES_REG_GRID

    tower = resolve_task("tower")
    errs = {"movement": [], "frames": []}
    for k in (1, 2, 3, 4):
        train, test = P.episode_split(tower, 1, k, "test2", 0)
        known = P.known_frames(tower, test)
        for score in errs:
            b = make_method("tp-ml", tower, 0)
            b.model.reg_score = score
            b.fit(train)
            m = b.model
            if score == "frames":
                assert m.reg_frame_scores_.shape == (1, len(FRAMES_REG_GRID), len(train))
                assert m.reg_ == pytest.approx(FRAMES_REG_GRID[0] * m.reg_choice_.scale)
                assert m.frame_fit_ == "likelihood" and m.frame_fit_choice_ is None
            pred = b.predict(test, known)
            errs[score].append(metrics.task_point_error(pred.robot, test.robot, int(tower.task_point(test))))
    assert np.median(errs["frames"]) < 0.6 * np.median(errs["movement"])


def test_frames_score_holds_the_yaw_in_every_fold():
    """Cuppile's tp-auto holds the cup's yaw: in the leave-one-out both estimators then infer the same
    frame, so their scores agree and the match (the simpler) is kept."""
    from scenarios import episode as P
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method

    cuppile = resolve_task("cuppile")
    train, _ = P.episode_split(cuppile, 1, 1, "test2", 0)
    m = make_method("tp-auto", cuppile, 0).fit(train).model
    assert m.reg_score == "frames" and m.held_yaw == {"object": "human"}
    s = m.reg_frame_scores_
    assert s.shape[0] == 2 and np.all(np.isfinite(s))
    np.testing.assert_allclose(s[0], s[1], rtol=1e-6, atol=1e-9)
    assert m.frame_fit_ == "match"
