"""The parts of a plan's execution alone (sim.control): resampling, approach, yaw, fingers, compensation,
monitor, recorder. No physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim import control as C
from sim.robot import top_down_rotation

DT = 0.01
BASE = np.array([0.0, -0.3, 0.75])


def _targets(**kw):
    t = np.array([0.0, 0.5, 1.0])
    p = np.array([[0.1, 0.0, 0.8], [0.2, 0.0, 0.8], [0.2, 0.1, 0.9]])
    g = np.array([0.0, 0.0, 1.0])
    args = dict(offset=np.zeros(3), yaw=0.3, base=BASE, tool=False) | kw
    return C.control_targets(t, p, g, DT, **args)


def test_control_targets_resample_at_the_control_rate():
    tg = _targets()
    assert len(tg) == 101 and tg.n_approach == 0
    np.testing.assert_allclose(tg.times, np.arange(101) * DT, atol=1e-12)
    assert tg.times[-1] == 1.0  # the last step sits on the plan's end
    np.testing.assert_allclose(tg.positions[25], [0.15, 0.0, 0.8], atol=1e-12)  # linear between points
    np.testing.assert_allclose(tg.positions[-1], [0.2, 0.1, 0.9], atol=1e-12)
    # gripper 0 -> 1 over the last half second: closed from its midpoint (>= 0.5)
    assert not tg.closed[:75].any() and tg.closed[75:].all()


def test_control_targets_clamp_a_plan_end_between_control_steps():
    t = np.array([0.0, 0.105])
    tg = C.control_targets(t, np.zeros((2, 3)) + [0.3, 0.0, 0.8], np.zeros(2), DT, offset=np.zeros(3), yaw=0.0,
                           base=BASE, tool=False)
    assert len(tg) == 12 and tg.times[-1] == pytest.approx(0.105)


def test_control_targets_add_the_held_offset():
    off = np.array([0.0, 0.0, 0.02])
    np.testing.assert_allclose(_targets(offset=off).positions - _targets().positions, np.tile(off, (101, 1)))


def test_fixed_yaw_face_base_and_tool_rotations():
    fixed = _targets(yaw=0.3)
    assert np.array_equal(fixed.rotations[0], top_down_rotation(0.3))
    assert np.array_equal(fixed.rotations[-1], top_down_rotation(0.3))
    face = _targets(yaw="face_base")
    d = face.positions[0, :2] - BASE[:2]
    np.testing.assert_allclose(face.rotations[0], top_down_rotation(math.atan2(d[1], d[0]) + math.pi / 2),
                               atol=1e-12)
    assert not np.allclose(face.rotations[0], face.rotations[-1])  # the yaw follows the targets
    tool = _targets(yaw=0.3, tool=True)
    np.testing.assert_array_equal(tool.rotations[0], top_down_rotation(0.3) @ np.diag([1.0, -1.0, -1.0]))
    for r in tool.rotations[:3]:
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)


def test_no_approach_within_tolerance():
    tg = _targets()
    same = C.add_approach(tg, tg.positions[0] + [0.004, 0.0, 0.0], DT)
    assert same is tg


def test_approach_is_a_smooth_straight_move_at_the_approach_speed():
    tg = _targets()
    start = tg.positions[0] + np.array([0.0, 0.3, 0.0])  # 30 cm away: 1.5 s at 0.2 m/s
    app = C.add_approach(tg, start, DT)
    n = app.n_approach
    assert n == math.ceil(0.3 / C.APPROACH_SPEED / DT) == 150
    assert len(app) == len(tg) + n
    np.testing.assert_array_equal(app.positions[n:], tg.positions)  # the plan unchanged after it
    np.testing.assert_allclose(app.positions[n - 1], tg.positions[0], atol=1e-12)  # arrives at the first target
    y = app.positions[:n, 1]
    assert np.all(np.diff(y) < 0) and np.allclose(app.positions[:n, [0, 2]], start[[0, 2]])  # straight, monotone
    steps = np.abs(np.diff(y))
    assert steps[0] < steps[n // 2] and steps[-1] < steps[n // 2]  # slow at both ends (smoothstep)
    assert np.array_equal(app.rotations[:n], np.repeat(tg.rotations[:1], n, axis=0))
    assert not app.closed[:n].any()


def test_short_approach_takes_the_minimum_steps():
    tg = _targets()
    app = C.add_approach(tg, tg.positions[0] + [0.01, 0.0, 0.0], DT)
    assert app.n_approach == C.APPROACH_MIN_STEPS


def test_finger_controller_closed_open_and_preshape():
    band = np.array([0.05, 0.05, 0.04])
    full = C.FingerController(1.6, 0.15, None, band)
    assert full.command(True, np.zeros(3)) == 1.6
    assert full.command(False, np.full(3, 1.0)) == 0.15 and full.open_angle == 0.15
    pre = C.FingerController(1.6, 0.15, 0.6, band, blend=0.01)
    assert pre.open_angle == 0.6 and pre.command(True, np.zeros(3)) == 1.6
    # far short of the pre-shape: target beyond it by the whole dead band, toward the side to go
    np.testing.assert_allclose(pre.command(False, np.array([0.3, 0.9, 0.6])), [0.65, 0.55, 0.6])
    # within the blend the compensation fades: half the band at half the blend, none on target
    np.testing.assert_allclose(pre.command(False, np.full(3, 0.595)), 0.6 + 0.5 * band)


def test_in_hand_compensation_filters_the_measured_offset_and_resets():
    comp = C.InHandCompensation(alpha=0.5)
    site, centre, held = np.array([0.0, 0.0, 1.0]), np.array([0.004, 0.0, 0.97]), np.array([0.0, 0.0, 0.02])
    first = comp.update(site, centre, held).copy()
    np.testing.assert_allclose(first, 0.5 * np.array([-0.004, 0.0, 0.01]))
    for _ in range(40):
        comp.update(site, centre, held)
    np.testing.assert_allclose(comp.offset, [-0.004, 0.0, 0.01], atol=1e-9)
    comp.reset()
    assert np.array_equal(comp.offset, np.zeros(3))


def test_monitor_fails_only_after_the_grace():
    mon = C.TrackingMonitor(grace_steps=3, ik_bound=0.05, tracking_bound=0.06)
    target = np.zeros(3)
    ok, bad_ik = np.array([0.01, 0.0, 0.0]), np.array([0.055, 0.0, 0.0])
    for k in range(3):
        assert mon.update(bad_ik, ok, target, 0.01 * k) is None  # over the IK bound, within the grace
    assert mon.update(ok, ok, target, 0.03) is None  # back under: the count restarts
    for k in range(3):
        assert mon.update(bad_ik, ok, target, 0.04 + 0.01 * k) is None
    why = mon.update(bad_ik, ok, target, 0.07)
    assert why == "ik failure at t=0.07s: IK error 5.5 cm"
    assert mon.ik_error_max == pytest.approx(0.055)


def test_monitor_reports_a_tracking_error():
    mon = C.TrackingMonitor(grace_steps=0)
    why = mon.update(np.zeros(3), np.array([0.0, 0.07, 0.0]), np.zeros(3), 1.234)
    assert why == "tracking error 7.0 cm at t=1.23s"


def test_monitor_summary_leaves_the_approach_out():
    mon = C.TrackingMonitor(grace_steps=100)
    for e in (0.05, 0.05, 0.01, 0.02):
        mon.update(np.zeros(3), np.array([e, 0.0, 0.0]), np.zeros(3), 0.0)
    s = mon.summary(n_approach=2)
    assert s["tracking_error_max_m"] == pytest.approx(0.02)
    assert s["tracking_error_rms_m"] == pytest.approx(math.sqrt((0.01**2 + 0.02**2) / 2))
    assert s["ik_error_max_m"] == 0.0
    assert mon.summary(n_approach=10)["tracking_error_max_m"] == pytest.approx(0.05)  # stopped in the approach
    assert "tracking_error_max_m" not in C.TrackingMonitor(1).summary()


def test_recorder_samples_after_the_approach_every_few_steps():
    rec = C.PlanRecorder(every=2)
    due = [k for k in range(10) if rec.due(k, n_approach=3)]
    assert due == [3, 5, 7, 9]
    site = np.array([0.1, 0.2, 0.8])
    rec.record(site, np.array([0.0, 0.0, 0.02]), 0.5, np.True_)
    site[0] = 9.0  # the recorder keeps copies, not views of live MuJoCo arrays
    np.testing.assert_allclose(rec.ee[0], [0.1, 0.2, 0.78])
    np.testing.assert_allclose(rec.trace[0], [0.1, 0.2, 0.8])
    assert rec.ee_times == [0.5] and rec.contact == [True]


def test_held_floor_raises_only_closed_samples_below_the_table_by_the_clearance():
    p = np.array([[0.1, 0.0, 0.70], [0.1, 0.0, 0.78], [0.1, 0.0, 0.70], [0.1, 0.0, 0.90]])
    g = np.array([0.0, 1.0, 1.0, 1.0])
    out, lift = C.held_floor(p, g, 0.045, table_z=0.75)
    assert out[:, 2].tolist() == pytest.approx([0.70, 0.795, 0.795, 0.90])  # open sample 0 untouched
    assert lift == pytest.approx(0.095)
    assert out[:, :2].tolist() == p[:, :2].tolist() and p[2, 2] == 0.70  # x, y kept; the input not changed
    same, none = C.held_floor(p, g, None)
    assert same is p and none == 0.0
    above, zero = C.held_floor(p + [0.0, 0.0, 0.2], g, 0.045, table_z=0.75)
    assert zero == 0.0 and np.array_equal(above, p + [0.0, 0.0, 0.2])
