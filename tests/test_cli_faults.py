"""Fault trials on the real command line (docs/fault_trials.md): user methods that crash, exit or hang;
a second sweep on a busy folder; SIGTERM; bad input. Physical episodes of cuppile position 1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_isolation import _alive

from scenarios.cli import main
from scenarios.sweep import isolation as isolation

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = "tests/fixtures/faulty_methods.py"


def _cli(*argv: str) -> list[str]:
    return [sys.executable, "-m", "scenarios.cli", *argv]


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), **extra)
    env.pop(isolation.IN_PROCESS_ENV, None)
    return env


def _one_error_line(err: str, match: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tpinfer-sim: error: "), err
    assert match in lines[0], lines[0]


def test_sweep_survives_a_method_that_exits_its_process_and_calls_sys_exit(tmp_path):
    out = tmp_path / "ev"
    argv = ["eval", "--tasks", "cuppile", "--positions", "1", "--demos", "1-3", "--protocols", "test1,test2",
            "--methods", f"oracle,{FIXTURE}:Faulty", "--workers", "2", "--episode-timeout", "120",
            "--quiet", "--no-plots", "--out", str(out)]
    proc = subprocess.run(_cli(*argv), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert len(res) == 12
    failures = {(r["method"].split(":")[-1], r["demo"], r["protocol"]): r["failure"] for r in res if r["failure"]}
    assert failures == {("Faulty", 2, "test1"): "method process died (exit code 1)",
                        ("Faulty", 2, "test2"): "method process died (exit code 1)",
                        ("Faulty", 3, "test2"): "method raised SystemExit(3)"}
    assert all(r["success"] for r in res if r["method"] == "oracle")
    assert all(r["video"] is None for r in res)
    again = subprocess.run(_cli(*argv), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "resuming: 12 of 12" in again.stderr, again.stderr
    assert len((out / "results.jsonl").read_text().splitlines()) == 12  # nothing ran again


def test_run_past_the_episode_timeout_prints_a_failure_record(tmp_path):
    t0 = time.monotonic()
    proc = subprocess.run(_cli("run", "cuppile", "--method", f"{FIXTURE}:SleepInPredict", "--episode-timeout", "3",
                               "--json"), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rec = json.loads(proc.stdout)
    assert rec["failure"] == "timeout after 3 s" and rec["success"] is False and rec["video"] is None
    assert {"task_error_m", "rmse_m", "jerk", "predicates", "sim_time_s"} <= set(rec)
    assert time.monotonic() - t0 < 3 + 20


def test_fresh_on_a_busy_folder_is_refused_and_sigterm_stops_the_sweep(tmp_path):
    out, pid_file = tmp_path / "ev", tmp_path / "method.pid"
    argv = ["eval", "--tasks", "cuppile", "--positions", "1", "--demos", "1", "--protocols", "test1",
            "--methods", f"oracle,{FIXTURE}:SleepInPredict", "--workers", "1", "--quiet", "--no-plots",
            "--out", str(out)]
    first = subprocess.Popen(_cli(*argv), cwd=ROOT, env=_env(FAULT_PID_FILE=str(pid_file)),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (pid_file.exists() and pid_file.read_text()) and first.poll() is None:
            assert time.monotonic() < deadline, "the sleeping method never started"
            time.sleep(0.1)
        assert len((out / "results.jsonl").read_text().splitlines()) == 1  # the oracle's episode
        second = subprocess.run(_cli(*argv, "--fresh"), cwd=ROOT, env=_env(), capture_output=True, text=True,
                                timeout=120)
        assert second.returncode == 2
        _one_error_line(second.stderr, "is in use by another sweep (process ")
        assert len((out / "results.jsonl").read_text().splitlines()) == 1  # --fresh deleted nothing
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate(timeout=30)
        assert first.returncode == 143, err
        assert err.strip().splitlines() == [
            f"tpinfer-sim: stopped by SIGTERM; 1 episode(s) saved in {out / 'results.jsonl'}: "
            "run the same command again to resume"]
        pid = int(pid_file.read_text())
        deadline = time.monotonic() + 5
        while _alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(pid)
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()


@pytest.mark.parametrize(("argv", "match"), [
    (["eval", "--tasks", "cuppile", "--methods", "tests/fixtures/exit_on_import.py:Never"],
     "importing it raised SystemExit(3)"),
    (["run", "cuppile", "--method", "tests/fixtures/exit_on_import.py:Never"], "user code called sys.exit"),
    (["eval", "--positions", "1-100000000"], "has 100000000 numbers; at most 10000 are allowed"),
    (["eval", "--demos", "9-1"], "ends before it starts"),
    (["eval", "--episode-timeout", "-5"], "positive number of seconds or none"),
    (["run", "cuppile", "--episode-timeout", "soon"], "expected seconds"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, monkeypatch, argv, match):
    monkeypatch.chdir(ROOT)
    t0 = time.monotonic()
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    assert rc == 2
    _one_error_line(capsys.readouterr().err, match)
    assert time.monotonic() - t0 < 10


def test_unreadable_trajectory_files_say_what_they_are(capsys, tmp_path):
    text, npy, pick = tmp_path / "t.npz", tmp_path / "a.npz", tmp_path / "p.npz"
    text.write_text("robot,gripper\n")
    with open(npy, "wb") as fh:
        np.save(fh, np.zeros((5, 3)))
    np.savez(pick, robot=np.array([object()], dtype=object), gripper=np.zeros(1))
    for path, match in ((text, "(not a zip archive)"), (npy, "(a single .npy array"), (pick, "pickled objects")):
        rc = main(["execute", "cuppile", "--position", "1", "--demo", "1", "--trajectory", str(path)])
        assert rc == 2
        _one_error_line(capsys.readouterr().err, match)


def test_a_running_sweep_folder_refuses_a_second_sweep_in_process(capsys, tmp_path):
    from scenarios import sweep

    with sweep.FolderLock(tmp_path):
        rc = main(["eval", "--tasks", "cuppile", "--methods", "oracle", "--positions", "1", "--demos", "1",
                   "--protocols", "test1", "--fresh", "--quiet", "--out", str(tmp_path)])
    assert rc == 2
    _one_error_line(capsys.readouterr().err, f"is in use by another sweep (process {os.getpid()})")
