"""The Handover task: the release rule on the robot's finger contacts, a clean exchange, the online timing.

Physics both ways comes with every registered task (tests/test_tasks_physics.py:
the oracle succeeds, shifted 1.5 cup radii it fails, also in a random direction).
Here: the human lets go only after the robot's three fingers hold the cup (and
withdraws after), a grasp 10 cm too low bumps the cup with the palm and touches
the human's hand (fails), --observe 1.0 is the offline protocol, and online the
robot is held only until the hand's predicted end, not through a withdrawal that
does not come before the exchange.
"""

from __future__ import annotations

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.episode import generate_task_demos
from scenarios.episode.execute import execute_trajectory
from scenarios.episode.record import TIMING_KEYS
from scenarios.generator.toolkit import smooth_window
from scenarios.layout.instance import instance_of
from scenarios.tasks import get_task
from scenarios.tasks.base import HAND_REST
from sim.episode import Episode
from sim.human import HumanPlayer

pytestmark = pytest.mark.slow


def _demo(position: int = 1, k: int = 2):
    task = get_task("handover")
    return task, generate_task_demos(task, [position], seed=0)[k - 1]


def test_the_human_lets_go_only_when_the_three_fingers_hold_the_cup_then_withdraws():
    task, demo = _demo()
    res = execute_trajectory(task, demo, demo.robot, demo.gripper)
    assert res.success and res.failure is None, res.predicates
    inst = instance_of(demo)
    close = res.info["robot_start_s"] + res.info["approach_s"] + inst.events["robot_grasp"] * inst.robot_duration
    assert close + 0.3 < res.info["handover_s"] < close + 1.2 + 0.5  # after the fingers closed and held 0.3 s
    assert res.info["human_contact_s"] is None and res.info["separation_violation"] is None
    # without a grasp (the gripper never closes) the human keeps holding the cup out: nothing handed over
    res = execute_trajectory(task, demo, demo.robot, np.zeros_like(demo.gripper))
    assert not res.success and res.predicates["handed_over"] is False and res.info["handover_s"] is None
    assert res.object_poses["cup"][2] > 0.85  # still in the human's hand, in the air


def test_the_replay_holds_the_cup_out_until_released_and_then_goes_on():
    task, demo = _demo()
    scene, replay = task.scene(demo), task.human_replay(demo)
    ep = Episode(scene)
    player = HumanPlayer(ep.model, ep.data, scene, replay, ep.control_dt)
    for _ in range(round(replay.handover.t_hold / ep.control_dt) + 100):  # 1 s past the hold
        player.step()
    assert player.holding_out and not player.finished
    held = ep.data.mocap_pos[player.mocap].copy()
    np.testing.assert_allclose(held, replay.points[np.searchsorted(replay.times, replay.handover.t_hold)], atol=0.02)
    player.release()
    assert not player.holding_out and ep.data.eq_active[player.handover_eq] == 0
    while not player.finished:
        player.step()
    np.testing.assert_allclose(ep.data.mocap_pos[player.mocap], inst_rest(demo), atol=1e-6)


def inst_rest(demo) -> np.ndarray:
    return instance_of(demo).setup.human_frame.apply(HAND_REST)


def test_a_grasp_too_low_bumps_the_cup_with_the_palm_and_fails():
    task, demo = _demo()
    w = smooth_window(demo.steps, instance_of(demo).shift_window)
    low = demo.robot.copy()
    low[:, 2] -= 0.10 * w
    res = execute_trajectory(task, demo, low, demo.gripper)
    assert not res.success and res.predicates["clean_exchange"] is False
    assert res.info["handover_foreign_contact"] is not None


def test_observe_one_is_the_offline_handover():
    a = protocol.run_episode("handover", 2, 3, "promp", "test2", 0).to_json()
    b = protocol.run_episode("handover", 2, 3, "promp", "test2", 0, observe=1.0).to_json()
    for k in set(a) - TIMING_KEYS - {"observe"}:
        assert a[k] == b[k], k
    assert a["success"] and a["handover_s"] is not None


def test_online_the_robot_is_held_only_until_the_hands_predicted_end():
    full = protocol.run_episode("handover", 2, 3, "promp", "test2", 0)
    part = protocol.run_episode("handover", 2, 3, "promp", "test2", 0, observe=0.5, replan_hz=5.0)
    assert part.success and part.predicates["separation_kept"] and part.predicates["no_contact_with_human"]
    assert part.robot_start_s < full.robot_start_s - 1.5
    assert part.handover_s < full.handover_s - 0.5


def test_the_hand_at_rest_ends_the_observed_movement():
    """The online rule for a waiting human: the first time the observed hand stays within 3 mm for 0.25 s."""
    from scenarios.episode.online import REST_WINDOW_S, rest_time

    _, demo = _demo()
    t_rest = rest_time(demo, 0.5 * demo.duration)
    assert demo.duration - 0.4 < t_rest <= demo.duration + REST_WINDOW_S + 0.02
