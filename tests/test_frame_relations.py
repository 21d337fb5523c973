"""Frame relations seen in training, and departures from them (tpinfer.frame_relations)."""

import math

import numpy as np
import pytest

from tpinfer import Demonstration, Frame, TPInference
from tpinfer.frame_relations import UNSEEN_MIN_RAD, FrameRelation, frame_relations


def seat_and_cup(rng, cup_offset, cup_yaw=0.0, jitter=0.001):
    """A robot seat at a random pose and its cup at ``cup_offset`` (seat coordinates) turned by ``cup_yaw``."""
    seat = Frame.from_yaw(rng.uniform(-np.pi, np.pi), rng.normal(scale=0.3, size=3))
    off = np.asarray(cup_offset, dtype=float) + rng.normal(scale=jitter, size=3)
    cup = Frame(seat.A @ Frame.from_yaw(cup_yaw + rng.normal(scale=0.002), np.zeros(3)).A, seat.apply(off))
    return {"robot": seat, "robot_cup": cup}


def test_a_pair_that_never_moved_apart_in_training_is_unseen_when_it_does():
    rng = np.random.default_rng(0)
    rel = FrameRelation.of("robot", "robot_cup", [seat_and_cup(rng, (0.28, 0.24, 0.0)) for _ in range(8)])
    assert rel.offset_spread < 0.003 and rel.turn_spread < 0.01
    moved = rel.departure(seat_and_cup(rng, (0.28, -0.24, 0.0)))  # Test 3's position 1: the other side
    assert moved["unseen"] and moved["offset_m"] == pytest.approx(0.48, abs=0.01)
    same = rel.departure(seat_and_cup(rng, (0.28, 0.24, 0.0)))
    assert not same["unseen"] and same["offset_m"] < 0.01


def test_a_departure_within_the_training_spread_is_not_unseen():
    rng = np.random.default_rng(1)
    train = [seat_and_cup(rng, (0.28, rng.uniform(-0.3, 0.3), 0.0)) for _ in range(8)]
    rel = FrameRelation.of("robot", "robot_cup", train)
    assert rel.offset_spread > 0.1
    assert not rel.departure(seat_and_cup(rng, (0.28, -0.24, 0.0)))["unseen"]


def test_a_turn_beyond_training_is_unseen_and_a_small_one_is_not():
    rng = np.random.default_rng(2)
    rel = FrameRelation.of("robot", "robot_cup", [seat_and_cup(rng, (0.3, 0.0, 0.0)) for _ in range(8)])
    turned = rel.departure(seat_and_cup(rng, (0.3, 0.0, 0.0), cup_yaw=math.radians(30)))
    assert turned["unseen"] and turned["turn_rad"] == pytest.approx(math.radians(30), abs=0.01)
    slight = rel.departure(seat_and_cup(rng, (0.3, 0.0, 0.0), cup_yaw=0.5 * UNSEEN_MIN_RAD))
    assert not slight["unseen"]


def test_scaled_and_mirrored_2d_frames_relate_by_their_polar_factor():
    rng = np.random.default_rng(3)
    mirror = np.diag([1.0, -1.0])

    def pair():
        th = rng.uniform(-np.pi, np.pi)
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        first = Frame(2.0 * R, rng.normal(size=2))
        return {"a": first, "b": Frame(0.5 * R @ mirror, first.apply(np.array([0.1, 0.2])))}

    rel = FrameRelation.of("a", "b", [pair() for _ in range(6)])
    np.testing.assert_allclose(rel.rotation, mirror, atol=1e-12)
    d = rel.departure(pair())
    assert d["offset_m"] < 1e-12 and d["turn_rad"] < 1e-6 and not d["unseen"]


def test_every_pair_of_the_names():
    rng = np.random.default_rng(4)
    frames = [{**seat_and_cup(rng, (0.3, 0.0, 0.0)), "object": Frame.from_yaw(0.0, rng.normal(size=3))}
              for _ in range(4)]
    rels = frame_relations(("robot", "robot_cup", "object"), frames)
    assert [(r.first, r.second) for r in rels] == [("robot", "robot_cup"), ("robot", "object"),
                                                     ("robot_cup", "object")]


def demo(rng, cup_offset):
    """The robot reaches from its seat to its cup (a frame that keeps ``cup_offset`` from the seat)."""
    fr = seat_and_cup(rng, cup_offset)
    fr["human"] = Frame.from_yaw(rng.uniform(-0.3, 0.3), rng.normal(scale=0.2, size=3))
    s = np.linspace(0.0, 1.0, 200)[:, None]
    local = np.hstack([0.3 * np.sin(np.pi * s), 0.1 * s, 0.05 * s**2])
    human = fr["human"].apply(local)
    robot = (1 - s) * fr["robot"].apply(local) + s * fr["robot_cup"].apply(0.2 * local)
    return Demonstration(human + rng.normal(scale=0.002, size=human.shape),
                         robot + rng.normal(scale=0.002, size=robot.shape), fr)


def test_a_tp_prediction_says_when_its_robot_frames_sit_as_training_never_showed():
    rng = np.random.default_rng(5)
    train = [demo(rng, (0.28, 0.24, 0.0)) for _ in range(8)]
    model = TPInference(human_frames=("human",), robot_frames=("robot", "robot_cup"), reg=1e-3).fit(train)
    for offset, unseen in (((0.28, 0.24, 0.0), False), ((0.28, -0.24, 0.0), True)):
        test = demo(rng, offset)
        pred = model.predict(test.human, known_frames=test.frames)
        (rel,) = pred.info["frame_relations"]
        assert rel["frames"] == ("robot", "robot_cup") and rel["unseen"] is unseen and not rel["inferred"]
