"""The human's body as safety capsules: the two-link elbow, the lean toward a far hand, the parts' poses.

The geometry is checked against its definition (segment lengths, the elbow's
side, the reach after leaning) and the replay against the compiled model (the
mocap capsules sit where :func:`sim.human_body.body_segments` says, every part
in every task's scene).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.episode import Episode
from sim.errors import SimError
from sim.human import HumanPlayer
from sim.human_body import PARTS, REACH_FRACTION, WRIST_TO_GRIP, body_name, body_segments, lean, two_link_elbow
from sim.types import HumanBody, HumanReplay, SceneSpec


def _unit_rows(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=1, keepdims=True)


SCENE = SceneSpec((0.0, -0.30, 0.75), math.pi / 2, human_seat=(0.0, 0.65, 1.2), human_yaw=-math.pi / 2)


def test_the_two_link_elbow_keeps_both_lengths_and_hangs_to_the_swivel_side():
    rng = np.random.default_rng(0)
    shoulder = np.zeros((50, 3))
    hand = rng.uniform(-0.5, 0.5, (50, 3))
    hand *= (rng.uniform(0.2, 0.6, 50) / np.linalg.norm(hand, axis=1))[:, None]
    swivel = np.array([0.3, 0.0, -1.0])
    el = two_link_elbow(shoulder, hand, 0.30, 0.36, swivel)
    np.testing.assert_allclose(np.linalg.norm(el - shoulder, axis=1), 0.30, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(hand - el, axis=1), 0.36, atol=1e-9)
    axis = hand / np.linalg.norm(hand, axis=1, keepdims=True)
    off = el - np.sum(el * axis, axis=1, keepdims=True) * axis
    w = swivel - np.sum(swivel * axis, axis=1, keepdims=True) * axis
    assert np.all(np.sum(off * w, axis=1) > 0)  # the elbow bends toward the swivel direction


def test_a_hand_beyond_reach_leans_the_shoulder_just_enough():
    shoulder = np.array([[0.0, 0.0, 1.2], [0.0, 0.0, 1.2]])
    hand = np.array([[0.9, 0.0, 0.8], [0.3, 0.0, 1.0]])
    reach = 0.64
    shift = lean(shoulder, hand, reach, max_lean=0.5)
    assert shift[0, 0] > 0 and shift[0, 1] == shift[0, 2] == 0.0
    assert np.linalg.norm(hand[0] - shoulder[0] - shift[0]) == pytest.approx(reach)
    np.testing.assert_array_equal(shift[1], 0.0)  # within reach: no lean
    assert lean(shoulder, hand * 3, reach, max_lean=0.2)[0, 0] == pytest.approx(0.2)


def test_the_arm_ends_at_the_hand_and_the_shoulder_at_the_seat_on_the_arm_side():
    hand = np.array([[0.02, 0.12, 0.80], [0.10, 0.40, 0.90]])
    seg = body_segments(SCENE, hand).ends
    body = SCENE.human_body
    np.testing.assert_allclose(seg["forearm"][1], hand - WRIST_TO_GRIP * _unit_rows(hand - seg["forearm"][0]))
    np.testing.assert_allclose(seg["forearm"][0], seg["upper_arm"][1], atol=1e-9)  # one elbow
    np.testing.assert_allclose(np.linalg.norm(hand - seg["forearm"][0], axis=1), body.forearm)  # elbow to hand
    np.testing.assert_allclose(np.linalg.norm(seg["upper_arm"][1] - seg["upper_arm"][0], axis=1), body.upper_arm)
    # facing -y, the right shoulder is on -x; the near hand needs no lean: the shoulder is at the seat
    np.testing.assert_allclose(seg["upper_arm"][0][1], [-body.shoulder_half_width, 0.65, 1.2], atol=1e-9)
    left = body_segments(SceneSpec(SCENE.robot_base, SCENE.robot_yaw, human_seat=SCENE.human_seat,
                                   human_yaw=SCENE.human_yaw, human_body=HumanBody(arm="left")), hand).ends
    assert left["upper_arm"][0][1, 0] == pytest.approx(body.shoulder_half_width)
    far = body_segments(SCENE, np.array([[0.0, -0.05, 0.8]])).ends  # 0.8 m from the shoulder: the torso leans
    assert np.linalg.norm(np.array([0.0, -0.05, 0.8]) - far["upper_arm"][0][0]) == pytest.approx(
        REACH_FRACTION * (body.upper_arm + body.forearm))


def test_the_replay_poses_every_part_where_the_geometry_says():
    ep = Episode(SCENE)
    t = np.linspace(0.0, 1.0, 11)
    pts = np.linspace([-0.15, 0.45, 0.95], [0.02, 0.12, 0.80], 11)
    player = HumanPlayer(ep.model, ep.data, SCENE, HumanReplay(t, pts))
    player.apply(0.5)
    import mujoco

    mujoco.mj_kinematics(ep.model, ep.data)
    seg = body_segments(SCENE, pts[5][None]).ends
    for part in PARTS:
        b = ep.model.body(body_name(part)).id
        np.testing.assert_allclose(ep.data.xpos[b], 0.5 * (seg[part][0][0] + seg[part][1][0]), atol=1e-9)


def test_a_recorded_elbow_marker_points_the_arm_at_it():
    hand = np.array([[0.02, 0.12, 0.80]])
    elbow = np.array([[0.10, 0.45, 0.90]])
    seg = body_segments(SCENE, hand, elbow).ends
    d = seg["upper_arm"][1][0] - seg["upper_arm"][0][0]
    e = elbow[0] - seg["upper_arm"][0][0]
    assert np.dot(d, e) / np.linalg.norm(d) / np.linalg.norm(e) == pytest.approx(1.0)
    with pytest.raises(SimError, match="elbow"):
        ep = Episode(SCENE)
        HumanPlayer(ep.model, ep.data, SCENE, HumanReplay(np.array([0.0, 1.0]), np.zeros((2, 3)), elbow=np.zeros(3)))


def test_a_bad_body_is_a_typed_error():
    with pytest.raises(SimError, match="arm"):
        HumanBody(arm="both")
    with pytest.raises(SimError, match="forearm"):
        HumanBody(forearm=-0.1)
