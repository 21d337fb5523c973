"""The Test 1 / Test 2 protocol: splits, seeds, one episode -> a result dict (fake task and physics)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import scenarios.episode.execute
from scenarios import episode as protocol
from scenarios.tasks import REGISTRY as _REGISTRY
from scenarios.tasks import Task
from sim.types import EpisodeResult, HumanReplay, RobotPlan, SceneSpec
from tpinfer import Demonstration, Frame

T = 200


def _s_curve(a, b, steps=T):
    s = np.linspace(0.0, 1.0, steps)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    return a[None, :] + s[:, None] * (b - a)[None, :]


class FakeTask(Task):
    """A cup placed by the human at a random spot; the robot must put its cup on top of it."""

    name = "fake_line"
    n_positions = 2
    n_demos = 9

    def generate(self, position, rng):
        centre = np.array([0.5, -0.1 + 0.2 * (position - 1), 0.0])
        human_f = Frame(np.eye(3), [0.0, 0.0, 0.0])
        robot_f = Frame.from_yaw(np.pi, [1.0, 0.0, 0.0])
        demos = []
        for k in range(1, self.n_demos + 1):
            cup = centre + np.array([*rng.uniform(-0.12, 0.12, 2), 0.0])
            yaw = float(rng.uniform(-0.4, 0.4))
            obj = Frame.from_yaw(yaw, cup)
            human = _s_curve(np.array([0.1, 0.0, 0.1]), cup + [0.0, 0.0, 0.05])
            human[:, 2] += 0.08 * np.sin(np.linspace(0, np.pi, T))
            robot = _s_curve(np.array([0.9, 0.0, 0.15]), cup + [0.0, 0.0, 0.09])
            robot[:, 2] += 0.1 * np.sin(np.linspace(0, np.pi, T))
            gripper = np.r_[np.ones(150), np.zeros(T - 150)]
            demos.append(Demonstration(human, robot, {"human": human_f, "robot": robot_f, "object": obj},
                                       gripper, duration=2.0,
                                       meta={"position": position, "demo": k, "robot_duration": 2.5}))
        return demos

    def scene(self, demo):
        return SceneSpec(robot_base=(1.0, 0.0, 0.0), robot_yaw=np.pi)

    def human_replay(self, demo):
        return HumanReplay(times=np.linspace(0, 2.0, T), points=demo.human)

    def robot_plan(self, robot, gripper, demo, duration):
        return RobotPlan(times=np.linspace(0, duration, len(robot)), points=robot, gripper=gripper)

    def task_point(self, demo):
        return T - 1

    def predicates(self, demo):
        return {"on_top": lambda ep: True}


@pytest.fixture
def fake_task(monkeypatch):
    """Register FakeTask for one test only (other test files list the real tasks)."""
    import scenarios.tasks  # noqa: F401  (the real tasks first)

    monkeypatch.setitem(_REGISTRY, FakeTask.name, FakeTask)
    monkeypatch.setenv("TPINFER_SIM_IN_PROCESS", "1")  # the fake task and physics exist in this process only
    return FakeTask


pytestmark = pytest.mark.usefixtures("fake_task")


def fake_execute(task, demo, plan, video=None, observers=(), **kw):
    """Physics stand-in: the cup stays on when the final point is within 2 cm of the true one."""
    robot = np.asarray(plan.points)
    if np.linalg.norm(robot[-1, :2]) > 1.2:
        from tpinfer import ParameterError

        raise ParameterError("unreachable target: beyond the arm's reach")
    err = float(np.linalg.norm(robot[-1] - demo.robot[-1]))
    ok = err < 0.02
    if video:
        with open(video, "wb") as fh:
            fh.write(b"fake video")
    return EpisodeResult(predicates={"on_top": ok, "upright": True}, success=ok, failure=None,
                         ee_trajectory=robot + 0.001, ee_times=np.linspace(0, 2.5, len(robot)),
                         sim_time_s=3.5, wall_time_s=0.01, physics_steps=1750, warnings=0,
                         info={})


@pytest.fixture
def fake_physics(monkeypatch, fake_task):
    monkeypatch.setattr(scenarios.episode.execute, "execute_with_video", fake_execute)


DESIGN_KEYS = {"task", "position", "demo", "method", "protocol", "seed", "success", "predicates",
               "task_error_m", "rmse_m", "jerk", "sim_time_s", "wall_time_s", "failure"}


def test_split_test1_keeps_all_nine_test2_leaves_one_out():
    demos = protocol.demonstrations("fake_line", 1, seed=3)
    train1, test1 = protocol.split(demos, 4, "test1")
    train2, test2 = protocol.split(demos, 4, "test2")
    assert len(train1) == 9 and any(d is test1 for d in train1)
    assert len(train2) == 8 and all(d is not test2 for d in train2)
    assert test1 is test2 is demos[3]
    with pytest.raises(protocol.EpisodeSpecError):
        protocol.split(demos, 10, "test1")
    with pytest.raises(protocol.EpisodeSpecError):
        protocol.split(demos, 1, "test3")


def test_demonstrations_depend_on_seed_task_position_only():
    a = protocol.demonstrations("fake_line", 1, seed=3)
    protocol.clear_demo_cache()
    b = protocol.demonstrations("fake_line", 1, seed=3)
    c = protocol.demonstrations("fake_line", 1, seed=4)
    d = protocol.demonstrations("fake_line", 2, seed=3)
    assert all(np.array_equal(x.robot, y.robot) for x, y in zip(a, b, strict=True))
    assert not np.allclose(a[0].robot, c[0].robot)
    assert not np.allclose(a[0].robot, d[0].robot)


def test_seeds_are_stable_and_distinct():
    s = protocol.episode_seed(0, "cuppile", 1, 2, "test1", "tp")
    assert s == protocol.episode_seed(0, "cuppile", 1, 2, "test1", "tp")
    others = {protocol.episode_seed(0, "cuppile", 1, 2, "test2", "tp"),
              protocol.episode_seed(0, "cuppile", 1, 3, "test1", "tp"),
              protocol.episode_seed(1, "cuppile", 1, 2, "test1", "tp"),
              protocol.episode_seed(0, "cuppile", 1, 2, "test1", "promp")}
    assert s not in others and len(others) == 4
    # pinned values: stable across processes, PYTHONHASHSEED and versions (sha256 -> SeedSequence);
    # changing them changes every published result
    assert protocol.stable_seed("x", 1) == 2157118045792183051
    assert s == 2625907589186284175
    assert 0 <= s < 2**63


def test_oracle_succeeds_and_mean_fails(fake_physics):
    oracle = [protocol.run_episode("fake_line", 1, k, "oracle", "test2", 0) for k in (1, 2, 3)]
    mean = [protocol.run_episode("fake_line", 1, k, "mean", "test2", 0) for k in (1, 2, 3)]
    assert all(r["success"] and r["task_error_m"] == 0.0 and r["rmse_m"] == 0.0 for r in oracle)
    assert sum(r["success"] for r in mean) <= 1
    assert all(r["task_error_m"] > 0.0 for r in mean)


def test_tp_inference_uses_the_human_movement(fake_physics):
    tp = [protocol.run_episode("fake_line", 1, k, "tp", "test1", 0) for k in range(1, 10)]
    mean = [protocol.run_episode("fake_line", 1, k, "mean", "test1", 0) for k in range(1, 10)]
    e_tp = np.median([r["task_error_m"] for r in tp])
    e_mean = np.median([r["task_error_m"] for r in mean])
    assert e_tp < 0.5 * e_mean, (e_tp, e_mean)
    assert all(r["success"] == (r["task_error_m"] < 0.02) for r in tp + mean)


def test_result_has_the_design_keys_and_is_json(fake_physics):
    r = protocol.run_episode("fake_line", 2, 5, "mean", "test1", 11)
    assert DESIGN_KEYS <= set(r)
    assert (r["task"], r["position"], r["demo"], r["method"], r["protocol"], r["seed"]) == \
        ("fake_line", 2, 5, "mean", "test1", 11)
    assert isinstance(r["success"], bool) and r["predicates"] == {"on_top": r["success"], "upright": True}
    assert r["failure"] is None and r["sim_time_s"] == 3.5
    assert r["tracking_rmse_m"] == pytest.approx(np.sqrt(3) * 0.001)
    assert r["method_fit_s"] >= 0 and r["method_predict_s"] >= 0
    json.dumps(r.to_json(), allow_nan=False)
    assert protocol.EpisodeRecord.from_json(json.loads(json.dumps(r.to_json()))) == r


def test_same_seed_same_result(fake_physics):
    a = protocol.run_episode("fake_line", 1, 2, "tp", "test2", 5)
    b = protocol.run_episode("fake_line", 1, 2, "tp", "test2", 5)
    strip = lambda r: {k: v for k, v in r.items() if k not in protocol.TIMING_KEYS}  # noqa: E731
    assert strip(a) == strip(b)


class Exploding:
    def fit(self, demos):
        return self

    def predict(self, human):
        raise RuntimeError("my method broke")


class FarAway:
    def fit(self, demos):
        return self

    def predict(self, human):
        return human + np.array([5.0, 0.0, 0.0])


def test_method_exception_and_unreachable_target_are_failures(fake_physics):
    r = protocol.run_episode("fake_line", 1, 1, f"{__name__}:Exploding", "test2", 0)
    assert r["success"] is False
    assert r["failure"].startswith("method predict failed: RuntimeError: my method broke")
    r = protocol.run_episode("fake_line", 1, 1, f"{__name__}:FarAway", "test2", 0)
    assert r["success"] is False and r["failure"].startswith("planning failed")
    assert r["rmse_m"] > 1.0


def test_bad_episode_numbers_raise():
    for pos, demo, proto in [(0, 1, "test1"), (3, 1, "test1"), (1, 10, "test1"), (1, 1, "t1")]:
        with pytest.raises(protocol.EpisodeSpecError):
            protocol.run_episode("fake_line", pos, demo, "mean", proto, 0)


def test_video_path_is_passed_to_the_simulator(fake_physics, tmp_path):
    video = tmp_path / "ep.mp4"
    r = protocol.run_episode("fake_line", 1, 1, "oracle", "test1", 0, video=str(video))
    assert video.read_bytes() == b"fake video" and r["video"] == str(video)


def test_the_demonstration_cache_honours_the_task_instance_settings():
    """A task built with its own settings gets its own demonstrations (the cache keys on the settings)."""
    from scenarios.tasks.cuppile import Cuppile

    full = protocol.demonstrations("cuppile", 1, 0)
    small = Cuppile(n_demos=3, yaw_spread=0.0)
    demos = protocol.demonstrations(small, 1, 0)
    human_yaw = demos[0].frames["human"].yaw()
    assert len(full) == 9 and len(demos) == 3
    assert all(abs(d.frames["object"].yaw() - human_yaw) < 1e-12 for d in demos)
    late = Cuppile()  # settings changed after construction count as well
    late.n_demos = 4
    assert len(protocol.demonstrations(late, 1, 0)) == 4
    assert len(protocol.demonstrations("cuppile", 1, 0)) == 9


def test_test3_at_position_1_is_flagged_as_an_unseen_frame_relation():
    """Cuppile's position 1 puts the robot's cup on the other side of the robot, which no training
    setup does: a TP prediction says so, and at position 2 it does not (no physics)."""
    flags = {}
    for position in (1, 2):
        p = protocol.fit_and_predict("cuppile", position, 1, "tp-em", "test3", 0)
        flags[position] = protocol.unseen_relations(p.prediction)
        inferred = {r["frames"]: r["inferred"] for r in p.prediction.info["frame_relations"]}
        assert inferred == {("robot", "robot_cup"): False, ("robot", "object"): True, ("robot_cup", "object"): True}
    assert ["robot", "robot_cup"] in flags[1] and flags[2] == []
    p = protocol.fit_and_predict("cuppile", 1, 1, "promp", "test3", 0)
    assert protocol.unseen_relations(p.prediction) is None  # a method that reports none


def test_test3_at_position_1_the_reconciled_pair_grasps_the_cup_the_product_misses():
    """Physics both ways on the flagged episode: tp-auto's product lands the grasp halfway between the
    robot's and the robot-cup frame's answers and the stacking fails; tp-auto-rec reconciles the pair
    and stacks (tpinfer.reconcile)."""
    product = protocol.run_episode("cuppile", 1, 1, "tp-auto", "test3", 0)
    reconciled = protocol.run_episode("cuppile", 1, 1, "tp-auto-rec", "test3", 0)
    assert product.unseen_frame_relations and reconciled.unseen_frame_relations
    assert not product.success and reconciled.success, (product.failure, reconciled.failure)
    assert reconciled.task_error_m < 0.005
