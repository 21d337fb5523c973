"""TP-inference with EM re-weighting and DTW time alignment (tpinfer.tp_em, thesis §7.1)."""

from pathlib import Path

import numpy as np
import pytest

from tpinfer import Demonstration, Frame, ParameterError, TPInference, TPInferenceEM
from tpinfer.procrustes import similarity_fit
from tpinfer.tp_em import dtw_align, em_match, reference_mean

T = 200
S = np.linspace(0.0, 1.0, T)


def local_shape(s):
    return np.stack([0.3 * np.sin(np.pi * s), 0.2 * np.sin(2 * np.pi * s) + 0.05 * s, 0.08 * np.sin(np.pi * s) ** 2],
                    axis=1)


def warp(rng, amount):
    """A monotone time warp of [0, 1] (amount < 1/pi keeps it monotone)."""
    return S + rng.uniform(-amount, amount) * np.sin(np.pi * S)


def demo(rng, *, warp_amount=0.0, detour=0.0, noise=0.002):
    """Human: from its own frame to the object (blend), optionally time-warped and with a detour bump."""
    fr = {"human": Frame.from_yaw(rng.uniform(-0.3, 0.3), rng.normal(scale=0.2, size=3)),
          "robot": Frame.from_yaw(rng.uniform(-0.3, 0.3), rng.normal(scale=0.2, size=3)),
          "object": Frame.from_yaw(rng.uniform(-np.pi, np.pi), rng.normal(scale=0.3, size=3))}
    s = warp(rng, warp_amount) if warp_amount else S
    a = (0.5 - 0.5 * np.cos(np.pi * s))[:, None]
    loc = local_shape(s)
    human = (1 - a) * fr["human"].apply(loc) + a * fr["object"].apply(loc + 0.05)
    if detour:
        bump = np.exp(-0.5 * ((s - 0.8) / 0.04) ** 2)[:, None] * np.array([0.0, detour, detour])
        human = human + bump
    robot = (1 - a) * fr["robot"].apply(loc) + a * fr["object"].apply(0.5 * loc[::-1])
    return Demonstration(human + rng.normal(scale=noise, size=human.shape),
                         robot + rng.normal(scale=noise, size=robot.shape), fr)


def known(d):
    return {k: d.frames[k] for k in ("human", "robot")}


def frame_error(pred, test):
    return float(np.linalg.norm(pred.frames["object"].b - test.frames["object"].b))


def test_em_loglik_never_decreases_and_reports_convergence():
    for seed in range(6):
        rng = np.random.default_rng(seed)
        train = [demo(rng, warp_amount=0.15) for _ in range(8)]
        test = demo(rng, warp_amount=0.2, detour=0.06 * (seed % 2))
        pred = TPInferenceEM(reg=1e-3, planar_axis="z", em_max_iter=50, em_tol_m=1e-7, em_tol_rad=1e-7).fit(
            train).predict(test.human, known(test))
        em = pred.info["frames"]["object"]["em"]
        L = np.array(em["loglik"])
        assert len(L) == em["iterations"] + 1 and em["iterations"] >= 2
        assert np.all(np.diff(L) >= -1e-9 * (1 + np.abs(L[:-1]))), np.diff(L)
        assert L[-1] > L[0]
        assert 0.5 <= em["inlier"] <= 0.999 and em["kappa"] > 0


def test_em_match_monotone_on_random_matches_3d_and_mirrored():
    rng = np.random.default_rng(11)
    for trial in range(10):
        X = rng.normal(scale=0.2, size=(T, 3))
        Y = X @ Frame.from_yaw(rng.uniform(-3, 3), np.zeros(3)).A.T + 0.1
        Y[rng.random(T) < 0.2] += rng.normal(scale=0.3, size=3)  # a fifth of the points are outliers
        w = rng.random(T)
        w /= w.sum()
        refl, axis = trial % 2 == 1, None if trial < 5 else 2
        start = similarity_fit(X, Y, w, scaling=trial % 3 == 0, reflection=refl, axis=axis)
        _, trace = em_match(X, Y, w, start, scaling=trial % 3 == 0, reflection=refl, axis=axis, max_iter=30,
                            tol_m=1e-9, tol_rad=1e-9)
        L = np.array(trace.loglik)
        assert np.all(np.diff(L) >= -1e-9 * (1 + np.abs(L[:-1]))), (trial, np.diff(L))


def test_em_stops_at_the_iteration_bound():
    rng = np.random.default_rng(1)
    train = [demo(rng) for _ in range(8)]
    test = demo(rng, detour=0.08)
    model = TPInferenceEM(reg=1e-3, planar_axis="z", em_max_iter=1, em_tol_m=1e-9, em_tol_rad=1e-9).fit(train)
    em = model.predict(test.human, known(test)).info["frames"]["object"]["em"]
    assert em["iterations"] == 1 and not em["converged"]
    loose = TPInferenceEM(reg=1e-3, planar_axis="z").fit(train).predict(test.human, known(test))
    assert loose.info["frames"]["object"]["em"]["converged"]


def test_em_discounts_a_detour_the_model_does_not_have():
    errs = {"tp": [], "em": []}
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        train = [demo(rng) for _ in range(8)]
        test = demo(rng, detour=0.1)
        for key, cls in (("tp", TPInference), ("em", TPInferenceEM)):
            kw = {"align": None} if key == "em" else {}
            pred = cls(reg=1e-3, planar_axis="z", **kw).fit(train).predict(test.human, known(test))
            errs[key].append(frame_error(pred, test))
    assert np.median(errs["em"]) < 0.7 * np.median(errs["tp"]), errs


def test_dtw_alignment_matches_differently_timed_movements():
    errs = {"aligned": [], "step_by_step": []}
    for seed in range(6):
        rng = np.random.default_rng(200 + seed)
        train = [demo(rng, warp_amount=0.05) for _ in range(8)]
        test = demo(rng, warp_amount=0.28)
        for key, align in (("aligned", "dtw"), ("step_by_step", None)):
            pred = TPInferenceEM(reg=1e-3, planar_axis="z", align=align, em_max_iter=0).fit(train).predict(
                test.human, known(test))
            errs[key].append(frame_error(pred, test))
            if align:
                assert pred.info["alignment"]["max_shift_steps"] > 0
    assert np.median(errs["aligned"]) < 0.7 * np.median(errs["step_by_step"]), errs


def test_dtw_align_undoes_a_time_warp():
    ref = local_shape(S)
    rng = np.random.default_rng(4)
    observed = local_shape(np.clip(warp(rng, 0.25), 0.0, 1.0))
    aligned, shift = dtw_align(observed, ref, window=40)
    assert shift > 5
    assert np.sqrt(np.mean(np.sum((aligned - ref) ** 2, axis=1))) < 0.25 * np.sqrt(
        np.mean(np.sum((observed - ref) ** 2, axis=1)))
    same, none = dtw_align(ref, ref, window=20)
    assert none == 0 and np.allclose(same, ref)


def test_reference_mean_is_the_retrieval_mean():
    from tpinfer import retrieve

    rng = np.random.default_rng(6)
    model = TPInference(reg=1e-3).fit([demo(rng) for _ in range(6)])
    frames = {"human": Frame.from_yaw(0.3, [0.1, 0.2, 0.0]), "object": Frame.from_yaw(-1.0, [0.4, -0.1, 0.0])}
    hm = model.human_model_
    mine = reference_mean(hm.frame_names_, hm.means_, hm.precisions_, {k: (f.A, f.b) for k, f in frames.items()})
    assert np.allclose(mine, retrieve(hm, frames)[0], atol=1e-12)


def test_without_em_and_alignment_it_is_tp_inference():
    rng = np.random.default_rng(8)
    train = [demo(rng) for _ in range(8)]
    test = demo(rng, warp_amount=0.2)
    a = TPInference(reg="auto", planar_axis="z").fit(train).predict(test.human, known(test))
    b = TPInferenceEM(reg="auto", planar_axis="z", align=None, em_max_iter=0).fit(train).predict(test.human,
                                                                                                   known(test))
    assert np.array_equal(a.robot, b.robot) and np.array_equal(a.frames["object"].A, b.frames["object"].A)
    c = TPInferenceEM(reg="auto", planar_axis="z").fit(train).predict(test.human, known(test))
    assert not np.array_equal(a.robot, c.robot)
    assert c.frame_quality["object"]["residual_m"] > 0


@pytest.mark.parametrize("kw", [{"align": "dba"}, {"align_window": 0.0}, {"align_window": 2}, {"em_max_iter": -1},
                                {"em_max_iter": 2.5}, {"em_tol_m": 0.0}, {"em_tol_rad": np.nan}])
def test_bad_em_parameters(kw):
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError):
        TPInferenceEM(**kw).fit([demo(rng) for _ in range(3)])


def test_registry_tp_methods_read_the_task_facts_the_same_way():
    """Every TP preset gets its frames from the task's facts by one rule: the human model sees the movement from
    the human's seat and the object frames (no part frame), the robot model from the robot's seat, its known
    start frame (its own cup) and the object frames."""
    from scenarios.episode import resolve_task
    from scenarios.methods import make_method, method_entry

    tower, drink = resolve_task("tower"), resolve_task("drink")
    em = make_method("tp-em", tower).model
    assert isinstance(em, TPInferenceEM) and em.planar_axis == "z" and em.reg == "auto"
    for name in ("tp", "tp-planar", "tp-em", "tp-ml", "tp-auto", "tp-auto-rec"):
        model = make_method(name, tower).model
        assert tuple(model.human_frames) == ("human", "object"), name
        assert tuple(model.robot_frames) == ("robot", "robot_cup", "object"), name
        assert tuple(make_method(name, drink).model.robot_frames) == ("robot", "object"), name
    assert method_entry("tp-em").color == "tab:brown" and "EM" in method_entry("tp-em").help


def test_tower_cup_frames_in_the_robot_model_outvote_the_robot_cup_at_the_grasp():
    """Test 3 with the robot's cup moved between setups (seed 0, position 2): with the three rigidly
    linked cup frames in tp-em's robot model the product pulls the grasp away from ``robot_cup``
    (median 2.4 cm, the ``bridging`` failures of that position); with the pair's frame alone it stays
    near the cup (about 1.1 cm), as every preset does (no part frame in a model)."""
    from scenarios import episode as P
    from scenarios.methods import make_method

    tower = P.resolve_task("tower", str(Path(__file__).parents[1] / "studies/setups/varied_robot_cup_setups.json"))
    registered, with_cups = [], []
    for k in (1, 4, 7):
        train, test = P.episode_split(tower, 2, k, "test3", 0)
        known = P.known_frames(tower, test)
        grasp = int(np.flatnonzero(np.diff(test.gripper) > 0.5)[0]) + 1
        cups = tower.facts.parts()
        for out, frames in ((registered, None), (with_cups, (("human", "object", *cups),
                                                             ("robot", "robot_cup", "object", *cups)))):
            bound = make_method("tp-em", tower, 0)
            if frames is not None:
                bound.model.set_params(human_frames=frames[0], robot_frames=frames[1])
            pred = bound.fit(train).predict(test, known)
            out.append(np.linalg.norm(pred.robot[grasp] - test.robot[grasp]))
    assert np.median(registered) < 0.015 < 0.018 < np.median(with_cups), (registered, with_cups)


def test_evidence_rule_runs_the_em_estimator_and_picks_a_planar_mirror():
    rng = np.random.default_rng(12)
    F = np.diag([1.0, -1.0, 1.0])
    data = []
    for _ in range(9):
        d = demo(rng)
        fr = dict(d.frames)
        obj = fr["object"]
        mirrored = Frame(obj.A @ F, obj.b)
        a = (0.5 - 0.5 * np.cos(np.pi * S))[:, None]
        # rebuild the object part of both movements from the mirrored frame
        human = d.human + a * (mirrored.apply(local_shape(S) + 0.05) - obj.apply(local_shape(S) + 0.05))
        robot = d.robot + a * (mirrored.apply(0.5 * local_shape(S)[::-1]) - obj.apply(0.5 * local_shape(S)[::-1]))
        fr["object"] = mirrored
        data.append(Demonstration(human, robot, fr))
    model = TPInferenceEM(reg=1e-3, planar_axis="z", reflection="auto", scaling="auto").fit(data[:-1])
    c = model.similarity_choice_
    assert (c.scaling, c.reflection) == (False, True), (c.mean, c.se)
    pred = model.predict(data[-1].human, known(data[-1]))
    assert np.linalg.det(pred.frames["object"].A) < 0 and "em" in pred.info["frames"]["object"]
