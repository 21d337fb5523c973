"""The robot's plan takes nothing of the test episode but the human's movement: its duration is the method's or
the training mean, never the test demonstration's; no step of it is faster than the training demonstrations'
peak speed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import scenarios.episode.execute
from scenarios import episode
from scenarios.episode.online import online_fields
from scenarios.episode.plan import peak_speed, plan_duration, speed_limited, training_peak_speed
from scenarios.layout.instance import instance_of
from scenarios.methods import make_method
from sim.types import EpisodeResult
from tpinfer import Demonstration, Prediction


def _with_robot_duration(demo: Demonstration, seconds: float) -> Demonstration:
    """The same demonstration, its robot movement's real duration changed alone."""
    inst = replace(instance_of(demo), robot_duration=seconds)
    return Demonstration(demo.human, demo.robot, dict(demo.frames), demo.gripper, demo.duration,
                         {**demo.meta, "instance": inst})


@pytest.fixture
def captured(monkeypatch):
    plans = []

    def fake_execute(task, demo, plan, video=None, observers=(), **kw):
        plans.append(plan)
        return EpisodeResult(predicates={"ok": True}, success=True, failure=None, ee_trajectory=np.asarray(plan.points),
                             ee_times=np.asarray(plan.times), sim_time_s=1.0, wall_time_s=0.0, physics_steps=1,
                             warnings=0, info={})

    monkeypatch.setattr(scenarios.episode.execute, "execute_with_video", fake_execute)
    return plans


@pytest.mark.parametrize("method", ["tp-planar", "promp", "mean"])
def test_changing_the_test_demonstrations_robot_duration_alone_gives_the_same_plan(captured, method):
    task = episode.resolve_task("cuppile")
    train, test = episode.episode_split(task, 2, 4, "test2", 0)
    bound = make_method(method, task, seed=1).fit(train)
    known = episode.known_frames(task, test)
    own = instance_of(test).robot_duration
    fields = [episode.offline_fields(task, bound, train, t, known) for t in (test, _with_robot_duration(test, 3 * own))]
    a, b = captured
    assert np.array_equal(a.times, b.times) and np.array_equal(a.points, b.points)
    mean = np.mean([instance_of(d).robot_duration for d in train])
    assert fields[0]["robot_duration_s"] == fields[1]["robot_duration_s"] >= mean - 1e-12
    assert fields[0]["robot_duration_source"] in ("mean", "pace")
    assert fields[1]["demo_robot_duration_s"] == pytest.approx(3 * own) != fields[1]["robot_duration_s"]
    assert fields[0]["jerk"] == fields[1]["jerk"]  # the plan's jerk, over the plan's duration


def test_a_method_may_time_its_own_plan_and_the_oracle_keeps_the_demonstrations():
    task = episode.resolve_task("drink")
    train, test = episode.episode_split(task, 1, 2, "test2", 0)
    pred = Prediction(test.robot.copy(), np.zeros((200, 3, 3)), {}, test.gripper.copy(), info={"robot_duration_s": 4.5})
    assert plan_duration(pred, train) == (4.5, "method")
    for bad in (0.0, -1.0, float("nan"), "soon"):
        pred.info["robot_duration_s"] = bad
        assert plan_duration(pred, train)[1] in ("mean", "pace")
    oracle = make_method("oracle").fit(train).predict(test, {})
    assert plan_duration(oracle, train) == (instance_of(test).robot_duration, "method")


def test_a_plan_needs_a_positive_duration():
    task = episode.resolve_task("cuppile")
    demo = episode.demonstrations(task, 1, 0)[0]
    with pytest.raises(episode.TPInferError, match="duration"):
        task.robot_plan(demo.robot, demo.gripper, demo, 0.0)
    plan = task.robot_plan(demo.robot, demo.gripper, demo, 7.0)
    assert plan.times[-1] == pytest.approx(7.0) and task.oracle_plan(demo).times[-1] == pytest.approx(
        instance_of(demo).robot_duration)


def test_a_plan_never_runs_faster_than_the_demonstrations_pace():
    """A predicted path twice the training paths' length gets twice their pace's duration; a short one the mean."""
    task = episode.resolve_task("cuppile")
    train, test = episode.episode_split(task, 1, 2, "test2", 0)
    mean = np.mean([instance_of(d).robot_duration for d in train])
    start = test.robot[:1]
    long = Prediction(start + 2.0 * (test.robot - start), np.zeros((200, 3, 3)), {}, test.gripper.copy())
    short = Prediction(start + 0.5 * (test.robot - start), np.zeros((200, 3, 3)), {}, test.gripper.copy())
    d_long, src_long = plan_duration(long, train)
    assert src_long == "pace" and d_long > 1.8 * mean
    assert plan_duration(short, train) == (pytest.approx(mean), "mean")


def _plan(points, duration):
    from sim.types import RobotPlan
    points = np.asarray(points, dtype=float)
    return RobotPlan(times=np.linspace(0.0, duration, len(points)), points=points, gripper=np.zeros(len(points)))


def test_the_speed_limit_stretches_only_the_steps_faster_than_training_and_keeps_the_points():
    pts = np.zeros((5, 3))
    pts[:, 0] = [0.0, 0.1, 0.2, 0.8, 0.9]  # the step 0.2 -> 0.8 m jumps
    plan = _plan(pts, 4.0)  # 1 s a step: 0.1, 0.1, 0.6, 0.1 m/s
    limited, added = speed_limited(plan, 0.2)
    assert np.diff(limited.times).tolist() == pytest.approx([1.0, 1.0, 3.0, 1.0])
    assert added == pytest.approx(2.0) and limited.times[-1] == pytest.approx(6.0)
    assert np.array_equal(limited.points, plan.points) and np.array_equal(limited.gripper, plan.gripper)
    same, zero = speed_limited(plan, 0.6)
    assert same is plan and zero == 0.0
    unlimited, none = speed_limited(plan, None)
    assert unlimited is plan and none == 0.0


def test_the_training_peak_speed_is_the_fastest_demonstrations_at_their_own_durations():
    task = episode.resolve_task("cuppile")
    train, _ = episode.episode_split(task, 2, 4, "test2", 0)
    speeds = [peak_speed(d.robot, instance_of(d).robot_duration) for d in train]
    assert training_peak_speed(train) == max(speeds)
    assert 0.2 < max(speeds) < 0.5  # a human-like robot movement [m/s]
    slow = [_with_robot_duration(d, 2 * instance_of(d).robot_duration) for d in train]
    assert training_peak_speed(slow) == pytest.approx(max(speeds) / 2)


def test_the_record_carries_the_plans_duration_after_the_speed_limit(captured):
    task = episode.resolve_task("cuppile")
    train, test = episode.episode_split(task, 2, 4, "test2", 0)
    bound = make_method("tp-planar", task, seed=1).fit(train)
    fields = episode.offline_fields(task, bound, train, test, episode.known_frames(task, test))
    (plan,) = captured
    assert fields["robot_duration_s"] == pytest.approx(plan.times[-1])
    assert fields["plan_slowed_s"] >= 0.0
    steps = np.linalg.norm(np.diff(plan.points, axis=0), axis=1) / np.diff(plan.times)
    assert steps.max() <= training_peak_speed(train) * (1 + 1e-9)


def test_an_online_plan_blended_from_later_predictions_keeps_the_speed_limit(captured):
    task = episode.resolve_task("cuppile")
    train, test = episode.episode_split(task, 2, 4, "test2", 0)
    bound = make_method("tp-planar", task, seed=1).fit(train)
    fields = online_fields(task, bound, train, test, episode.known_frames(task, test), 0.7, 2.0)
    (plan,) = captured
    assert fields["predictions"] > 1 and fields["plan_slowed_s"] >= 0.0
    moving = np.diff(plan.times) > 0
    steps = np.linalg.norm(np.diff(plan.points, axis=0), axis=1)[moving] / np.diff(plan.times)[moving]
    assert steps.max() <= training_peak_speed(train) * (1 + 1e-9)
