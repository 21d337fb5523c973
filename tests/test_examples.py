"""Every file in examples/ runs and does what its docstring and the README say."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import pytest

from scenarios.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p.name for p in (ROOT / "examples").glob("*.py"))


def check_tpinfer_alone(capsys) -> None:
    """``python examples/tpinfer_alone.py``: the object frame inferred, the robot's end point within 5 mm."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        mod = runpy.run_path(str(ROOT / "examples" / "tpinfer_alone.py"))
    finally:
        sys.path.pop(0)
    error = mod["main"]()
    assert error < 0.005 and "robot end-point error" in capsys.readouterr().out


def check_my_method(capsys) -> None:
    """``tpinfer-sim run cuppile --method examples/my_method.py:NearestDemo``: the robot stacks its cup."""
    spec = str(ROOT / "examples" / "my_method.py") + ":NearestDemo(follow=1.0)"
    assert main(["run", "cuppile", "--method", spec, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["success"] and rec["failure"] is None and rec["task_error_m"] < 0.01, rec
    assert rec["method"].endswith("my_method.py:NearestDemo(follow=1.0)")
    assert 0.0 < rec["physics_wall_s"] < rec["wall_time_s"]  # the bare physics, a part of the episode's time


CHECKS = {"tpinfer_alone.py": check_tpinfer_alone, "my_method.py": check_my_method}


def test_every_example_has_a_check():
    assert sorted(CHECKS) == EXAMPLES


@pytest.mark.slow
@pytest.mark.parametrize("name", EXAMPLES)
def test_example_does_what_it_says(name, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    CHECKS[name](capsys)
