"""Real finger-contact grasping on the Jaco, judged by physics both ways.

Every test runs the full controller (mink IK -> position servos, finger servos)
on a compiled scene; nothing holds a cup but finger contacts.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from sim import predicates as P
from sim import scene as S
from sim.episode import Episode
from sim.errors import SimError
from sim.robot import waypoint_plan
from sim.types import ObjectSpec, SceneSpec

BASE = (0.0, -0.30, 0.75)
YAW = math.pi / 2
PICK = (0.15, 0.0, 0.75)  # bottom centre of the robot's cup
SUPPORT_XY = np.array([-0.10, 0.05])
CUP_R = 0.03
HELD_OFFSET = np.array([0.0, 0.0, 0.02])  # cup centre -> grasp point, 2.5 cm below the rim


def _episode(*extra: ObjectSpec, tool: str | None = None) -> Episode:
    objects = (ObjectSpec("cup_r", "cup", PICK), *extra) if tool is None else extra
    return Episode(SceneSpec(BASE, YAW, objects=objects, tool=tool))


def _start(ep: Episode) -> np.ndarray:
    return ep.site_pos(S.GRASP_SITE) - HELD_OFFSET


def _pick_then(ep: Episode, rest: list, grasp_shift=(0.0, 0.0, 0.0), close: float = 1.0):
    """Waypoints: above the cup, down, close, then ``rest`` (cup-centre points)."""
    c = ep.site_pos("cup_r/center") + np.asarray(grasp_shift)
    wps = [(c + [0, 0, 0.07], 0.0), (c, 0.0), (c, close)] + rest
    return waypoint_plan(wps, _start(ep), speed=0.12)


def _place_plan(ep: Episode, place: np.ndarray):
    c = ep.site_pos("cup_r/center")
    z = place[2] + 0.12
    rest = [(np.array([c[0], c[1], z]), 1.0), (np.array([place[0], place[1], z]), 1.0), (place, 1.0)]
    rest += [(place, 0.0), (place + [0, 0, 0.10], 0.0)]
    return _pick_then(ep, rest)


def _in_grasp_frame(ep: Episode, name: str) -> np.ndarray:
    """Centre of object ``name`` in the grasp-site frame, in [m]."""
    R = ep.data.site(S.GRASP_SITE).xmat.reshape(3, 3)
    return R.T @ (ep.site_pos(f"{name}/center") - ep.site_pos(S.GRASP_SITE))


# ----------------------------------------------------------------------------- lift and hold


@pytest.mark.slow
def test_grasped_cup_is_lifted_held_and_slips_less_than_1mm_over_2s():
    ep = _episode()
    c = ep.site_pos("cup_r/center")
    ep.execute(_pick_then(ep, [(c + [0, 0, 0.10], 1.0)]))
    assert ep.failure is None
    ep.settle(0.3)
    before = _in_grasp_frame(ep, "cup_r")
    ep.settle(2.0)
    after = _in_grasp_frame(ep, "cup_r")
    slip = float(np.linalg.norm(after - before))
    assert slip < 1e-3, f"cup slipped {1e3 * slip:.2f} mm in the hand over 2 s"
    assert P.lifted_and_held(ep, "cup_r", 0.08, 2.0)
    assert P.fingers_touching(ep, "cup_r") == 3
    assert ep.warnings == 0
    # nothing but the three fingers touches the cup
    d, m = ep.data, ep.model
    cup = ep.geom_ids("cup_r")
    for i in range(d.ncon):
        g1, g2 = int(d.contact[i].geom1), int(d.contact[i].geom2)
        if g1 in cup or g2 in cup:
            other = g2 if g1 in cup else g1
            assert other in ep.finger_geom_ids, m.geom(other).name


@pytest.mark.parametrize("how", ["never_closes", "grasps_beside"])
def test_lift_fails_without_a_real_grasp(how):
    ep = _episode()
    c = ep.site_pos("cup_r/center")
    if how == "never_closes":
        plan = _pick_then(ep, [(c + [0, 0, 0.10], 0.0)], close=0.0)
    else:  # the hand closes 6 cm beside the cup (two radii): the fingers miss it
        plan = _pick_then(ep, [(c + [0, 0.06, 0.10], 1.0)], grasp_shift=(0.0, 0.06, 0.0))
    ep.execute(plan)
    ep.settle(1.0)
    assert ep.failure is None
    assert not P.lifted(ep, "cup_r", 0.02)
    assert not P.held_by_robot(ep, "cup_r")


# ----------------------------------------------------------------------------- stacking


@pytest.mark.slow
@pytest.mark.parametrize("offset, stays", [(0.0, True), (1.5 * CUP_R, False)])
def test_cup_placed_on_a_cup_stays_only_when_centred(offset, stays):
    ep = _episode(ObjectSpec("cup_h", "cup", (*SUPPORT_XY, 0.75)))
    top = ep.site_pos("cup_h/rim")[2]
    # released 3 mm above the support's rim; the offset points away from the robot (x)
    place = np.array([SUPPORT_XY[0] + offset, SUPPORT_XY[1], top + 0.045 + 0.003])
    ep.execute(_place_plan(ep, place))
    ep.settle(1.5)
    assert ep.failure is None and ep.warnings == 0
    on_top = P.resting_on(ep, "cup_r", "cup_h") and P.static(ep, "cup_r")
    assert on_top is stays
    z = ep.site_pos("cup_r/base")[2]
    if stays:
        assert z == pytest.approx(top, abs=0.003)  # its base on the support's rim
        assert P.upright(ep, "cup_r", 0.05)
    else:
        assert z < top - 0.02  # fell off
    assert P.upright(ep, "cup_h", 0.05)  # the support stands where the human put it


@pytest.mark.slow
@pytest.mark.parametrize("offset, bridges", [(0.0, True), (1.5 * CUP_R, False)])
def test_bridge_on_two_inverted_tapered_cups_only_when_centred(offset, bridges):
    half = 0.0375  # supports 7.5 cm apart (centres)
    ep = _episode(
        ObjectSpec("t1", "tapered_cup", (SUPPORT_XY[0] - half, SUPPORT_XY[1], 0.75), inverted=True),
        ObjectSpec("t2", "tapered_cup", (SUPPORT_XY[0] + half, SUPPORT_XY[1], 0.75), inverted=True),
    )
    top = ep.site_pos("t1/top")[2]
    place = np.array([SUPPORT_XY[0] + offset, SUPPORT_XY[1], top + 0.045 + 0.003])
    ep.execute(_place_plan(ep, place))
    ep.settle(1.5)
    assert ep.failure is None and ep.warnings == 0
    assert P.bridging(ep, "cup_r", "t1", "t2") is bridges
    assert P.upright(ep, "t1", inverted=True) and P.upright(ep, "t2", inverted=True)


# ----------------------------------------------------------------------------- pen tool


def _signature(z: float) -> np.ndarray:
    s = np.linspace(0.0, 1.0, 120)
    return np.stack([-0.06 + 0.12 * s, 0.10 + 0.025 * np.sin(3 * np.pi * s), np.full_like(s, z)], axis=1)


@pytest.mark.parametrize("lift, matches", [(0.0, True), (0.03, False)])
def test_pen_tool_traces_the_signature_only_on_the_paper(lift, matches):
    ep = _episode(ObjectSpec("paper", "paper", (0.0, 0.10, 0.75), fixed=True), tool="pen")
    surface = ep.site_pos("paper/center")[2]
    ref = _signature(surface)
    path = _signature(surface - 0.001 + lift)  # pressed 1 mm into the paper (or 3 cm above it)
    wps = [(path[0] + [0, 0, 0.04], 0.0), *[(p, 0.0) for p in path], (path[-1] + [0, 0, 0.04], 0.0)]
    ep.execute(waypoint_plan(wps, ep.site_pos(S.TOOL_SITE), site="tool", speed=0.06, min_segment_s=0.02))
    assert ep.failure is None and ep.warnings == 0
    assert P.trace_matches(ep, ref) is matches
    assert bool(ep.tool_contact.any()) is matches
    if matches:
        err = P.trace_error(ep.tool_trace, ref, ep.tool_contact)
        assert err["mean"] < 0.004  # tracking of a few mm


# ----------------------------------------------------------------------------- declared in-hand compensation


@pytest.mark.slow
@pytest.mark.parametrize("compensate", [False, True])
def test_compensate_in_hand_removes_the_grasp_shift(compensate):
    """The cup shifts ~5-7 mm toward finger 1 while the fingers close; the declared option corrects it."""
    ep = _episode(ObjectSpec("cup_h", "cup", (*SUPPORT_XY, 0.75)))
    place = np.array([*SUPPORT_XY, ep.site_pos("cup_h/rim")[2] + 0.045])  # released touching the rim
    ep.execute(replace(_place_plan(ep, place), compensate_in_hand=compensate))
    ep.settle(1.0)
    assert P.resting_on(ep, "cup_r", "cup_h")
    error = P.horizontal_offset(ep, "cup_r", "cup_h")
    if compensate:
        assert error < 0.004
    else:
        assert error > 0.004


# ----------------------------------------------------------------------------- pre-shaped open hand


def test_finger_clearance_falls_as_the_fingers_close_and_open_finger_angle_inverts_it():
    m = _episode().model
    r = S.finger_clearance(m, [S.FINGER_OPEN, 0.65, 1.0])
    assert r[0] == pytest.approx(0.085, abs=0.003)  # fully open: 8.5 cm, the 4.5 cm miss still sweeps the cup in
    assert r[1] == pytest.approx(0.042, abs=0.002)
    assert r[0] > r[1] > r[2]
    a = S.open_finger_angle(m, 0.042)
    assert S.finger_clearance(m, a) == pytest.approx(0.042, abs=5e-4)
    for bad in (0.2, 0.001, float("nan")):
        with pytest.raises(SimError):
            S.open_finger_angle(m, bad)


def test_open_finger_angle_cached_per_scene_structure_equals_the_measured_one():
    """The table cached for a seat is the one measured on any model of it (the cup's start does not matter)."""
    moved_cup = ObjectSpec("cup_r", "cup", (PICK[0] + 0.05, PICK[1] - 0.03, PICK[2]))
    first, moved = _episode(), Episode(SceneSpec(BASE, YAW, objects=(moved_cup,)))
    for ep in (first, moved, first):
        for c in (0.036, 0.042, 0.06):
            assert S.open_finger_angle(ep.model, c, scene=ep.scene) == S.open_finger_angle(ep.model, c)


@pytest.mark.parametrize("aperture, from_closed", [(0.036, False), (0.045, False), (0.055, False), (0.045, True)])
def test_open_hand_takes_the_declared_pre_shape(aperture, from_closed):
    """The fingertips end at the declared clearance, closing from open or opening from a closed hand."""
    ep = _episode()
    c = ep.site_pos("cup_r/center") + [0, 0, 0.12]
    wps = [(c, 0.0), (c, 1.0), (c, 0.0), (c, 0.0)] if from_closed else [(c, 0.0)]
    plan = replace(waypoint_plan(wps, _start(ep), speed=0.12), open_aperture=aperture)
    ep.execute(plan)
    ep.settle(0.3)
    assert ep.failure is None
    assert S.hand_clearance(ep.model, ep.data) == pytest.approx(aperture, abs=0.001)
    assert ep.info["finger_open_rad"] == pytest.approx(S.open_finger_angle(ep.model, aperture))


def test_bad_open_aperture_is_a_sim_error():
    ep = _episode()
    plan = waypoint_plan([(ep.site_pos("cup_r/center") + [0, 0, 0.12], 0.0)], _start(ep), speed=0.12)
    for bad in (-0.01, float("inf"), 0.5):
        with pytest.raises(SimError):
            ep.execute(replace(plan, open_aperture=bad))


@pytest.mark.slow
def test_pre_shaped_grasp_clears_the_cup_on_the_way_down_and_still_lifts_it():
    ep = _episode()
    c = ep.site_pos("cup_r/center")
    cup = [g for g in ep.geom_ids("cup_r") if ep.model.geom_contype[g] or ep.model.geom_conaffinity[g]]
    gap = [1.0]
    ft = np.zeros(6)

    def watch(e):
        if not e.gripper_closed:  # the descent with the open (pre-shaped) hand
            gap[0] = min(gap[0], *(mujoco.mj_geomDistance(e.model, e.data, f, g, 0.05, ft)
                                   for f in e.finger_geom_ids for g in cup))

    ep.add_observer(watch, 100)
    ep.execute(replace(_pick_then(ep, [(c + [0, 0, 0.10], 1.0)]), open_aperture=CUP_R + 0.012))
    ep.settle(1.0)
    assert ep.failure is None
    assert gap[0] > 0.008  # the fingers came down at least 8 mm from the cup
    assert P.lifted_and_held(ep, "cup_r", 0.08, 1.0)
    assert P.fingers_touching(ep, "cup_r") == 3
