"""--setups: a user's own table layouts; frame_errors in the records."""

import json

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.cli import main
from scenarios.layout.feasibility import UnreachableSetupError
from scenarios.layout.setups import SetupFileError, load_setups

FIXTURE = "tests/fixtures/user_setups.json"


def test_a_setups_file_gives_the_task_its_positions(monkeypatch):
    monkeypatch.chdir(__file__.rsplit("/tests/", 1)[0])
    setups = load_setups(FIXTURE)
    assert [s.name for s in setups] == ["wide table", "far"]
    task = protocol.resolve_task("cuppile", FIXTURE)
    assert task.n_positions == 2 and task.setups == setups
    demos = protocol.demonstrations(task, 2, 0)
    assert len(demos) == 9 and demos[0].meta["position"] == 2
    assert demos[0].frames["human"].b[0] == pytest.approx(0.2)
    assert protocol.resolve_task("cuppile").n_positions == 5  # the task's own layouts are untouched


@pytest.mark.parametrize("content,error,match", [
    ("not json", SetupFileError, "not valid JSON"),
    ("[]", SetupFileError, "non-empty JSON list"),
    ('[{"name": "x", "human_xy": [0, -0.35]}]', SetupFileError, "lacks human_yaw, robot_xy, robot_yaw"),
    ('[{"name": "x", "human_xy": [0, -0.35], "human_yaw": 1.57, "robot_xy": [0, 0.35], "robot_yaw": -1.57, '
     '"colour": "red"}]', SetupFileError, "unknown keys colour"),
    ('[{"name": "far apart", "human_xy": [-0.6, -0.35], "human_yaw": 1.5708, "robot_xy": [0.6, 0.35], '
     '"robot_yaw": -1.5708}]', UnreachableSetupError, "far apart"),
])
def test_bad_setups_are_typed_errors_and_one_cli_line(tmp_path, capsys, content, error, match):
    path = tmp_path / "s.json"
    path.write_text(content)
    with pytest.raises(error, match=match):
        protocol.check_layouts(protocol.resolve_task("cuppile", str(path)), [1], 0)
    assert main(["run", "cuppile", "--setups", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err


@pytest.mark.slow
def test_records_carry_frame_errors_of_inferred_frames_only(monkeypatch):
    from test_protocol import fake_execute

    import scenarios.episode.execute

    monkeypatch.setattr(scenarios.episode.execute, "execute_with_video", fake_execute)
    tp = protocol.run_episode("signature", 1, 3, "tp-planar", "test2", 0)
    assert set(tp.frame_errors) == {"object"}  # the seats are given, not inferred
    assert 0.0 <= tp.frame_errors["object"]["position_m"] < 0.02 and abs(tp.frame_errors["object"]["yaw_deg"]) < 10
    promp = protocol.run_episode("signature", 1, 3, "promp", "test2", 0)
    assert promp.frame_errors == {} and "frame_errors" in json.loads(json.dumps(promp.to_json()))


def test_vary_changes_one_variability_and_is_checked_up_front():
    from scenarios.generator.variability import Variability

    noisy = protocol.resolve_task("cuppile", vary="noise=0.005")
    assert noisy.variability == Variability(noise=0.005)
    a = protocol.demonstrations("cuppile", 1, 0)
    b = protocol.demonstrations(noisy, 1, 0)
    resid = (b[0].human - a[0].human).std()
    assert 0.002 < resid < 0.008  # ~5 mm of marker noise instead of 1 mm
    dropped = protocol.demonstrations(protocol.resolve_task("cuppile", vary="dropout=0.3"), 1, 0)
    assert not np.array_equal(dropped[0].human, a[0].human) and np.isfinite(dropped[0].human).all()
    assert np.array_equal(protocol.demonstrations(protocol.resolve_task("cuppile", vary="dropout=0.0"), 1, 0)[0]
                          .human, a[0].human)  # the default draws nothing more: bit for bit
    for bad in ("nois=1", "noise=abc", "dropout=2"):
        with pytest.raises(protocol.EpisodeSpecError, match="--vary"):
            protocol.variability_setting(bad)


def test_a_vary_sweep_keeps_each_value_apart(tmp_path):
    from scenarios import sweep

    specs = sweep.plan_sweep(["cuppile"], ["mean"], ["test2"], [1], [1, 2], 0, vary=["noise=0.0", "noise=0.004"])
    assert [s.vary for s in specs] == ["noise=0.0"] * 2 + ["noise=0.004"] * 2
    assert len({s.key for s in specs}) == 4


@pytest.mark.slow
def test_test3_and_setups_run_end_to_end(tmp_path, monkeypatch):
    """eval on the user's layouts, Test 3: fit on the other layout, predict this one, physics scores it."""
    monkeypatch.chdir(__file__.rsplit("/tests/", 1)[0])
    out = tmp_path / "ev"
    assert main(["eval", "--tasks", "cuppile", "--setups", FIXTURE, "--methods", "oracle,tp-planar",
                 "--protocols", "test3", "--positions", "2", "--demos", "1", "--workers", "1", "--quiet",
                 "--no-plots", "--out", str(out)]) == 0
    recs = {r["method"]: r for r in map(json.loads, (out / "results.jsonl").read_text().splitlines())}
    assert set(recs) == {"oracle", "tp-planar"}
    assert all(r["protocol"] == "test3" and r["setups"] == FIXTURE and r["failure"] is None for r in recs.values())
    assert recs["oracle"]["success"] is True and recs["tp-planar"]["task_error_m"] < 0.01
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks"]["cuppile"]["oracle"]["test3"]["success_ci95"][1] == 1.0
