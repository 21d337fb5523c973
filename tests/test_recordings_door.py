"""Issue 25: every bad recording stops at the door with one line (docs/fault_trials.md, "Recordings (issue 25)").

Each trial is an input a user met: a wrong [world], C3D points written as (0, 0, 0), one hand marker for
both parts, a noisy last sample, a truncated take, wrong units or up axis, an oriented object's first
sample. The inputs are the recording fixtures (``tests/fixtures/make_recordings.py``) changed in one way,
or small synthetic tracks; every refusal is a ``tpinfer.TPInferError`` whose one line names the file,
the demonstration and what to fix (``tpinfer-sim import`` exits 2 with it).
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from scenarios.cli import main
from scenarios.data import Track, import_recordings, load_mapping, rest_for_good, tilt_angles
from scenarios.data.c3d import read_c3d, write_c3d
from scenarios.data.events import lift_off
from scenarios.data.importer import TABLE_MARGIN_M
from scenarios.data.motive import read_motive_csv, write_motive_csv
from scenarios.data.take import bottom_track
from scenarios.layout.feasibility import check_on_table
from scenarios.tasks import get_task

FIX = Path(__file__).parent / "fixtures"
C3D, CSV, MAP = FIX / "cuppile_p1.c3d", FIX / "cuppile_p1_d3.csv", FIX / "cuppile_recordings.toml"
sys.path.insert(0, str(FIX))
from make_recordings import demos as generated_demos  # noqa: E402

DEMO1_END = 14.92  # demos.time of demo 1 in the fixture mapping ends here, in [s]


@pytest.fixture(scope="module")
def generated():
    return generated_demos()


def _only_demo1(s: str) -> str:
    """The fixture mapping with only its first [[demos]] entry (demo 1 of the C3D file)."""
    i = s.index("[[demos]]")
    return s[: s.index("[[demos]]", i + 1)]


def _mapping(tmp_path, edit=lambda s: s, name="m.toml", demo1=True) -> Path:
    p = tmp_path / name
    text = MAP.read_text()
    p.write_text(edit(_only_demo1(text) if demo1 else text))
    return p


def _c3d_copy(tmp_path, change) -> Path:
    """The C3D fixture with ``change(take)`` applied (testbed axes, metres), written under its own name."""
    take = read_c3d(C3D)
    change(take)
    out = tmp_path / "files"
    out.mkdir(exist_ok=True)
    write_c3d(out / C3D.name, take.times, take.markers, units="mm", up="y", resolution=0.1)
    return out / C3D.name


def _refused(capsys, files, mapping, tmp_path) -> str:
    """Runs ``tpinfer-sim import``: it must exit 2 with one line on stderr and write nothing; the line."""
    out = tmp_path / "o.npz"
    rc = main(["import", "cuppile", *map(str, files), "--mapping", str(mapping), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and err.startswith("tpinfer-sim: error: "), (rc, err)
    assert not out.exists()
    return err


# --------------------------------------------------------------------------- 1: the scene off the table
@pytest.mark.parametrize("edit,where", [
    (lambda s: re.sub(r"\[world\].*?yaw_deg = 90.0\n", "", s, flags=re.S), "no [world]"),
    (lambda s: s.replace("yaw_deg = 90.0", "yaw_deg = -90.0"), "yaw sign"),
])
def test_a_scene_off_the_table_is_refused(tmp_path, capsys, edit, where):
    err = _refused(capsys, [C3D], _mapping(tmp_path, edit), tmp_path)
    assert "cuppile_p1.c3d', position 1 demo 1" in err, where
    m = re.search(r"the start of object 'cup_h' at \(.*\) m is (\d\.\d+) m past the edge", err)
    assert m and float(m.group(1)) > 0.3, err
    assert "check [world] in the mapping (origin in [m], the sign of yaw_deg, units)" in err


def test_the_generators_margin_and_the_seats_on_the_edge(tmp_path, capsys):
    """3 cm off in x puts the robot's cup 3 cm inside the edge (the generator keeps 4 cm); 10 cm off in y
    puts the robot seat 10 cm past the edge (a seat lies on it, at most 5 cm out)."""
    assert TABLE_MARGIN_M == inspect.signature(check_on_table).parameters["margin"].default
    err = _refused(capsys, [C3D], _mapping(tmp_path, lambda s: s.replace("[0.7, -0.35, 0.0]", "[0.67, -0.35, 0.0]")),
                   tmp_path)
    assert re.search(r"the start of object 'cup_r' at \(-0\.67\d, .*\) m is only 0\.03\d m inside the edge", err), err
    err = _refused(capsys, [C3D], _mapping(tmp_path, lambda s: s.replace("[0.7, -0.35, 0.0]", "[0.7, -0.25, 0.0]")),
                   tmp_path)
    assert re.search(r"the robot seat's origin at \(-0\.400, 0\.450\) m is 0\.100 m past the edge", err), err


# --------------------------------------------------------------------------- 2: C3D zeros and Motive's empty cells
@pytest.mark.parametrize("resolution", [None, 0.1])
def test_c3d_points_at_exactly_zero_are_gaps(tmp_path, resolution):
    t = np.arange(0.0, 1.0, 0.02)
    x = np.tile([0.1, 0.2, 0.8], (t.size, 1))
    x[10:12] = 0.0  # written as (0, 0, 0) without the residual flag
    x[20] = np.nan  # written with residual -1
    write_c3d(tmp_path / "z.c3d", t, {"m": x}, units="mm", resolution=resolution)
    got = read_c3d(tmp_path / "z.c3d").markers["m"]
    gaps = ~np.isfinite(got).all(axis=1)
    assert list(np.flatnonzero(gaps)) == [10, 11, 20]
    assert np.allclose(got[~gaps], x[0], atol=1e-4)


def test_motive_empty_cells_are_gaps_and_zeros_are_points(tmp_path):
    t = np.arange(0.0, 1.0, 0.02)
    x = np.tile([0.1, 0.2, 0.8], (t.size, 1))
    x[5] = np.nan  # an empty cell
    x[6] = 0.0  # a written zero: a point (Motive leaves occluded cells empty)
    got = read_motive_csv(write_motive_csv(tmp_path / "t.csv", t, {}, {"m": x})).markers["m"]
    assert list(np.flatnonzero(~np.isfinite(got).all(axis=1))) == [5]
    assert np.allclose(got[6], 0.0)


def test_an_import_with_zero_samples_is_not_pulled_to_the_mocap_origin(tmp_path, generated):
    """Before: two (0, 0, 0) samples of the human hand imported as the mocap origin (0.94 m off)."""
    def zeros(take):
        i = np.flatnonzero(np.isfinite(take.markers["human_hand"]).all(axis=1))[40]
        take.markers["human_hand"][i:i + 2] = 0.0
    f = _c3d_copy(tmp_path, zeros)
    assert (~np.isfinite(read_c3d(f).markers["human_hand"]).all(axis=1)).sum() > 0
    (rec,) = import_recordings(get_task("cuppile"), [f], load_mapping(_mapping(tmp_path)))
    assert np.abs(rec.human - generated[0].human).max() < 0.006


# --------------------------------------------------------------------------- 3: one hand marker for both parts
def _one_hand(take):
    h, r = take.markers["human_hand"], take.markers["robot_hand"]
    take.markers["hand"] = np.where(np.isfinite(h).all(axis=1)[:, None], h, r)
    take.markers["hand_copy"] = take.markers["hand"].copy()


def _hands(human, robot):
    return lambda s: s.replace('human = "human_hand"', f'human = "{human}"').replace('robot = "robot_hand"',
                                                                                      f'robot = "{robot}"')


@pytest.mark.parametrize("gap", ["0.1", "2.0"])
def test_one_hand_marker_needs_the_parts_told_apart(tmp_path, capsys, gap):
    """Before: a gap message advising max_gap_s, and with max_gap_s = 2 identical human and robot tracks."""
    f = _c3d_copy(tmp_path, _one_hand)
    m = _mapping(tmp_path, lambda s: _hands("hand", "hand")(s).replace("max_gap_s = 0.1", f"max_gap_s = {gap}"))
    err = _refused(capsys, [f], m, tmp_path)
    assert "hands.human and hands.robot are both 'hand', so the robot's part has no track of its own" in err
    assert "demos.human_time and demos.robot_time are missing" in err and "a second marker" in err
    assert "max_gap_s" not in err


def test_one_hand_marker_with_part_times_imports_distinct_tracks(tmp_path, capsys, generated):
    f = _c3d_copy(tmp_path, _one_hand)
    take = read_c3d(f)
    h = np.flatnonzero(np.isfinite(read_c3d(C3D).markers["human_hand"]).all(axis=1) & (take.times <= DEMO1_END))
    r = np.flatnonzero(np.isfinite(read_c3d(C3D).markers["robot_hand"]).all(axis=1) & (take.times <= DEMO1_END))
    ht, rt = (take.times[h[0]], take.times[h[-1]]), (take.times[r[0]], take.times[r[-1]])
    times = f"human_time = [{ht[0]:.2f}, {ht[1]:.2f}]\nrobot_time = [{rt[0]:.2f}, {rt[1]:.2f}]\n"
    m = _mapping(tmp_path, lambda s: _hands("hand", "hand")(s) + times)
    (rec,) = import_recordings(get_task("cuppile"), [f], load_mapping(m))
    assert np.abs(rec.human - generated[0].human).max() < 0.006
    assert np.abs(rec.robot - generated[0].robot).max() < 0.006
    overlap = f"human_time = [{ht[0]:.2f}, {rt[0] + 1:.2f}]\nrobot_time = [{rt[0]:.2f}, {rt[1]:.2f}]\n"
    err = _refused(capsys, [f], _mapping(tmp_path, lambda s: _hands("hand", "hand")(s) + overlap, "o.toml"), tmp_path)
    assert "overlap; with one marker the robot's part must start after the human's ends" in err


def test_two_names_for_one_movement_are_refused(tmp_path, capsys):
    f = _c3d_copy(tmp_path, _one_hand)
    m = _mapping(tmp_path, lambda s: _hands("hand", "hand_copy")(s).replace("max_gap_s = 0.1", "max_gap_s = 2.0"))
    err = _refused(capsys, [f], m, tmp_path)
    assert "the human's track ('hand') and the robot's ('hand_copy') are the same movement" in err
    assert "demos.human_time and demos.robot_time" in err and "max_gap_s" not in err


# --------------------------------------------------------------------------- 4: a noisy last sample
def _carry(rate: float, rng: np.random.Generator) -> Track:
    """A cup at rest, carried 20 cm over t = 1-2 s (min-jerk), at rest to t = 4 s; 1 mm marker noise."""
    t = np.arange(0.0, 4.0, 1.0 / rate)
    s = np.clip(t - 1.0, 0.0, 1.0)
    x = 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    return Track(t, np.stack([x, 0 * x, 0.05 * np.sin(np.pi * s)], axis=1) + rng.normal(0.0, 0.001, (t.size, 3)))


@pytest.mark.parametrize("rate", [30.0, 50.0, 100.0, 120.0])
@pytest.mark.parametrize("off", [0.004, 0.0057, 0.02])
def test_rest_for_good_ignores_one_noisy_last_sample(rate, off):
    """The last sample 4-5.7 mm off read as 40-57 mm/s before (REST_SPEED is 30 mm/s): no rest, no event."""
    rng = np.random.default_rng(25)
    cup = _carry(rate, rng)
    p = cup.points.copy()
    p[-1] += off * np.array([0.6, 0.0, 0.8])
    noisy = Track(cup.times, p)
    t_lift = lift_off(noisy, "cup", ["human_grasp"], "synthetic")
    assert rest_for_good(noisy, t_lift, "cup", "human_release", "synthetic") == pytest.approx(2.0, abs=0.1)
    assert np.abs(noisy.end_point() - [0.2, 0.0, 0.0]).max() < 0.001  # the placement ignores it too


def test_a_noisy_last_sample_of_the_fixture_imports(tmp_path, generated):
    """Before: 'object 'cup_h' does not come to rest for 0.3 s ...; give events.human_release'."""
    def noisy_end(take):
        x = take.markers["cup_h"]
        i = int(np.flatnonzero(np.isfinite(x).all(axis=1) & (take.times <= DEMO1_END + 1e-9))[-1])
        x[i] += [0.0, 0.0, 0.005]
    (rec,) = import_recordings(get_task("cuppile"), [_c3d_copy(tmp_path, noisy_end)],
                               load_mapping(_mapping(tmp_path)))
    ref = generated[0].meta["instance"]
    assert rec.meta["event_origin"]["human_release"] == "detected"
    assert rec.meta["instance"].carries[0].release == pytest.approx(ref.carries[0].release, abs=0.03)


# --------------------------------------------------------------------------- 5: a take that ends too soon
def test_a_truncated_motive_csv_says_where_the_take_ends(tmp_path, capsys):
    """Before: "object 'cup_r' never leaves its start position ...; give events.robot_grasp"."""
    lines = CSV.read_text().splitlines(keepends=True)
    head = next(i for i, line in enumerate(lines) if line.startswith("Frame,")) + 1
    keep = [line for line in lines[head:] if float(line.split(",")[1]) <= 5.9 + 1e-9]
    (tmp_path / "files").mkdir()
    cut = tmp_path / "files" / CSV.name
    cut.write_text("".join(lines[:head] + keep))
    err = _refused(capsys, [cut], _mapping(tmp_path, demo1=False), tmp_path)
    assert re.search(r"cuppile_p1_d3.csv', position 1 demo 3: the take ends at 5\.90 s, before the demonstration "
                     r"does \(demos.time = \[0\.2, 15\.99\] s\): the file is truncated", err), err
    assert "never leaves" not in err


def test_an_object_track_that_ends_early_says_so_first(tmp_path, capsys):
    def lose_cup_r(take):  # cup_r's marker is lost at 5.9 s, before the robot picks it up
        take.markers["cup_r"][(take.times > 5.9) & (take.times <= DEMO1_END + 0.1)] = np.nan
    err = _refused(capsys, [_c3d_copy(tmp_path, lose_cup_r)], _mapping(tmp_path), tmp_path)
    assert re.search(r"the track of object 'cup_r' ends at 5\.9\d s, 9\.\d\d s before the demonstration does "
                     r"\(14\.92 s\): track its marker to the end", err), err
    assert "; within its track, object 'cup_r' never leaves its start position" in err


# --------------------------------------------------------------------------- 6: units and up axis first
@pytest.mark.parametrize("files,edit,cause,fix", [
    ([C3D], lambda s: s.replace("# units: omitted", 'units = "cm"  #'), 'the units: read in "mm"',
     'write units = "mm" in the mapping (the file\'s POINT:UNITS say \'mm\')'),
    ([C3D], lambda s: s.replace('up = "y"', 'up = "z"'), 'the up axis: with up = "y"', 'write up = "y"'),
    ([CSV], lambda s: s.replace('up = "y"', 'up = "z"'), 'the up axis: with up = "y"', 'write up = "y"'),
    ([C3D], lambda s: s.replace("[0.7, -0.35, 0.0]", "[0.7, -0.35, 0.3]"), "the z of [world] origin",
     "add -0.300 to the z of [world] origin"),
])
def test_units_and_up_axis_are_checked_before_events(tmp_path, capsys, files, edit, cause, fix):
    """Before: messages about events ('cup_h does not come to rest') or the Jaco base's reach."""
    m = _mapping(tmp_path, edit, demo1=files[0] == C3D)
    err = _refused(capsys, files, m, tmp_path)
    assert "the scene is not a table top: the seats' origins lie at" in err
    assert f"likely cause: {cause}" in err and fix in err, err
    assert "events" not in err and "Jaco" not in err


def test_an_object_not_standing_on_the_table_names_its_at(tmp_path, capsys):
    err = _refused(capsys, [C3D], _mapping(tmp_path, lambda s: s.replace('cup_h = { marker = "cup_h", at = "centre" }',
                                                                         'cup_h = { marker = "cup_h", at = "top" }')),
                   tmp_path)
    assert re.search(r"object 'cup_h' starts with its bottom at z = 0\.70\d m, 0\.045 m below the table top", err)
    assert 'at = "centre" would stand it on the table' in err


# --------------------------------------------------------------------------- 7: an oriented object's start
def test_an_oriented_start_comes_from_its_rest_not_its_first_sample():
    """A bottle (tracked at its spout, 25 cm up) at rest 0.5 s, then lifted; its first sample tilted by
    10 mrad: the bottom and the tilt come from the robust mean of the rest (before: 2.5 mm and 10 mrad off)."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 1.5, 0.01)
    h = 0.25
    ang = rng.normal(0.0, 0.0005, t.size)  # 0.5 mrad orientation noise about x
    ang[0] = 0.01
    rot = np.stack([[[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]] for a in ang])
    lift = np.clip(t - 0.5, 0.0, None)[:, None] * [0.1, 0.0, 0.2]
    bottom_true = np.array([0.1, 0.2, 0.75]) + lift  # the spout sits on the body's axis, h above the bottom
    spout = bottom_true + h * (rot @ [0.0, 0.0, 1.0]) + rng.normal(0.0, 0.0002, (t.size, 3))
    tracked = Track(t, spout, rot)
    first_sample_bottom = spout - h * (rot @ (rot[0].T @ [0.0, 0.0, 1.0]))  # the former rule
    assert np.linalg.norm(first_sample_bottom[1:50].mean(axis=0) - bottom_true[0]) > 0.002
    bottom = bottom_track(tracked, h)
    assert np.linalg.norm(bottom.start_point() - bottom_true[0]) < 0.0003
    assert np.abs(tilt_angles(bottom, t[1:50])).max() < 0.003
