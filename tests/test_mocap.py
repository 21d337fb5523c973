"""OptiTrack Motive CSV import, on a fixture written from the documented layout (tests/fixtures)."""

import re
from pathlib import Path

import numpy as np
import pytest

from scenarios.data.motive import (
    MocapMapping,
    demonstration_from_take,
    load_motive_demos,
    read_motive_csv,
    write_motive_csv,
)
from tpinfer import DataFileError, Frame, ParameterError

FIXTURE = Path(__file__).parent / "fixtures" / "motive_take.csv"


def test_reads_header_bodies_and_markers():
    take = read_motive_csv(FIXTURE)
    assert take.info["Take Name"] == "cuppile_p1_d1" and take.info["Length Units"] == "Millimeters"
    assert take.times.shape == (151,) and take.times[-1] == pytest.approx(2.5)
    assert set(take.rigid_bodies) == {"human", "robot", "object"}  # the Rigid Body Marker column is skipped
    assert set(take.markers) == {"human_hand", "robot_hand"}
    # Motive (X, Y up, Z) in mm -> testbed (X, -Z, Y) in m
    pos, quat = take.rigid_bodies["object"]
    assert np.allclose(pos[0], [0.3, 0.1, 0.75])
    assert np.allclose(take.markers["human_hand"][0], [0.1, -0.2, 0.84])
    assert np.isnan(take.markers["human_hand"][30]).all()  # an occluded frame
    assert np.isnan(take.markers["robot_hand"][0]).all()  # not yet tracked
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)


def test_demonstration_from_the_fixture():
    d = demonstration_from_take(read_motive_csv(FIXTURE), meta={"task": "cuppile"}, source="fixture")
    assert d.human.shape == d.robot.shape == (200, 3)
    assert d.duration == pytest.approx(1.0) and d.meta["robot_duration"] == pytest.approx(1.25)
    assert np.allclose(d.human[0], [0.1, -0.2, 0.84]) and np.allclose(d.human[-1], [0.3, 0.1, 0.795])
    assert np.allclose(d.robot[0], [0.3, 0.3, 1.0]) and np.allclose(d.robot[-1], [0.3, 0.1, 0.885])
    # the occlusion around t = 0.5 s is interpolated: the min-jerk midpoint, within a few mm
    mid = np.array([0.2, -0.05, 0.8175])
    assert np.linalg.norm(d.human[100] - mid) < 0.005
    fr = d.frames
    assert fr["object"].is_rotation() and fr["object"].yaw() == pytest.approx(np.radians(30), abs=1e-6)
    assert np.allclose(fr["object"].b, [0.3, 0.1, 0.75])
    assert abs(abs(fr["robot"].yaw()) - np.pi) < 1e-6 and np.allclose(fr["robot"].b, [0.0, 0.35, 0.75])
    assert fr["human"].yaw() == pytest.approx(0.0, abs=1e-9) and np.allclose(fr["human"].b, [0, -0.35, 0.75])
    assert d.meta["task"] == "cuppile" and d.meta["source"] == "fixture"


def test_world_calibration_and_custom_names(tmp_path):
    text = re.sub(r",object(?=[,\r\n])", ",cup_marker", FIXTURE.read_text().replace("human_hand", "hand_h"))
    (tmp_path / "renamed.csv").write_text(text)
    world = Frame.from_yaw(np.pi / 2, [1.0, 0.0, 0.0])
    m = MocapMapping(frames={"human": "human", "robot": "robot", "object": "cup_marker"}, human_marker="hand_h",
                     world=world)
    (d,) = load_motive_demos([tmp_path / "renamed.csv"], m)
    assert np.allclose(d.human[0], world.apply([0.1, -0.2, 0.84]))
    assert d.frames["object"].yaw() == pytest.approx(np.radians(30) + np.pi / 2)
    assert d.meta["demo"] == 1


def test_layout_variants_read_alike(tmp_path):
    lines = FIXTURE.read_text().splitlines()
    # the label in the first cell ("Type,,Rigid Body,...") and a Parent row (Motive 3)
    variant = lines[:2] + [re.sub(r"^,(Type|Name|ID),", r"\1,,", ln) for ln in lines[2:5]]
    variant += ["Parent,," + ",".join([""] * (lines[2].count(",") - 1))] + lines[5:]
    (tmp_path / "v.csv").write_text("\n".join(variant) + "\n")
    a = demonstration_from_take(read_motive_csv(FIXTURE))
    b = demonstration_from_take(read_motive_csv(tmp_path / "v.csv"))
    assert np.array_equal(a.human, b.human) and a.frames["object"].allclose(b.frames["object"])


def test_write_read_round_trip(tmp_path):
    t = np.linspace(0.0, 1.0, 121)
    q = np.tile([np.cos(0.2), 0.0, 0.0, np.sin(0.2)], (121, 1))  # yaw 0.4 rad about z
    bodies = {n: (np.tile(b, (121, 1)), q) for n, b in (("human", [0, -0.35, 0.75]), ("robot", [0, 0.35, 0.75]),
                                                         ("object", [0.1, 0.0, 0.75]))}
    hand = np.stack([t * 0.2, t * 0.1, 0.8 + 0.0 * t], 1)
    markers = {"human_hand": hand, "robot_hand": hand[::-1]}
    for units in ("Meters", "Millimeters"):
        p = write_motive_csv(tmp_path / f"w_{units}.csv", t, bodies, markers, units=units)
        d = demonstration_from_take(read_motive_csv(p))
        assert np.allclose(d.human[-1], hand[-1], atol=1e-6)
        assert d.frames["object"].yaw() == pytest.approx(0.4, abs=1e-5)


def test_bad_files_raise_data_file_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("hello,world\n1,2\n")
    with pytest.raises(DataFileError, match="Format Version"):
        read_motive_csv(bad)
    euler = FIXTURE.read_text().replace("Quaternion", "XYZ", 1)
    bad.write_text(euler)
    with pytest.raises(DataFileError, match="Quaternion"):
        read_motive_csv(bad)
    bad.write_text(FIXTURE.read_text().replace("Millimeters", "Furlongs", 1))
    with pytest.raises(DataFileError, match="Length Units"):
        read_motive_csv(bad)
    lines = FIXTURE.read_text().splitlines()
    lines[50] = lines[50].replace("0.000120", "abc", 1)
    bad.write_text("\n".join(lines))
    with pytest.raises(DataFileError, match="not a number"):
        read_motive_csv(bad)
    take = read_motive_csv(FIXTURE)
    with pytest.raises(DataFileError, match="no marker 'wrist'"):
        demonstration_from_take(take, MocapMapping(human_marker="wrist"))
    with pytest.raises(DataFileError, match="no rigid body 'table'"):
        demonstration_from_take(take, MocapMapping(frames={"object": "table"}))
    with pytest.raises(DataFileError, match="occluded"):
        demonstration_from_take(take, MocapMapping(max_gap_s=0.01))
    with pytest.raises(ParameterError, match="max_gap_s"):
        MocapMapping(max_gap_s=float("nan"))
    with pytest.raises(DataFileError, match="no files"):
        load_motive_demos([])


def test_mocap_take_is_the_shared_type():
    """MotiveTake is the old name of MocapTake (the C3D reader returns the same type)."""
    from scenarios.data.motive import MocapTake, MotiveTake

    assert MotiveTake is MocapTake and isinstance(read_motive_csv(FIXTURE), MocapTake)
