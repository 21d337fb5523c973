"""Robot movements aligned in time at their gripper events (tpinfer.event_align)."""

from __future__ import annotations

import numpy as np

from tpinfer import Demonstration, Frame
from tpinfer.event_align import align_at_gripper_events, gripper_events, warp

T = 200


def _demo(close: int, open_: int) -> Demonstration:
    """A 1-D reach (in x) that stops at 1.0 m for the grasp at ``close`` and goes to 2.0 m at ``open_``."""
    s = np.arange(T, dtype=float)
    x = np.interp(s, [0, close, open_, T - 1], [0.0, 1.0, 2.0, 2.0])
    robot = np.stack([x, np.zeros(T), np.zeros(T)], axis=1)
    gripper = ((s > close) & (s <= open_)).astype(float)
    frames = {"human": Frame(np.eye(3), np.zeros(3)), "robot": Frame(np.eye(3), np.zeros(3))}
    return Demonstration(robot.copy(), robot, frames, gripper, 3.0)


def test_events_are_the_crossings_of_one_half():
    g = np.zeros(T)
    g[50:120] = 1.0
    assert list(gripper_events(g)) == [49.5, 119.5]
    assert gripper_events(np.zeros(T)).size == 0


def test_warp_moves_knots_and_keeps_the_ends():
    x = np.arange(T, dtype=float)[:, None]
    y = warp(x, np.array([50.0]), np.array([100.0]))
    assert y[0, 0] == 0.0 and y[-1, 0] == T - 1 and abs(y[100, 0] - 50.0) < 1e-12


def test_demonstrations_with_their_events_at_different_steps_are_aligned_at_the_mean():
    demos = [_demo(40, 120), _demo(60, 140), _demo(50, 130)]
    aligned, mean = align_at_gripper_events(demos)
    assert np.allclose(mean, [50.5, 130.5])  # the closing after steps 40, 60, 50; the opening after 120, 140, 130
    for d in aligned:
        assert np.allclose(gripper_events(d.gripper), mean)
        # the robot is at the grasp point (1.0 m) when its gripper closes, in every demonstration
        assert abs(np.interp(mean[0], np.arange(T), d.robot[:, 0]) - 1.0) < 0.03
    assert all(np.array_equal(a.human, d.human) for a, d in zip(aligned, demos, strict=True))


def test_demonstrations_that_cannot_be_aligned_are_left_as_they_are():
    mixed = [_demo(40, 120), _demo(60, 140)]
    mixed[1] = Demonstration(mixed[1].human, mixed[1].robot, dict(mixed[1].frames), np.zeros(T), 3.0)
    out, mean = align_at_gripper_events(mixed)
    assert mean is None and out[0] is mixed[0] and out[1] is mixed[1]
    single, mean = align_at_gripper_events([_demo(40, 120)])
    assert mean is None
