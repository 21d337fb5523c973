"""Nothing a method does reaches another episode: changed inputs, a changed folder, threads and processes left running
(issue 25). Real episodes of cuppile, oracle beside each misbehaving method, with one worker and two."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from test_isolation import _alive

from scenarios.episode import TIMING_KEYS
from scenarios.sweep import plan_sweep, run_sweep
from scenarios.sweep.isolation import group_members

HERE = Path(__file__).resolve().parent
F = str(HERE / "fixtures" / "faulty_methods.py")
BAD = [f"{F}:{name}" for name in ("MutatesItsInputs", "ChangesFolder", "LeavesThread", "SpawnsProcess")]
SKIP = {*TIMING_KEYS, "code_version"}


def _oracle(results):
    return sorted(json.dumps({k: v for k, v in r.items() if k not in SKIP}, sort_keys=True)
                  for r in results if r["method"] == "oracle")


def _errors(results, name):
    return [(r["demo"], r["task_error_m"], r["success"]) for r in results if r["method"].endswith(name)]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_the_oracle_beside_misbehaving_methods_is_the_oracle_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("FAULT_PID_FILE", str(tmp_path / "pids"))
    monkeypatch.setenv("FAULT_CHDIR", str(tmp_path))
    alone = run_sweep(plan_sweep(["cuppile"], ["oracle"], ["test2"], positions=[1], demos=[1, 2], seed=0),
                      tmp_path / "alone", workers=1, progress=False)
    specs = plan_sweep(["cuppile"], [*BAD, "oracle", f"{F}:NearestRobot"], ["test2"], positions=[1], demos=[1, 2],
                       seed=0)
    for workers in (1, 2):
        res = run_sweep(specs, tmp_path / f"beside{workers}", workers=workers, progress=False)
        assert _oracle(res) == _oracle(alone), workers
        assert all(r["success"] for r in res if r["method"] == "oracle")
        # replayed and scored on the testbed's own copies: the same as the method that changes nothing
        assert _errors(res, "MutatesItsInputs") == _errors(res, "NearestRobot")
        assert len(_errors(res, "NearestRobot")) == 2
    pids = [int(p) for p in (tmp_path / "pids").read_text().split()]
    assert len(pids) == 4  # two episodes, two sweeps
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids), "a process a method started outlived its episode"
    assert Path.cwd() != tmp_path and not [p for p in group_members(exclude=os.getpid()) if p in pids]
