"""Online interaction (--observe): the partial-observation path, its records, timing rule and replanning."""

from __future__ import annotations

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios import sweep
from scenarios.episode import online as online
from scenarios.episode.record import TIMING_KEYS
from scenarios.methods import PARTIAL_RATE_HZ, PartialObservationError, make_method
from tpinfer import TPInferError

NEW_KEYS = {"observe", "robot_start_s", "completion_time_s", "human_idle_s", "min_human_robot_distance_m",
            "robot_hold_s", "phase_estimate", "predictions"}


@pytest.mark.slow
def test_observe_one_is_the_thesis_protocol():
    a = protocol.run_episode("cuppile", 1, 2, "promp", "test2", 0).to_json()
    b = protocol.run_episode("cuppile", 1, 2, "promp", "test2", 0, observe=1.0).to_json()
    assert b["observe"] == 1.0 and a["observe"] is None
    for k in set(a) - TIMING_KEYS - {"observe"}:
        assert a[k] == b[k], k
    assert a["predicates"]["no_contact_with_human"] is True
    assert a["robot_start_s"] > 3.0  # after the human, the withdrawal and the settle


@pytest.mark.slow
def test_observe_07_starts_the_robot_early_and_finishes_sooner_without_contact():
    full = protocol.run_episode("cuppile", 1, 2, "promp", "test2", 0)
    part = protocol.run_episode("cuppile", 1, 2, "promp", "test2", 0, observe=0.7)
    assert part.failure is None and part.success and part.predicates["no_contact_with_human"]
    assert part.robot_start_s < full.robot_start_s - 2.0
    assert part.completion_time_s < full.completion_time_s - 1.0
    assert part.human_idle_s < full.human_idle_s
    assert 0.5 < part.phase_estimate < 0.9 and part.predictions == 1


def test_a_method_without_partial_observation_gives_a_clear_failure():
    r = protocol.run_episode("cuppile", 1, 2, "mean", "test2", 0, observe=0.7)
    assert not r.success and r.failure == "method cannot predict from a partial observation (observe=0.7)"
    assert r.observe == 0.7


def test_bound_method_partial_convention():
    train, test = protocol.episode_split(protocol.resolve_task("cuppile"), 1, 2, "test2", 0)
    gmm = make_method("mean").fit(train)
    assert not gmm.supports_partial
    with pytest.raises(PartialObservationError):
        gmm.predict_partial(test, test.human[:50], observe=0.5)
    pm = make_method("promp", seed=1).fit(train)
    prefix = online.human_prefix(test, 0.5 * test.duration, PARTIAL_RATE_HZ)
    pred = pm.predict_partial(test, prefix, observe=0.5)
    assert pred.robot.shape == test.robot.shape and abs(pred.info["phase"] - 0.5) < 0.15


def test_the_prefix_tells_elapsed_time_not_the_fraction():
    train, test = protocol.episode_split(protocol.resolve_task("cuppile"), 1, 2, "test2", 0)
    p = online.human_prefix(test, 1.0, 100.0)
    assert p.shape == (101, 3)
    np.testing.assert_allclose(p[0], test.human[0])


def test_hold_keeps_the_robot_out_of_the_shared_workspace_until_the_human_is_clear():
    from sim.types import RobotPlan

    t = np.linspace(0.0, 4.0, 5)
    pts = np.array([[1.0, 0, 0], [0.8, 0, 0], [0.5, 0, 0], [0.1, 0, 0], [0.0, 0, 0]])
    plan = RobotPlan(t, pts, np.zeros(5))
    human = np.zeros((3, 3))
    held, wait = online.hold_for_human(plan, human, t_obs=1.0, t_clear=6.0)
    # the first shared point (0.1 m from the hand) was due at 1 + 3 = 4 s: it waits 2 s
    assert wait == pytest.approx(2.0)
    np.testing.assert_allclose(held.times, [0, 1, 2, 5, 6])
    same, none = online.hold_for_human(plan, human, t_obs=1.0, t_clear=3.0)
    assert none == 0.0 and same is plan


def test_timed_hold_waits_only_where_the_hand_will_be_when_the_robot_gets_there():
    from sim.types import RobotPlan

    # the hand moves from x = 0 to x = 1 over 1 s..3 s (predicted), then withdraws until 3.8 s
    path = np.stack([np.linspace(0.0, 1.0, 21), np.zeros(21), np.zeros(21)], axis=1)
    hand_t, hand_p = online.predicted_hand(path, t_obs=1.0, t_end=3.0, t_clear=3.8)
    assert hand_t[0] == pytest.approx(1.0) and np.allclose(hand_p[0], 0.0) and np.allclose(hand_p[-1], [1, 0, 0])
    t = np.linspace(0.0, 4.0, 401)
    # a robot coming down to where the hand *was* (x = 0, within 0.25 m from 1 + 2 s on, when the
    # hand is at x = 1): no wait
    behind = RobotPlan(t, np.stack([np.zeros(401), np.linspace(0.5, 0.0, 401), np.zeros(401)], axis=1),
                       np.zeros(401))
    same, wait = online.hold_for_predicted_hand(behind, hand_t, hand_p, t_obs=1.0, t_clear=4.3)
    assert wait == 0.0 and same is behind
    # a robot going to the hand's last position: it may arrive only after the withdrawal + the slack
    to_end = RobotPlan(t, np.stack([np.full(401, 1.0), np.linspace(0.6, 0.0, 401), np.zeros(401)], axis=1),
                       np.zeros(401))
    held, wait = online.hold_for_predicted_hand(to_end, hand_t, hand_p, t_obs=1.0, t_clear=4.3)
    first_near = 1.0 + held.times[np.flatnonzero(np.linalg.norm(to_end.points - [1, 0, 0], axis=1) <= 0.25)[0]]
    assert wait > 0.0 and first_near >= 3.8 + online.TIMING_SLACK_S - online.WAIT_STEP_S - 1e-9
    untimed, full = online.hold_for_human(to_end, hand_p, 1.0, 4.3)
    assert wait <= full + 1e-9


def test_timed_hold_leaves_the_start_pose_alone():
    from sim.types import RobotPlan

    path = np.zeros((5, 3))
    hand_t, hand_p = online.predicted_hand(path, t_obs=1.0, t_end=2.0, t_clear=2.5)
    t = np.linspace(0.0, 2.0, 201)
    pts = np.zeros((201, 3)) + [0.2, 0.0, 0.0]  # the robot rests 0.2 m from the hand, then leaves the radius
    pts[100:, 0] = np.linspace(0.26, 1.0, 101)
    plan = RobotPlan(t, pts, np.zeros(201))
    same, wait = online.hold_for_predicted_hand(plan, hand_t, hand_p, t_obs=1.0, t_clear=3.0)
    assert wait == 0.0 and same is plan  # waiting at the start pose would keep it where it is
    assert online.hold_for_human(plan, hand_p, 1.0, 3.0)[1] > 0.0  # the untimed rule holds it there


def test_replanning_blends_smoothly_and_only_after_each_prediction():
    from sim.types import RobotPlan

    t = np.linspace(0.0, 4.0, 401)
    plan = RobotPlan(t, np.zeros((401, 3)), np.zeros(401))
    new = np.tile([0.1, 0.0, 0.0], (401, 1))
    out = online.replanned(plan, 1.0, [(2.0, new, np.ones(401))])
    x = out.points[:, 0]
    assert np.all(x[t + 1.0 < 2.0] == 0.0)  # nothing changes before the prediction exists
    assert x[-1] == pytest.approx(0.1) and np.max(np.abs(np.diff(x))) < 0.1 / 20  # no jump
    assert np.all(out.gripper[t + 1.0 >= 2.0] == 1.0) and np.all(out.gripper[t + 1.0 < 2.0] == 0.0)


def test_observe_is_checked_and_is_a_sweep_dimension():
    for bad in (0.0, 1.5, float("nan"), "x"):
        with pytest.raises(TPInferError):
            protocol.check_observe(bad)
    with pytest.raises(TPInferError):
        protocol.check_observe(0.5, replan_hz=0.0)
    specs = sweep.plan_sweep(["cuppile"], ["promp"], ["test2"], [1], [1], 0, observe=[0.7, 1.0])
    assert [s.observe for s in specs] == [0.7, 1.0]
    assert specs[0].options() == {"observe": 0.7} and specs[0].key != specs[1].key
    assert sweep.result_key({**specs[0].__dict__}) == specs[0].key


def test_cli_parses_observe_and_replan():
    from scenarios.cli import build_parser

    a = build_parser().parse_args(["run", "cuppile", "--observe", "0.7", "--replan-hz", "5"])
    assert a.observe == 0.7 and a.replan_hz == 5.0
    e = build_parser().parse_args(["eval", "--observe", "0.5,0.7,1"])
    assert e.observe == [0.5, 0.7, 1.0]


@pytest.mark.parametrize("method,tol_m", [("tp-planar", 0.02), ("tp-em", 0.02), ("tp-gmm", 0.02), ("dmp", 0.06)])
def test_methods_predict_the_whole_robot_movement_from_a_partial_one(method, tol_m):
    task = protocol.resolve_task("drink")
    train, test = protocol.episode_split(task, 1, 2, "test2", 0)
    bound = make_method(method, task).fit(train)
    assert bound.supports_partial
    known = protocol.known_frames(task, test)
    prefix = online.human_prefix(test, 0.7 * test.duration, PARTIAL_RATE_HZ)
    pred = bound.predict_partial(test, prefix, known, observe=0.7)
    assert pred.robot.shape == test.robot.shape and pred.info["human"].shape == test.human.shape
    assert abs(pred.info["phase"] - 0.7) < 0.1 and pred.info["phase_estimated"]
    idx = int(task.task_point(test))
    # measured medians at 0.7 on Drink: TP 2.6-4.4 mm, DMP-IP 24 mm (studies/partial_accuracy/partial_accuracy.py)
    assert np.linalg.norm(pred.robot[idx] - test.robot[idx]) < tol_m
