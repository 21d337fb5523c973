"""Bring your own recordings: mapping, C3D, the event rule, the import and its replay (tests/fixtures).

The fixtures (``tests/fixtures/make_recordings.py``) are cuppile position 1,
demos 1-3 *generated* by the testbed, written as a C3D file (demos 1, 2) and
a Motive CSV file (demo 3) in mm, Y up, 50 Hz, with marker gaps, in a mocap
frame turned 90 deg; the import must give back the generated demonstrations
within a few mm, and their instances must replay physically.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from scenarios.cli import main
from scenarios.data import (
    LEAVE_DIST_M,
    REST_DWELL_S,
    EventDetectionError,
    MappingError,
    Track,
    import_recordings,
    lift_off,
    load_mapping,
    mapping_from_dict,
    rest_for_good,
    rest_start_before,
    tilt_angles,
    touch_down,
)
from scenarios.data.c3d import read_c3d, write_c3d
from scenarios.layout.instance import instance_of
from scenarios.tasks import get_task

FIX = Path(__file__).parent / "fixtures"
C3D, CSV, MAP = FIX / "cuppile_p1.c3d", FIX / "cuppile_p1_d3.csv", FIX / "cuppile_recordings.toml"
sys.path.insert(0, str(FIX))
from make_recordings import GAP_S, LEAD_S  # noqa: E402
from make_recordings import demos as generated_demos  # noqa: E402


@pytest.fixture(scope="module")
def generated():
    return generated_demos()


@pytest.fixture(scope="module")
def imported():
    return import_recordings(get_task("cuppile"), [C3D, CSV], load_mapping(MAP))


# --------------------------------------------------------------------------- readers and mapping
def test_c3d_reader_rate_units_and_occlusions():
    take = read_c3d(C3D)
    assert take.info["rate"] == "50" and take.info["units"] == "mm"
    assert np.allclose(np.diff(take.times), 0.02)
    assert {"human_hand", "robot_hand", "cup_h", "cup_r", "object_o", "object_x", "object_y"} <= set(take.markers)
    hand = take.markers["human_hand"]
    tracked = np.flatnonzero(np.isfinite(hand).all(axis=1))
    inner = np.isnan(hand[tracked[0]:tracked[-1]]).any(axis=1)
    assert inner.any()  # the fixture's short gaps (residual -1) read as NaN
    # mm -> m and Y up -> Z up: the seat markers lie near the table top (z ~ 0.75 in the world, the
    # mocap origin is on the floor)
    assert np.nanmean(take.markers["human_o"][:, 2]) == pytest.approx(0.75, abs=0.002)
    cm = read_c3d(C3D, units="cm")  # the mapping's units override POINT:UNITS
    assert np.nanmean(cm.markers["human_o"][:, 2]) == pytest.approx(7.5, abs=0.02)


def test_mapping_file_is_typed():
    m = load_mapping(MAP)
    assert m.task == "cuppile" and m.up == "y" and m.units is None and m.max_gap_s == 0.1
    assert m.frames["object"].rigid_body == "object" and m.frames["object"].markers == ("object_o", "object_x",
                                                                                         "object_y")
    assert m.objects["cup_h"].at == "centre" and m.objects["cup_h"].height_of_point("cup") == pytest.approx(0.045)
    assert [(d.file, d.demo) for d in m.demos] == [("cuppile_p1.c3d", 1), ("cuppile_p1.c3d", 2),
                                                    ("cuppile_p1_d3.csv", 3)]
    assert m.world.yaw() == pytest.approx(np.pi / 2) and np.allclose(m.world.b, [0.7, -0.35, 0.0])


@pytest.mark.parametrize("change,match", [
    ({"colour": "red"}, r"unknown key 'colour'"),
    ({"units": "inch"}, r"units = 'inch'"),
    ({"up": "x"}, r"up = 'x'"),
    ({"frames": {"robot": {"rigid_body": "robot"}}}, r"frames.human is missing"),
    ({"objects": {"cup_h": {"marker": "cup_h", "at": "middle"}}}, r"objects.cup_h.at"),
    ({"demos": [{"file": "a.c3d", "time": [2.0, 1.0], "position": 1, "demo": 1}]}, r"demos\[0\].time"),
    ({"demos": [{"file": "a.c3d", "time": [0, 1], "position": 1, "demo": 1}] * 2}, r"more than once"),
    ({"hands": {"human": "h"}}, r"hands.robot'.*missing"),
])
def test_bad_mappings_name_the_key(change, match):
    base = {"task": "cuppile", "hands": {"human": "h", "robot": "r"},
            "frames": {"human": {"rigid_body": "human"}, "robot": {"rigid_body": "robot"}},
            "demos": [{"file": "a.c3d", "time": [0.0, 1.0], "position": 1, "demo": 1}]}
    with pytest.raises(MappingError, match=match):
        mapping_from_dict({**base, **change}, "m.toml")


# --------------------------------------------------------------------------- the event rule
def _track(rate=100.0, dur=4.0, t_move=(1.0, 2.0), rng=None):
    """A cup resting at the origin, lifted and moved 20 cm on a min-jerk path over ``t_move``, then at rest."""
    t = np.arange(0.0, dur, 1.0 / rate)
    s = np.clip((t - t_move[0]) / (t_move[1] - t_move[0]), 0.0, 1.0)
    x = 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    p = np.stack([x, 0 * x, 0.05 * np.sin(np.pi * s)], axis=1)
    if rng is not None:
        p = p + rng.normal(0.0, 0.001, p.shape)
    return Track(t, p)


@pytest.mark.parametrize("rate", [50.0, 100.0])
def test_event_rule_on_a_synthetic_carry(rate):
    """Lift-off and rest within a few samples of the known times, with 1 mm marker noise."""
    cup = _track(rate, rng=np.random.default_rng(3))
    t_lift = lift_off(cup, "cup", ["human_grasp"], "synthetic")
    assert 0.85 < t_lift <= 1.1
    assert rest_for_good(cup, t_lift, "cup", "human_release", "synthetic") == pytest.approx(2.0, abs=0.1)
    # the hand rests at the cup from 0.4 s (it arrived then) until the lift-off: the grasp is its arrival
    t = cup.times
    hand_x = np.where(t < 0.4, -0.1 + 0.1 * np.clip(t / 0.4, 0, 1), cup.points[:, 0])
    hand = Track(t, np.stack([hand_x, cup.points[:, 1], cup.points[:, 2]], axis=1))
    assert rest_start_before(hand, t_lift) == pytest.approx(0.4, abs=0.12)


def test_event_rule_refuses_what_it_cannot_see():
    still = Track(np.arange(0, 2, 0.01), np.zeros((200, 3)) + [0.0, 0.0, 0.75])
    with pytest.raises(EventDetectionError, match=r"never leaves .* give events.human_grasp and events.human_release"):
        lift_off(still, "object 'cup_h'", ["human_grasp", "human_release"], "x")
    moving = _track(t_move=(1.0, 3.9))  # still moving when the recording ends
    with pytest.raises(EventDetectionError, match=rf"rest for {REST_DWELL_S} s .* give events.robot_release"):
        rest_for_good(moving, 1.0, "object 'cup_r'", "robot_release", "x")
    with pytest.raises(EventDetectionError, match="give events.robot_write"):
        touch_down(still, 0.70, "paper", "x")
    assert touch_down(_track(), 0.0 + 0.001, "paper", "x") < 1.05  # at z = 0 until the lift
    assert LEAVE_DIST_M == 0.01


def test_tilt_from_orientation():
    """A bottle upright at rest for 0.3 s, then turned about x by a known angle: tilt = that angle, from its
    upright rest (issue 25: the reference is the rest before it moves, not the first sample)."""
    t = np.arange(0.0, 1.3, 0.02)
    ang = np.clip(1.5 * (t - 0.3), 0.0, None)
    rot = np.stack([[[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]] for a in ang])
    bottle = Track(t, np.zeros((t.size, 3)), rot)
    assert np.allclose(tilt_angles(bottle, t), ang, atol=1e-9)


# --------------------------------------------------------------------------- the import
def test_imported_demonstrations_match_the_generated_ones(imported, generated):
    assert [d.meta["demo"] for d in imported] == [1, 2, 3]
    for got, ref in zip(imported, generated, strict=True):
        gi, ri = instance_of(got), instance_of(ref)
        assert np.abs(got.human - ref.human).max() < 0.006  # 1 mm marker noise, 50 Hz, gaps
        assert np.abs(got.robot - ref.robot).max() < 0.006
        assert got.duration == pytest.approx(ref.duration, abs=0.03)
        assert gi.robot_duration == pytest.approx(ri.robot_duration, abs=0.05)
        for name in ("human", "robot", "object"):
            assert np.abs(got.frames[name].b - ref.frames[name].b).max() < 0.002
            assert got.frames[name].yaw() == pytest.approx(ref.frames[name].yaw(), abs=np.radians(0.5))
        for o in ri.objects:
            assert np.abs(np.subtract(gi.object(o.name).pos, o.pos)).max() < 0.002
        for name, p in ri.placements.items():
            assert np.abs(np.subtract(gi.placements[name], p)).max() < 0.003
        assert gi.carries[0].obj == "cup_h" and gi.carries[0].grasp == pytest.approx(0.0, abs=0.03)
        assert gi.carries[0].release == pytest.approx(ri.carries[0].release, abs=0.03)
        for ev in ("robot_grasp", "robot_release"):
            assert gi.events[ev] == pytest.approx(ri.events[ev], abs=0.02)
        assert abs(gi.task_point - ri.task_point) <= 2
        assert np.abs(got.gripper - ref.gripper).sum() <= 6  # a few steps at the switches
        assert got.meta["event_origin"]["robot_release"] == "detected"


def test_cli_import_writes_the_data_file(tmp_path, capsys):
    from scenarios.data.npz import load_demos

    out = tmp_path / "rec.npz"
    assert main(["import", "cuppile", str(C3D), str(CSV), "--mapping", str(MAP), "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("wrote 3 recorded demonstrations of cuppile") and line.count("\n") == 0
    back = load_demos(out)
    assert len(back) == 3 and instance_of(back[2]).task == "cuppile" and back[2].meta["source"] == CSV.name


@pytest.mark.slow
def test_imported_instances_replay_both_ways(imported):
    """The oracle of an imported demonstration succeeds physically; shifted by 1.5 cup radii it fails."""
    from scenarios.episode.execute import execute_trajectory

    task = get_task("cuppile")
    for d in (imported[0], imported[2]):  # one from the C3D file, one from the CSV
        res = execute_trajectory(task, d, d.robot, d.gripper)
        assert res.failure is None and res.success, (d.meta["source"], res.predicates)
    d = imported[2]
    tp = task.task_point(d)
    outward = d.robot[tp, :2] - np.asarray(task.scene(d).robot_base)[:2]
    res = execute_trajectory(task, d, task.shifted_robot(d, 1.5 * task.cup_radius, direction=outward), d.gripper)
    assert not res.success, res.predicates


# --------------------------------------------------------------------------- every missing-data case, via the CLI
def _run(capsys, files, mapping, tmp_path):
    rc = main(["import", "cuppile", *map(str, files), "--mapping", str(mapping), "--out", str(tmp_path / "o.npz")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and err.startswith("tpinfer-sim: error: "), (rc, err)
    assert not (tmp_path / "o.npz").exists()
    return err


def _mapping(tmp_path, edit=lambda s: s, name="m.toml"):
    p = tmp_path / name
    p.write_text(edit(MAP.read_text()))
    return p


def _c3d_copy(tmp_path, change):
    """The C3D fixture with ``change(take)`` applied, written to tmp_path under the same name."""
    take = read_c3d(C3D)
    change(take)
    write_c3d(tmp_path / C3D.name, take.times, take.markers, units="mm", up="y", resolution=0.1)
    return tmp_path / C3D.name


def _demo1_window():
    m = load_mapping(MAP)
    return m.demos[0].time


def test_cli_occluded_frame_marker(tmp_path, capsys):
    a, b = _demo1_window()

    def hide(take):
        take.markers["object_x"][(take.times >= a - 0.01) & (take.times <= b + 0.01)] = np.nan
    f = _c3d_copy(tmp_path, hide)
    err = _run(capsys, [f], _mapping(tmp_path), tmp_path)
    assert "cuppile_p1.c3d" in err and "position 1 demo 1" in err
    assert "marker 'object_x' of frame 'object' is occluded for the whole demonstration" in err


def test_cli_long_gap_names_marker_and_span(tmp_path, capsys):
    a, _ = _demo1_window()

    def gap(take):
        take.markers["human_hand"][(take.times >= a + 1.0) & (take.times <= a + 1.3)] = np.nan
    err = _run(capsys, [_c3d_copy(tmp_path, gap)], _mapping(tmp_path), tmp_path)
    assert re.search(r"marker 'human_hand' is occluded for 0\.3\d* s, from t = 0\.980 s to 1\.320 s", err), err
    assert "max_gap_s" in err


def test_cli_object_not_in_mapping(tmp_path, capsys):
    m = _mapping(tmp_path, lambda s: s.replace('cup_r = { marker = "cup_r", at = "centre" }\n', ""))
    err = _run(capsys, [C3D], m, tmp_path)
    assert "no start pose for object 'cup_r'" in err and "add objects.cup_r" in err


def test_cli_demonstration_shorter_than_the_task_needs(tmp_path, capsys, generated):
    d3 = generated[2]
    inst = instance_of(d3)
    start = load_mapping(MAP).demos[2].time[0]
    release = start + LEAD_S + d3.duration + GAP_S + inst.events["robot_release"] * inst.robot_duration
    m = _mapping(tmp_path, lambda s: s.replace("time = [0.20, 15.99]", f"time = [0.20, {release + 0.45:.2f}]"))
    err = _run(capsys, [CSV], m, tmp_path)
    assert "cuppile_p1_d3.csv" in err and "demo 3" in err
    assert "shorter than cuppile needs" in err and "extend demos.time" in err


def test_cli_event_that_cannot_be_detected_and_its_fix(tmp_path, capsys):
    a, b = _demo1_window()

    def freeze(take):  # the human's cup never moves: its grasp and release cannot be detected
        w = (take.times >= a) & (take.times <= b)
        take.markers["cup_h"][w] = np.nanmean(take.markers["cup_h"][w][:5], axis=0)
    f = _c3d_copy(tmp_path, freeze)
    only_demo1 = lambda s: s[: s.index("[[demos]]")] + s[s.index("[[demos]]"): s.index("[[demos]]", s.index(  # noqa
        "[[demos]]") + 1)]
    err = _run(capsys, [f], _mapping(tmp_path, only_demo1), tmp_path)
    assert "object 'cup_h' never leaves its start position" in err
    assert "give events.human_grasp and events.human_release" in err
    # what the message says to add makes it importable
    fixed = _mapping(tmp_path, lambda s: only_demo1(s) + "[demos.events]\nhuman_grasp = 0.3\nhuman_release = 2.4\n",
                     "fixed.toml")
    (rec,) = import_recordings(get_task("cuppile"), [f], load_mapping(fixed))
    assert rec.meta["event_origin"]["human_release"] == "mapping"
    assert instance_of(rec).carries[0].release == pytest.approx((2.4 - 0.3) / rec.duration, abs=0.02)


def test_cli_bad_mapping_key(tmp_path, capsys):
    err = _run(capsys, [C3D], _mapping(tmp_path, lambda s: s.replace("[hands]", "[hands]\nleft = \"x\"")), tmp_path)
    assert "unknown key 'hands.left'" in err and "hands takes human, robot" in err
    err = _run(capsys, [CSV], _mapping(tmp_path, lambda s: s + "[demos.events]\nhuman_lift = 1.0\n"), tmp_path)
    assert "events.human_lift" in err and "its events are human_grasp, human_release" in err


def test_cli_files_of_the_wrong_type(tmp_path, capsys):
    txt = tmp_path / "take.txt"
    txt.write_text("hello")
    err = _run(capsys, [txt], _mapping(tmp_path), tmp_path)
    assert "cannot be imported; give Motive CSV exports (.csv) or C3D files (.c3d)" in err
    bad = tmp_path / C3D.name
    bad.write_text("not a c3d file at all" * 40)
    err = _run(capsys, [bad], _mapping(tmp_path), tmp_path)
    assert "not a readable C3D file" in err
    err = _run(capsys, [C3D], tmp_path / "map.yaml", tmp_path)
    assert "give a .toml or .json mapping file" in err
    err = _run(capsys, [CSV], _mapping(tmp_path, lambda s: s.replace("cuppile_p1_d3.csv", "other.csv")), tmp_path)
    assert "no [[demos]] entry has file = 'cuppile_p1_d3.csv'" in err
