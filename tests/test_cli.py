"""The tpinfer-sim command line: user errors exit 2 with one line; run, execute, eval, view."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from test_protocol import DESIGN_KEYS, fake_physics, fake_task  # noqa: F401  (fixtures)

from scenarios import episode as protocol
from scenarios.cli import main

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.usefixtures("fake_task")


def _one_error_line(capsys, code, argv, match):
    rc = main(argv) if code is None else code
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tpinfer-sim: error: "), err
    assert match in lines[0], lines[0]
    assert "Traceback" not in err


def _usage_error(capsys, argv, match):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    _one_error_line(capsys, exc.value.code, argv, match)


@pytest.mark.parametrize(("argv", "match"), [
    (["run", "nosuchtask"], "unknown task 'nosuchtask'"),
    (["run", "fake_line", "--method", "nosuch"], "unknown method 'nosuch'"),
    (["run", "fake_line", "--position", "7"], "position 7 is out of range"),
    (["run", "fake_line", "--demo", "0"], "demonstration 0 is out of range"),
    (["run", "fake_line", "--method", "no_such_mod_xyz:Cls"], "cannot import module"),
    (["run", "fake_line", "--method", "examples.my_method:Missing"], "no attribute 'Missing'"),
    (["eval", "--tasks", "fake_line", "--methods", "tp,bogus"], "unknown method 'bogus'"),
    (["execute", "fake_line", "--position", "1", "--demo", "1", "--trajectory", "/no/such.npz"], "no such file"),
    (["run", "fake_line", "--video", "/no/such/dir/ep.mp4"], "does not exist"),
])
def test_user_errors_exit_2_with_one_line(capsys, monkeypatch, argv, match):
    monkeypatch.chdir(ROOT)
    _one_error_line(capsys, None, argv, match)


def test_argparse_errors_are_one_line_too(capsys):
    _usage_error(capsys, ["run"], "the following arguments are required: task")
    _usage_error(capsys, ["run", "cuppile", "--position", "two"], "invalid int value")
    _usage_error(capsys, ["eval", "--positions", "1,x"], "expected numbers")
    _usage_error(capsys, ["frobnicate"], "invalid choice")


def test_unreadable_trajectory_files(capsys, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip file")
    _one_error_line(capsys, None, ["execute", "fake_line", "--position", "1", "--demo", "1",
                                   "--trajectory", str(bad)], "not an npz file (not a zip archive)")
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, robot=np.zeros((10, 2)), gripper=np.zeros(10))
    _one_error_line(capsys, None, ["execute", "fake_line", "--position", "1", "--demo", "1",
                                   "--trajectory", str(wrong)], "robot must be (T, 3)")
    missing = tmp_path / "missing.npz"
    np.savez(missing, robot=np.zeros((10, 3)))
    _one_error_line(capsys, None, ["execute", "fake_line", "--position", "1", "--demo", "1",
                                   "--trajectory", str(missing)], "missing array(s) gripper")


def test_view_without_display_says_so(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    _one_error_line(capsys, None, ["view", "fake_line"], "needs a display")


def test_run_json_has_the_design_keys(capsys, fake_physics):  # noqa: F811
    assert main(["run", "fake_line", "--position", "2", "--demo", "3", "--method", "oracle",
                 "--protocol", "test1", "--seed", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert DESIGN_KEYS <= set(out)
    assert (out["position"], out["demo"], out["method"], out["protocol"], out["seed"]) == (2, 3, "oracle",
                                                                                          "test1", 4)
    assert out["success"] is True and out["failure"] is None


def test_run_human_summary(capsys, fake_physics, tmp_path):  # noqa: F811
    video = tmp_path / "ep.mp4"
    assert main(["run", "fake_line", "--method", "mean", "--video", str(video)]) == 0
    out = capsys.readouterr().out
    assert "success: no" in out and "on_top no" in out and f"video: {video}" in out
    assert "task-point error" in out and "RMSE" in out


def test_user_method_from_the_example_runs(capsys, fake_physics, monkeypatch):  # noqa: F811
    monkeypatch.chdir(ROOT)
    assert main(["run", "fake_line", "--method", "examples/my_method.py:NearestDemo", "--protocol", "test1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "examples/my_method.py:NearestDemo"
    assert out["success"] is True and out["rmse_m"] == pytest.approx(0.0, abs=1e-12)


def test_execute_the_demonstration_and_a_shifted_copy(capsys, fake_physics, tmp_path):  # noqa: F811
    demo = protocol.demonstrations("fake_line", 1, 0)[2]
    good, bad = tmp_path / "good.npz", tmp_path / "bad.npz"
    np.savez(good, robot=demo.robot, gripper=demo.gripper)
    np.savez(bad, robot=demo.robot + [0.04, 0.0, 0.0], gripper=demo.gripper)
    assert main(["execute", "fake_line", "--position", "1", "--demo", "3", "--trajectory", str(good),
                 "--json"]) == 0
    ok = json.loads(capsys.readouterr().out)
    assert main(["execute", "fake_line", "--position", "1", "--demo", "3", "--trajectory", str(bad),
                 "--json"]) == 0
    off = json.loads(capsys.readouterr().out)
    assert ok["success"] is True and ok["task_error_m"] == 0.0
    assert off["success"] is False and off["task_error_m"] == pytest.approx(0.04)


def test_eval_writes_results_summary_and_report(capsys, fake_physics, tmp_path):  # noqa: F811
    out = tmp_path / "ev"
    argv = ["eval", "--tasks", "fake_line", "--methods", "tp,oracle", "--positions", "1", "--demos", "1-2",
            "--workers", "1", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 2 * 2 * 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks"]["fake_line"]["oracle"]["test1"]["success_rate"] == 1.0
    assert (out / "report.md").exists() and (out / "plots" / "success.png").exists()
    assert "fake_line  oracle   success test1 1.00 [0.34, 1.00] (2/2)" in printed
    assert main(argv) == 0  # resume: nothing left to do, nothing appended
    assert len((out / "results.jsonl").read_text().splitlines()) == 8
    assert "resuming: 8 of 8 episodes already in" in capsys.readouterr().err
    with open(out / "results.jsonl", "a") as fh:
        fh.write('{"task": "fake_line", "position": 1, "demo": 9, "protocol": "test1", "method": "tp", "seed": 0}\n')
    assert main([*argv, "--fresh"]) == 0  # recompute: the old file (and its stray line) is gone
    assert len((out / "results.jsonl").read_text().splitlines()) == 8
    assert "resuming" not in capsys.readouterr().err


def test_console_script_error_is_one_line_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "scenarios.cli", "run", "nosuchtask"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith("tpinfer-sim: error: unknown task 'nosuchtask'")


# ---------------------------------------------------------------- real tasks and physics, end to end
def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("tpinfer-sim")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "scenarios.cli"]


@pytest.mark.slow
def test_real_run_oracle_succeeds_and_shifted_trajectory_fails(tmp_path):
    proc = subprocess.run([*_cli(), "run", "cuppile", "--position", "1", "--demo", "2", "--method", "oracle",
                           "--protocol", "test1", "--json"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "MUJOCO_GL": "egl"})
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert DESIGN_KEYS <= set(res)
    assert res["success"] is True and res["failure"] is None, res
    assert res["task_error_m"] == 0.0 and res["sim_time_s"] > 1.0 and all(res["predicates"].values())

    task = protocol.resolve_task("cuppile")
    demo = protocol.demonstrations(task, 1, 0)[1]
    shifted = task.shifted_robot(demo, 0.05, np.random.default_rng(0))  # 5 cm off at the task point
    npz = tmp_path / "shifted.npz"
    np.savez(npz, robot=shifted, gripper=demo.gripper)
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["execute", "cuppile", "--position", "1", "--demo", "2", "--trajectory", str(npz),
                     "--json"]) == 0
    off = json.loads(buf.getvalue())
    assert off["success"] is False and off["task_error_m"] == pytest.approx(0.05, abs=0.005), off


@pytest.mark.slow
def test_real_eval_on_two_workers(tmp_path, capsys):
    out = tmp_path / "ev"
    argv = ["eval", "--tasks", "cuppile", "--methods", "oracle,mean", "--positions", "1", "--demos", "1",
            "--protocols", "test2", "--workers", "2", "--quiet", "--no-plots", "--out", str(out)]
    assert main(argv) == 0
    results = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert sorted(r["method"] for r in results) == ["mean", "oracle"]
    by = {r["method"]: r for r in results}
    assert by["oracle"]["success"] is True and by["oracle"]["rmse_m"] == 0.0
    assert by["mean"]["rmse_m"] > 0.0 and by["mean"]["sim_time_s"] > 1.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks"]["cuppile"]["oracle"]["test2"]["success_rate"] == 1.0
    assert "| cuppile | oracle | n/a | 1.00 [0.21, 1.00] (1/1) |" in (out / "report.md").read_text()


def test_bench_prints_the_merged_figures(capsys, monkeypatch):
    import scenarios.bench

    seen = {}

    def fake_bench(quick=False):
        seen["quick"] = quick
        return {"tp_fit_ms": 1.5, "physics_step_us": 20.0}

    monkeypatch.setattr(scenarios.bench, "run_bench", fake_bench)
    assert main(["bench", "--json", "--quick"]) == 0
    assert json.loads(capsys.readouterr().out) == {"tp_fit_ms": 1.5, "physics_step_us": 20.0}
    assert seen["quick"] is True
    assert main(["bench"]) == 0
    assert "tp_fit_ms        1.5" in capsys.readouterr().out


class _FakeViewer:
    """Stands in for mujoco.viewer's passive handle: counts syncs, 'closed' by the user after the episode."""

    def __init__(self, model, data):
        self.model, self.data, self.syncs, self.polls = model, data, 0, 0

    def is_running(self):
        self.polls += 1
        return self.syncs < 10_000 and self.polls <= self.syncs + 3

    def sync(self):
        self.syncs += 1


@pytest.mark.slow
def test_view_drives_the_passive_viewer_through_a_real_episode(capsys, monkeypatch):
    import mujoco.viewer

    opened = []

    def launch_passive(model, data):
        opened.append(_FakeViewer(model, data))
        return opened[-1]

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    assert main(["view", "cuppile", "--method", "oracle", "--protocol", "test1", "--speed", "1000"]) == 0
    out = capsys.readouterr().out
    assert len(opened) == 1 and opened[0].syncs > 100  # 60 Hz over a ~15 s episode
    assert "success: yes" in out


def test_demos_writes_the_design_schema(capsys, tmp_path):
    out = tmp_path / "cuppile.npz"
    assert main(["demos", "cuppile", "--seed", "5", "--positions", "1,2", "--out", str(out)]) == 0
    assert "wrote 18 demonstrations of cuppile" in capsys.readouterr().out
    with np.load(out, allow_pickle=False) as data:
        assert data["human"].shape == data["robot"].shape == (18, 200, 3)
        assert data["gripper"].shape == (18, 200) and list(data["position"]) == [1] * 9 + [2] * 9
        assert list(data["demo"]) == list(range(1, 10)) * 2
        names = list(data["frame_names"])
        assert {"human", "robot", "object"} <= set(names) and data["frames_A"].shape[:2] == (18, len(names))
        first = protocol.demonstrations("cuppile", 2, 5)[0]
        assert np.array_equal(data["robot"][9], first.robot)
    _one_error_line(capsys, None, ["demos", "cuppile", "--out", str(tmp_path / "x.txt")], "ending in .npz")
    _one_error_line(capsys, None, ["demos", "cuppile", "--positions", "9", "--out", str(out)], "position 9")
