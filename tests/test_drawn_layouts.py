"""Drawn layouts kept by feasibility and the oracle (scenarios.sweep.layouts); ``layouts draw``, ``eval --layouts``."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.cli import build_parser, main
from scenarios.cli import sweep as cli_sweep
from scenarios.layout.setups import DEFAULT_SETUPS, load_setups
from scenarios.sweep import layouts as drawn
from scenarios.sweep import plan_sweep, validate

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = str(ROOT / "tests/fixtures/user_setups.json")
#: Seats 1.2 m apart: the cup placements are beyond the Jaco's reach.
FAR = replace(DEFAULT_SETUPS[0], name="far", human_xy=(-0.6, -0.35), robot_xy=(0.6, 0.35))


def fake_check(valid=lambda job: True):
    """A stand-in for validate.check_one (no physics): ``valid(job)`` decides; the calls are logged."""
    calls = []

    def check_one(job):
        calls.append(job)
        ok = valid(job)
        return {"task": job.task, "position": job.position, "demo": job.demo, "data": None,
                "oracle": {"success": True, "predicates": {}, "failure": None},
                "shifted": {"success": not ok, "predicates": {}, "failure": None, "shift_m": [0.0, 0.0, 0.0],
                            "angle_from_base_line_deg": 10.0},
                "valid": ok, "wall_s": 0.0}

    check_one.calls = calls
    return check_one


@pytest.fixture
def no_physics(monkeypatch):
    check = fake_check()
    monkeypatch.setattr(validate, "check_one", check)
    return check


def _one_line(capsys, rc, match):
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tpinfer-sim: error: ") and match in lines[0], err


def test_infeasible_candidates_are_refused_and_counted(monkeypatch, no_physics):
    real = drawn.draw_setup
    queue = [FAR, FAR]

    def sampler(rng, dist, *, name):  # two infeasible layouts first, then the sampler's own
        return replace(queue.pop(0), name=name) if queue else real(rng, dist, name=name)

    monkeypatch.setattr(drawn, "draw_setup", sampler)
    seen = []
    result = drawn.draw_layouts("cuppile", 2, 0, progress=seen.append)
    assert [c.reason for c in result.candidates[:2]] == ["beyond the Jaco's reach"] * 2
    assert result.refused["beyond the Jaco's reach"] == 2 and result.tried == len(seen) >= 4
    assert sum(result.refused.values()) == result.tried - 2
    refused = [c for c in result.candidates if not c.kept]
    assert all(c.demos_checked == 0 and c.physics_s == 0 for c in refused)  # feasibility refused them: no physics
    assert [c.position for c in result.candidates[:3]] == [1, 1, 1]
    kept = [c for c in result.candidates if c.kept]
    assert len(result.setups) == 2 and [c.position for c in kept] == [1, 2]
    assert all(c.demos_checked == 9 for c in kept)  # all nine demonstrations judged
    # the physics ran on exactly the demonstrations the eval plays: the file's positions, the sweep seed
    jobs = no_physics.calls
    assert {(j.position, j.seed) for j in jobs} == {(1, 0), (2, 0)} and sorted({j.demo for j in jobs}) == list(
        range(1, 10))
    assert "2 beyond the Jaco's reach" in result.summary()


def test_a_layout_whose_shifted_oracle_succeeds_is_refused_at_its_first_bad_demo(monkeypatch):
    check = fake_check(lambda job: not (job.position == 1 and job.demo == 4 and "candidate 1" in
                                         load_setups(job.setups)[-1].name))
    monkeypatch.setattr(validate, "check_one", check)
    result = drawn.draw_layouts("drink", 1, 3)
    first = result.candidates[0]
    assert first.reason == "shifted oracle succeeds" and first.demos_checked == 4
    assert "demonstration 4" in first.detail and result.candidates[1].kept


def test_too_few_kept_is_a_typed_error_with_the_counts(monkeypatch):
    monkeypatch.setattr(validate, "check_one", fake_check(lambda job: False))
    with pytest.raises(drawn.LayoutDrawError, match=r"only 0 of 2 layouts kept in 3 candidates .*shifted oracle"):
        drawn.draw_layouts("tower", 2, 0, max_tries=3)
    with pytest.raises(drawn.LayoutDrawError, match="layouts of its own"):
        drawn.draw_layouts("signature", 1, 0)
    for bad in (0, -1, 10**6):
        with pytest.raises(drawn.LayoutDrawError, match="ask for 1.."):
            drawn.draw_layouts("cuppile", bad, 0)


def test_one_seed_draws_the_same_layouts(no_physics):
    a = drawn.draw_layouts("cuppile", 3, 11)
    b = drawn.draw_layouts("cuppile", 3, 11)
    assert a.setups == b.setups and [c.reason for c in a.candidates] == [c.reason for c in b.candidates]
    assert drawn.draw_layouts("cuppile", 3, 12).setups != a.setups
    assert drawn.draw_layouts("tower", 3, 11).setups[0].human_xy != a.setups[0].human_xy  # seeded by the task too


def test_layouts_draw_writes_a_setups_file(tmp_path, capsys, no_physics):
    out = tmp_path / "drawn.json"
    assert main(["layouts", "draw", "2", "--task", "cuppile", "--seed", "4", "--out", str(out), "--workers", "1"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert len(lines) == 3 and lines[0].lstrip().startswith("1  human") and "cup spot" in lines[1]
    assert "from" in lines[2] and "candidates" in lines[2] and "refused" in lines[2]
    assert "candidate 1:" in captured.err
    setups = load_setups(str(out))
    assert setups == drawn.draw_layouts("cuppile", 2, 4).setups
    task = protocol.resolve_task("cuppile", str(out))  # --setups accepts it
    protocol.check_layouts(task, [1, 2], 4)
    specs = plan_sweep(["cuppile"], ["mean"], ["test3"], seed=4, setups=str(out))
    assert {s.position for s in specs} == {1, 2} and {s.setups for s in specs} == {str(out)}


@pytest.mark.parametrize("n", ["0", "-1", "1000000", "two", "2.5"])
def test_a_bad_n_is_one_line(capsys, n, tmp_path):
    for argv in (["layouts", "draw", n, "--task", "cuppile", "--out", str(tmp_path / "x.json")],
                 ["eval", "--layouts", f"draw:{n}", "--out", str(tmp_path)]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        _one_line(capsys, exc.value.code, "error: argument")
    assert not list(tmp_path.iterdir())


def test_bad_layouts_command_lines_are_one_line(capsys, tmp_path):
    _one_line(capsys, main(["layouts", "draw", "2", "--task", "signature", "--out", str(tmp_path / "x.json")]),
              "layouts of its own")
    _one_line(capsys, main(["layouts", "draw", "2", "--task", "cuppile", "--out", str(tmp_path / "x.txt")]),
              "ending in .json")
    _one_line(capsys, main(["eval", "--layouts", "draw:2", "--setups", FIXTURE, "--out", str(tmp_path)]),
              "--layouts draw:2 and --setups are exclusive")
    data = tmp_path / "d.npz"
    assert main(["demos", "cuppile", "--out", str(data)]) == 0
    capsys.readouterr()
    _one_line(capsys, main(["eval", "--layouts", "draw:2", "--data", str(data), "--out", str(tmp_path)]),
              "--layouts draw:2 and --data are exclusive")
    _one_line(capsys, main(["eval", "--layouts", "draw:2", "--tasks", "signature", "--out", str(tmp_path)]),
              "signature plays on layouts of its own")
    with pytest.raises(SystemExit) as exc:
        main(["eval", "--layouts", "sampled", "--out", str(tmp_path)])
    _one_line(capsys, exc.value.code, "draw:N")
    assert not (tmp_path / drawn.LAYOUTS_FOLDER).exists()


def _eval_args(out, *extra):
    argv = ["eval", "--layouts", "draw:2", "--tasks", "cuppile,drink", "--methods", "mean", "--protocols",
            "test2,test3", "--demos", "1", "--seeds", "0,1", "--out", str(out), "--workers", "1", *extra]
    args = build_parser().parse_args(argv)
    args.argv = argv
    return args


def test_eval_layouts_draw_plans_on_drawn_files_and_plans_the_same_again(tmp_path, monkeypatch, no_physics, capsys):
    specs = cli_sweep.plan(_eval_args(tmp_path))
    folder = tmp_path / drawn.LAYOUTS_FOLDER
    files = {(s, t): folder / f"{t}_seed{s}_draw2.json" for s in (0, 1) for t in ("cuppile", "drink")}
    assert all(f.exists() and len(load_setups(str(f))) == 2 for f in files.values())
    assert {s.setups for s in specs} == {str(f) for f in files.values()}
    for s in specs:
        assert s.setups == str(files[(s.seed, s.task)])
    assert {(s.protocol, s.position) for s in specs} == {(p, q) for p in ("test2", "test3") for q in (1, 2)}
    assert len(specs) == 2 * 2 * 2 * 2
    # seeded from the sweep seed and the task: the same as layouts draw, different between seeds
    assert load_setups(str(files[(0, "cuppile")])) == drawn.draw_layouts("cuppile", 2, 0).setups
    assert load_setups(str(files[(0, "cuppile")])) != load_setups(str(files[(1, "cuppile")]))
    log = json.loads((folder / "cuppile_seed0_draw2.draw.json").read_text())
    assert log["kept"] == 2 and log["tried"] >= 2
    assert "cuppile seed 0: 2 of 2 layouts kept" in capsys.readouterr().err

    def no_drawing(job):
        raise AssertionError("a resumed plan must reuse the drawn files")

    monkeypatch.setattr(validate, "check_one", no_drawing)
    assert cli_sweep.plan(_eval_args(tmp_path)) == specs
    # Test 3 fits on the other drawn layout: the episode's split draws from the drawn file's positions
    test3 = next(s for s in specs if s.protocol == "test3" and s.task == "cuppile" and s.seed == 0)
    task = protocol.resolve_task(test3.task, test3.setups)
    train, test = protocol.episode_split(task, test3.position, test3.demo, "test3", test3.seed)
    layout = test.meta["instance"].setup
    assert layout == load_setups(test3.setups)[test3.position - 1]
    assert all(d.meta["instance"].setup != layout for d in train) and len(train) == 9


def test_eval_default_layouts_are_todays_plan(tmp_path):
    argv = ["eval", "--tasks", "cuppile", "--methods", "mean", "--out", str(tmp_path)]
    args = build_parser().parse_args(argv)
    assert args.layouts == "default"
    specs = cli_sweep.plan(args)
    assert specs == plan_sweep(["cuppile"], ["mean"], seed=0) and all(s.setups is None for s in specs)
    assert not (tmp_path / drawn.LAYOUTS_FOLDER).exists()


def test_parse_layouts():
    assert drawn.parse_layouts("default") is None and drawn.parse_layouts(None) is None
    assert drawn.parse_layouts("draw:7") == 7 and drawn.parse_layouts(" draw: 3 ") == 3
    for bad in ("draw:", "draw:0", "draw:x", "draw:101", "sample:3", "5"):
        with pytest.raises(drawn.LayoutDrawError, match="--layouts"):
            drawn.parse_layouts(bad)


@pytest.mark.slow
def test_a_drawn_layout_is_kept_by_real_physics_in_worker_processes():
    """One candidate, its first demonstration's oracle and shifted oracle (two physical episodes) in two workers."""
    result = drawn.draw_layouts("cuppile", 1, 0, workers=2, oracle_demos=1, max_tries=5)
    kept = next(c for c in result.candidates if c.kept)
    assert kept.demos_checked == 1 and kept.physics_s > 0 and np.isfinite(result.wall_s)
    assert all(c.kept or c.reason in drawn.REASONS for c in result.candidates)
