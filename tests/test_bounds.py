"""Every flag and file has its bounds checked before any work: one line on stderr, exit 2 (issue 25)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scenarios.cli import main
from scenarios.data import npz as dataset
from scenarios.episode import demonstrations

HERE = Path(__file__).resolve().parent
F = str(HERE / "fixtures" / "faulty_methods.py")
LAYOUT = {"name": "mine", "human_xy": [0.0, -0.35], "human_yaw": 1.5708, "robot_xy": [0.0, 0.35], "robot_yaw": -1.5708}


def _one_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("tpinfer-sim: error:"), err
    for n in needles:
        assert n in err, (n, err)
    return err


@pytest.mark.parametrize("argv,needles", [
    (["run", "cuppile", "--episode-timeout", "1e12"], ["7 days"]),
    (["run", "cuppile", "--observe", "0.7", "--replan-hz", "1e9"], ["--replan-hz", "100"]),
    (["run", "cuppile", "--video", "/proc/nope.mp4"], ["--video", "cannot write"]),
    (["run", "cuppile", "--method", f"{F}:BrokenConstructor"], ["BrokenConstructor", "constructor"]),
    (["eval", "--tasks", "cuppile", "--methods", f"tp-planar,{F}:BrokenConstructor", "--quiet"], ["constructor"]),
    (["run", "cuppile", "--method", "tp-auto(bogus=1)"], ["bogus"]),
])
def test_bad_flags_stop_at_the_door(argv, needles, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's own errors exit from the parser
        status = exc.code
    assert status == 2
    _one_line(capsys, *needles)


def test_a_video_path_that_is_a_folder_is_refused(tmp_path, capsys):
    (tmp_path / "v.mp4").mkdir()
    assert main(["run", "cuppile", "--video", str(tmp_path / "v.mp4")]) == 2
    _one_line(capsys, "is a folder")


@pytest.mark.parametrize("field,value,needle", [
    ("jitter", float("inf"), "jitter must be a finite number"),
    ("jitter", -0.5, "jitter must be >= 0"),
    ("robot_cup", [float("nan"), 0.2], "robot_cup must be a list of 2 finite numbers"),
])
def test_bad_layout_fields_name_the_file_the_layout_and_the_field(field, value, needle, tmp_path, capsys):
    path = tmp_path / "mine.json"
    path.write_text(json.dumps([{**LAYOUT, field: value}]))  # json writes Infinity / NaN as Python reads them
    assert main(["run", "cuppile", "--setups", str(path)]) == 2
    _one_line(capsys, str(path), "setup 1 ('mine')", needle)


def test_a_setups_file_of_too_many_layouts_is_refused_at_once(tmp_path, capsys):
    path = tmp_path / "many.json"
    path.write_text(json.dumps([{**LAYOUT, "name": f"l{i}"} for i in range(60_000)]))
    assert main(["eval", "--tasks", "cuppile", "--setups", str(path), "--positions", "1", "--demos", "1",
                 "--quiet", "--out", str(tmp_path / "out")]) == 2
    _one_line(capsys, "60000 layouts", "at most 1000")


@pytest.mark.parametrize("radii", ["0", "-1", "nan", "inf"])
def test_validate_refuses_a_shift_that_is_not_a_positive_number(radii, tmp_path, capsys):
    path = tmp_path / "one.npz"
    dataset.save_demos(path, demonstrations("drink", 1, 0)[:1])
    assert main(["validate", str(path), "--shift-radii", radii]) == 2
    _one_line(capsys, "--shift-radii")


def test_a_results_line_of_the_wrong_types_is_named_on_resume(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    bad = {"task": "cuppile", "position": 1, "demo": "one", "protocol": "test2", "method": "oracle", "seed": 0}
    (out / "results.jsonl").write_text(json.dumps(bad) + "\n" + json.dumps({**bad, "demo": 2}) + "\n")
    assert main(["eval", "--tasks", "cuppile", "--methods", "oracle", "--positions", "1", "--demos", "1",
                 "--protocols", "test2", "--quiet", "--out", str(out)]) == 2
    _one_line(capsys, "line 1", "demo must be an integer")


def test_data_and_setups_exclude_each_other_and_a_task_the_data_lacks_is_named(tmp_path, capsys):
    path = tmp_path / "drink.npz"
    dataset.save_demos(path, demonstrations("drink", 1, 0)[:2])
    layouts = tmp_path / "mine.json"
    layouts.write_text(json.dumps([LAYOUT]))
    assert main(["eval", "--data", str(path), "--setups", str(layouts), "--quiet", "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys, "--data and --setups")
    assert main(["eval", "--data", str(path), "--tasks", "cuppile", "--quiet", "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys, "no demonstration of cuppile", "drink")


def test_an_exception_whose_message_fails_is_still_the_methods_failure(capsys):
    assert main(["run", "cuppile", "--method", f"{F}:UnprintableError", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["failure"] == "method predict failed: Weird" and rec["success"] is False
