"""Human-robot safety: the body's safety volumes, the distance monitor, contact and separation.

A fixed robot plan moves the pinch site to a point where the human's hand
waits (1-3 s) before it withdraws (3-4 s). Started with the human the robot
touches the hand and fails ``no_contact_with_human``; the same plan started
after the withdrawal succeeds. The same both ways for the forearm of a hand
reaching across the table, and a pass close above it without touching breaks
only ``separation_kept``. The safety volumes never make a physical contact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim import scene as S
from sim.episode import Episode, execute_plan
from sim.errors import SimError
from sim.human_body import PARTS, body_segments
from sim.safety import (
    PREDICATE,
    SEPARATION_PREDICATE,
    HumanProximityMonitor,
    SeparationPolicy,
    human_part_geoms,
    safety_reason,
)
from sim.speed_scaling import SeparationSpeedScaling
from sim.types import HumanReplay, ObjectSpec, RobotPlan, SceneSpec

BASE = (0.0, -0.30, 0.75)
SCENE = SceneSpec(BASE, math.pi / 2, objects=(ObjectSpec("cup_r", "cup", (0.25, -0.1, 0.75)),),
                  human_seat=(0.0, 0.6, 0.75))
REST = np.array([0.0, 0.45, 0.95])


def _meeting_point() -> np.ndarray:
    return S.home_pinch_position(SCENE) + np.array([0.0, 0.18, -0.05])


def _human() -> HumanReplay:
    """From rest to the meeting point (0-1 s), wait there (1-3 s), withdraw to rest (3-4 s)."""
    t = np.linspace(0.0, 4.0, 401)
    x = _meeting_point() - np.array([0.0, 0.05, 0.0])  # the palm sits 5 cm on the elbow's side (+y here)
    w = np.clip(np.minimum(t, 4.0 - t), 0.0, 1.0)[:, None]
    return HumanReplay(t, REST + w * (x - REST))


def _plan() -> RobotPlan:
    """The pinch site from home to the meeting point in 2 s, held there 1 s."""
    home = S.home_pinch_position(SCENE)
    t = np.linspace(0.0, 3.0, 61)
    s = np.clip(t / 2.0, 0.0, 1.0)[:, None]
    s = s * s * (3.0 - 2.0 * s)
    return RobotPlan(t, home + s * (_meeting_point() - home), np.zeros(t.size), site="pinch")


@pytest.mark.slow
def test_a_robot_started_too_early_touches_the_human_and_fails():
    res = execute_plan(SCENE, _human(), _plan(), {}, robot_start_s=0.0, safety_predicate=True, keep_separation=False)
    assert res.predicates[PREDICATE] is False and not res.success
    assert res.info["min_human_robot_distance_m"] <= 0.0
    assert 1.0 <= res.info["human_contact_s"] <= 3.5


@pytest.mark.slow
def test_the_same_plan_started_after_the_human_left_is_safe():
    res = execute_plan(SCENE, _human(), _plan(), {}, robot_start_s=4.5, safety_predicate=True)
    assert res.failure is None and res.predicates[PREDICATE] is True and res.success
    assert 0.0 < res.info["min_human_robot_distance_m"] < 0.5
    assert res.info["robot_start_s"] == pytest.approx(4.5, abs=0.011)
    assert res.info["human_contact_s"] is None


def test_the_safety_volumes_make_no_physical_contact_and_are_in_the_safety_group():
    ep = Episode(SCENE)
    m = ep.model
    parts = human_part_geoms(m)
    assert sorted(parts.values()) == sorted(PARTS)
    human = [g for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name.startswith(("human/", S.HUMAN_HAND))]
    assert set(parts) == set(human)
    assert all(m.geom_group[g] == 3 and m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 for g in human)
    robot = [g for g in ep.robot_geom_ids if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert all(m.geom_group[g] != 3 for g in robot)  # the video draws group 3: the robot's collision meshes stay hidden
    mon = HumanProximityMonitor(ep)
    assert set(parts) <= set(mon.human_geoms()) and 0.0 < mon.distance_now() <= 1.0


def test_an_object_the_human_holds_counts_as_human():
    ep = Episode(SCENE)
    mon = HumanProximityMonitor(ep)
    before = set(mon.human_geoms())
    ep.data.eq_active[ep.model.equality(S.weld_name("cup_r")).id] = 1
    assert set(mon.human_geoms()) > before


# ---------------------------------------------------------------------------- the arm and the separation
ARM_SCENE = SceneSpec(BASE, math.pi / 2, human_seat=(0.0, 0.65, 1.2), human_yaw=-math.pi / 2)
ARM_REACH = np.array([0.02, 0.12, 0.80])
ARM_REST = np.array([-0.15, 0.45, 0.95])


def _arm_human() -> HumanReplay:
    """The hand reaches across the table (0-1 s), stays (1-3 s) and withdraws (3-4 s): the forearm lies on the way."""
    t = np.linspace(0.0, 4.0, 401)
    w = np.clip(np.minimum(t, 4.0 - t), 0.0, 1.0)[:, None]
    return HumanReplay(t, ARM_REST + w * (ARM_REACH - ARM_REST))


def _through_forearm(offset: tuple[float, float, float]) -> RobotPlan:
    """The pinch site from home to ``offset`` [m] from the middle of the reaching forearm in 2 s, held 1 s."""
    a, b = body_segments(ARM_SCENE, ARM_REACH[None]).ends["forearm"]
    goal = 0.5 * (a[0] + b[0]) + np.asarray(offset)
    home = S.home_pinch_position(ARM_SCENE)
    t = np.linspace(0.0, 3.0, 61)
    s = np.clip(t / 2.0, 0.0, 1.0)[:, None]
    s = s * s * (3.0 - 2.0 * s)
    return RobotPlan(t, home + s * (goal - home), np.zeros(t.size), site="pinch")


@pytest.mark.slow
def test_a_robot_moving_through_the_forearm_fails_and_says_so():
    res = execute_plan(ARM_SCENE, _arm_human(), _through_forearm((0.0, 0.0, -0.06)), {}, robot_start_s=0.0,
                       safety_predicate=True, keep_separation=False)
    assert not res.success and res.predicates[PREDICATE] is False
    assert res.info["human_contact_part"] == "forearm" and 1.0 <= res.info["human_contact_s"] <= 3.0
    assert res.predicates[SEPARATION_PREDICATE] is False
    assert safety_reason(res.info).startswith("contact with the human's forearm at t=")


@pytest.mark.slow
@pytest.mark.parametrize("start,keep", [(4.5, False), (0.0, True)])
def test_the_same_plan_held_until_the_arm_clears_succeeds(start, keep):
    """Started after the arm left, or started at once and held by the controller's speed and separation
    reaction (sim.speed_scaling) while the arm is in the way."""
    res = execute_plan(ARM_SCENE, _arm_human(), _through_forearm((0.0, 0.0, -0.06)), {}, robot_start_s=start,
                       safety_predicate=True, keep_separation=keep)
    assert res.success and res.info["human_contact_s"] is None and res.info["separation_violation"] is None
    assert res.info["closest_human_part"] in PARTS and res.info["min_human_robot_distance_m"] > 0.05
    assert safety_reason(res.info) is None
    if keep:  # held about while the arm stayed (1-3 s), then on along the same path
        assert 1.0 < res.info["separation_slowed_s"] < 3.5 and res.info["robot_end_s"] > 4.0


@pytest.mark.slow
def test_the_controller_holds_a_robot_started_too_early_until_the_hand_leaves():
    res = execute_plan(SCENE, _human(), _plan(), {}, robot_start_s=0.0, safety_predicate=True)
    assert res.success and res.info["human_contact_s"] is None and res.info["separation_violation"] is None
    assert res.info["separation_slowed_s"] > 1.0


@pytest.mark.slow
def test_passing_close_and_fast_without_touching_breaks_the_separation_only():
    """Above the forearm (no contact) but closer than the protective distance while both move."""
    res = execute_plan(ARM_SCENE, _arm_human(), _through_forearm((0.0, 0.0, 0.09)), {}, robot_start_s=0.0,
                       safety_predicate=True, keep_separation=False)
    v = res.info["separation_violation"]
    assert res.predicates[PREDICATE] is True and res.predicates[SEPARATION_PREDICATE] is False
    assert v["distance_m"] < v["required_m"] and v["distance_m"] > 0 and v["part"] in PARTS
    assert "required to the human's" in safety_reason(res.info)
    # a policy that asks for nothing (no reaction, no stop, no margin) is kept by the same episode
    lax = SeparationPolicy(reaction_time_s=0.0, stopping_time_s=0.0, margin_m=0.0)
    res = execute_plan(ARM_SCENE, _arm_human(), _through_forearm((0.0, 0.0, 0.09)), {}, robot_start_s=0.0,
                       safety_predicate=True, separation=lax, keep_separation=False)
    assert res.predicates[SEPARATION_PREDICATE] is True


def test_the_protective_distance_follows_iso_ts_15066():
    p = SeparationPolicy(reaction_time_s=0.1, stopping_time_s=0.2, margin_m=0.05)
    # S_p = v_h (T_r + T_s) + v_r T_r + v_r T_s / 2 + C
    assert p.protective_distance(0.5, 0.2) == pytest.approx(0.2 * 0.3 + 0.5 * 0.1 + 0.5 * 0.1 + 0.05)
    assert SeparationPolicy(human_speed_mps=1.6).protective_distance(0.0, 0.0) == pytest.approx(1.6 * 0.3 + 0.05)
    with pytest.raises(SimError, match="margin_m"):
        SeparationPolicy(margin_m=-1.0)


class _Monitor:
    """The fields of sim.safety.HumanProximityMonitor that the speed scaling reads."""

    def __init__(self, near, exchanging=False):
        self.policy, self.near, self.exchanging, self.lookahead_speed = SeparationPolicy(), near, exchanging, 0.0


def test_the_speed_scaling_keeps_the_protective_distance_it_is_told():
    p = SeparationPolicy()
    # at 0.20 m, a human coming at 0.1 m/s: room for the robot's terms 0.20 - 0.02 - 0.05 - 0.1 * 0.3 = 0.10 m
    s = SeparationSpeedScaling(_Monitor([(0.20, 0.1), (0.5, 0.0)]))
    assert s.allowed_speed() == pytest.approx(0.10 / (p.reaction_time_s + 0.5 * p.stopping_time_s))
    assert s.rate(0.8, 0.01) == pytest.approx(0.5 / 0.8) and s.rate(1.0, 0.01) == pytest.approx(0.5)
    assert s.rate(0.4, 0.01) == 1.0  # slow enough already
    assert SeparationSpeedScaling(_Monitor([(0.05, 0.0)])).rate(0.1, 0.01) == 0.0  # too close: held
    assert SeparationSpeedScaling(_Monitor([(0.05, 0.0)], exchanging=True)).rate(0.1, 0.01) == 1.0
    held = SeparationSpeedScaling(_Monitor([(0.05, 0.0)]), max_slowdown_s=0.05)
    assert [held.rate(0.1, 0.01) for _ in range(7)][-1] == 1.0  # after 0.05 s lost it lets the plan go on
