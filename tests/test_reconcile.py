"""Retrieval with a pair of frames standing as training never showed, reconciled (tpinfer.reconcile)."""

import numpy as np
import pytest

from tpinfer import Demonstration, Frame, ParameterError, TPInference
from tpinfer.frame_relations import FrameRelation
from tpinfer.reconcile import _turn, authority, reconciled_frames, relation_authorities

T = 200
S = np.linspace(0.0, 1.0, T)[:, None]


def demo(rng, cup_offset):
    """Test 3 in small: the hand leaves the robot's seat and ends at the robot's cup, which stands at
    ``cup_offset`` (seat coordinates); the human's movement is seen from its own frame only."""
    seat = Frame.from_yaw(rng.uniform(-np.pi, np.pi), rng.normal(scale=0.3, size=3))
    cup = Frame(seat.A, seat.apply(np.asarray(cup_offset, dtype=float)))
    human_fr = Frame.from_yaw(rng.uniform(-0.3, 0.3), rng.normal(scale=0.2, size=3))
    local = np.hstack([0.3 * np.sin(np.pi * S), 0.1 * S, 0.05 * S ** 2])
    a = 0.5 - 0.5 * np.cos(np.pi * S)
    robot = (1 - a) * seat.apply(np.array([0.1, 0.0, 0.3])) + a * cup.apply(np.array([0.0, 0.0, 0.05]))
    human = human_fr.apply(local)
    return Demonstration(human + rng.normal(scale=0.001, size=human.shape),
                         robot + rng.normal(scale=0.0005, size=robot.shape),
                         {"human": human_fr, "robot": seat, "robot_cup": cup})


def fitted(unseen_relations, rng):
    # two cup spots that differ along the seat's (1, -1) only, as the default setups' (0.28, 0.24) and (0.26, 0.26)
    train = [demo(rng, (0.28, 0.24, 0.0) if k % 2 else (0.26, 0.26, 0.0)) for k in range(8)]
    return TPInference(human_frames=("human",), robot_frames=("robot", "robot_cup"), reg=1e-6,
                       unseen_relations=unseen_relations).fit(train)


def test_the_product_lands_halfway_and_the_reconciled_retrieval_reaches_the_cup():
    rng = np.random.default_rng(0)
    product, reconcile = fitted("product", rng), fitted("reconcile", np.random.default_rng(0))
    test = demo(rng, (0.28, -0.24, 0.0))  # the cup on the seat's other side: Test 3's position 1
    cup_top = test.frames["robot_cup"].apply(np.array([0.0, 0.0, 0.05]))
    home = test.frames["robot"].apply(np.array([0.1, 0.0, 0.3]))
    p = product.predict(test.human, known_frames=test.frames)
    r = reconcile.predict(test.human, known_frames=test.frames)
    assert p.info["frame_relations"][0]["unseen"] and "reconciled" not in p.info
    assert r.info["reconciled"] == [("robot", "robot_cup")]
    assert np.linalg.norm(p.robot[-1] - cup_top) > 0.1  # split between the seat's and the cup's answers
    assert np.linalg.norm(r.robot[-1] - cup_top) < 0.005
    assert np.linalg.norm(r.robot[0] - home) < 0.005  # the start is the seat's: it has the authority there
    # where the authority changes hands the retrieval crosses the frames' disagreement (0.34 m across the
    # line) in a few steps, smoothed (SMOOTH_STEPS): no step of the 0.5 m reach larger than 3 cm
    assert np.linalg.norm(np.diff(r.robot, axis=0), axis=1).max() < 0.03


def test_a_prediction_training_did_show_is_the_product_bit_for_bit():
    rng = np.random.default_rng(1)
    product, reconcile = fitted("product", rng), fitted("reconcile", np.random.default_rng(1))
    test = demo(rng, (0.27, 0.25, 0.0))
    p = product.predict(test.human, known_frames=test.frames)
    r = reconcile.predict(test.human, known_frames=test.frames)
    assert not r.info["frame_relations"][0]["unseen"] and "reconciled" not in r.info
    np.testing.assert_array_equal(p.robot, r.robot)
    np.testing.assert_array_equal(p.robot_cov, r.robot_cov)


def test_authority_goes_to_the_frame_that_is_at_least_as_sure_in_every_direction():
    rng = np.random.default_rng(2)
    rel = FrameRelation.of("a", "b", [{"a": Frame.identity(), "b": Frame.from_yaw(0.3, [0.1, 0.0, 0.0])}] * 3)
    M = rng.normal(size=(T, 3, 3))
    P = M @ np.swapaxes(M, -1, -2) + 0.1 * np.eye(3)
    R = rel.rotation
    in_b = R.T @ P @ R  # P as frame b's local precision
    assert authority(rel, P, 2.0 * in_b).min() > 0.99  # b twice as sure every way
    assert authority(rel, P, 0.5 * in_b).max() < 0.01
    np.testing.assert_allclose(authority(rel, P, in_b), 0.5, atol=1e-9)  # a tie
    sharper = in_b.copy()
    sharper[:, 0, 0] *= 100.0  # b much surer along one direction, as sure along the others (P_b >= P_a)
    assert authority(rel, P, sharper).min() > 0.99


def test_reconciled_frames_move_along_the_geodesic():
    rng = np.random.default_rng(3)
    pairs = [{"a": Frame.from_yaw(0.2 * k, rng.normal(size=3)), "b": None} for k in range(3)]
    for p in pairs:
        p["b"] = Frame(p["a"].A @ Frame.from_yaw(0.4, np.zeros(3)).A, p["a"].apply([0.3, 0.1, 0.0]))
    rel = FrameRelation.of("a", "b", pairs)
    now = {"a": Frame.from_yaw(1.0, [0.0, 0.0, 0.0]), "b": Frame.from_yaw(-0.5, [1.0, 1.0, 0.0])}
    eye = np.broadcast_to(np.eye(3), (2, T, 3, 3)).copy()
    eye[0] *= 1e3  # frame a far surer than b at every step: b is taken along
    A, b = reconciled_frames(("a", "b"), now, [rel], [("a", "b")], relation_authorities(("a", "b"), [rel], eye))
    implied = now["a"].compose(Frame(rel.rotation, rel.offset))
    np.testing.assert_allclose(A[1], np.broadcast_to(implied.A, (T, 3, 3)), atol=1e-6)
    np.testing.assert_allclose(b[1], np.broadcast_to(implied.b, (T, 3)), atol=1e-6)
    np.testing.assert_allclose(A[0], np.broadcast_to(now["a"].A, (T, 3, 3)), atol=1e-6)
    for At in A.reshape(-1, 3, 3)[::50]:
        np.testing.assert_allclose(At @ At.T, np.eye(3), atol=1e-12)


def test_unseen_relations_is_checked():
    rng = np.random.default_rng(4)
    with pytest.raises(ParameterError, match="unseen_relations"):
        TPInference(human_frames=("human",), robot_frames=("robot", "robot_cup"),
                    unseen_relations="average").fit([demo(rng, (0.28, 0.24, 0.0)) for _ in range(4)])


def test_the_turn_scales_the_angle_about_the_same_axis():
    rng = np.random.default_rng(5)
    from scipy.spatial.transform import Rotation

    rotvec = rng.normal(size=(T, 3))
    rotvec *= (rng.uniform(0.0, 3.0, T) / np.linalg.norm(rotvec, axis=1))[:, None]  # up to 3 rad, short of a half turn
    w = rng.uniform(0.0, 1.0, T)
    want = Rotation.from_rotvec(rotvec * w[:, None]).as_matrix()
    np.testing.assert_allclose(_turn(Rotation.from_rotvec(rotvec).as_matrix(), w), want, atol=1e-9)
    np.testing.assert_allclose(_turn(np.broadcast_to(np.eye(3), (T, 3, 3)), w), np.broadcast_to(np.eye(3), (T, 3, 3)))


def test_a_model_without_the_new_attributes_predicts_with_the_product():
    """A subclass that fits or constructs its own way may set neither ``frame_relations_`` nor
    ``unseen_relations``: its prediction is the product, without relations."""
    rng = np.random.default_rng(6)
    model = fitted("reconcile", rng)
    test = demo(rng, (0.28, -0.24, 0.0))
    want = TPInference.predict(fitted("product", np.random.default_rng(6)), test.human, known_frames=test.frames)
    del model.frame_relations_, model.unseen_relations
    got = model.predict(test.human, known_frames=test.frames)
    assert got.info["frame_relations"] == [] and "reconciled" not in got.info
    np.testing.assert_array_equal(got.robot, want.robot)
