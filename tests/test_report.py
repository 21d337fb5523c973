"""Reports: summary statistics, orderings against the thesis, plots and report.md."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_protocol import fake_physics, fake_task  # noqa: F401  (fixtures)

from scenarios import report
from scenarios.sweep import plan_sweep, run_sweep


def _r(task, method, proto, pos, demo, err, rmse, success, failure=None, seed=0):
    return {"task": task, "method": method, "protocol": proto, "position": pos, "demo": demo, "seed": seed,
            "task_error_m": err, "rmse_m": rmse, "jerk": 10.0, "success": success, "failure": failure,
            "predicates": {"on_top": success}}


def test_summary_statistics_per_group_and_position():
    rs = [_r("cuppile", "tp", "test1", 1, 1, 0.01, 0.05, True),
          _r("cuppile", "tp", "test1", 1, 2, 0.03, 0.07, False),
          _r("cuppile", "tp", "test1", 2, 1, 0.02, 0.06, True),
          _r("cuppile", "tp", "test1", 2, 2, None, None, False, failure="method fit failed: ValueError: x")]
    s = report.summarize(rs)
    st = s["tasks"]["cuppile"]["tp"]["test1"]
    assert s["episodes"] == 4 and st["n"] == 4 and st["n_success"] == 2 and st["success_rate"] == 0.5
    assert st["task_error_m"]["n"] == 3
    assert st["task_error_m"]["mean"] == pytest.approx(0.02)
    assert st["task_error_m"]["std"] == pytest.approx(np.std([0.01, 0.03, 0.02], ddof=1))
    assert st["failures"] == {"method fit failed": 1, "predicate false: on_top": 1}
    assert st["positions"]["1"]["success_rate"] == 0.5 and st["positions"]["2"]["task_error_m"]["n"] == 1


def test_failure_reasons_group_without_times_and_numbers():
    rs = [_r("tower", "tp", "test2", 1, k, 0.1, 0.1, False, failure=f"ik failure at t={t}s: IK error {e} cm")
          for k, (t, e) in enumerate([(3.71, 52.6), (3.82, 50.1)], start=1)]
    rs.append(_r("tower", "tp", "test2", 1, 3, 0.1, 0.1, False, failure="physics diverged at t=1.25"))
    st = report.summarize(rs)["tasks"]["tower"]["tp"]["test2"]
    assert st["failures"] == {"ik failure": 2, "physics diverged": 1} and st["n_failed"] == 3


def test_orderings_agree_and_differ():
    rs = [_r("cuppile", "tp", "test1", 1, 1, 0.02, 0.06, True),  # thesis: ProMP lower on cuppile
          _r("cuppile", "promp", "test1", 1, 1, 0.01, 0.08, True),
          _r("drink", "tp", "test2", 1, 1, 0.01, 0.03, True),  # thesis: TP lower on drink
          _r("drink", "promp", "test2", 1, 1, 0.20, 0.10, False)]
    rows = {(r["task"], r["metric"], r["protocol"]): r for r in report.orderings(report.summarize(rs))}
    assert rows[("cuppile", "task_error_m", "test1")]["agrees"] is True
    assert rows[("cuppile", "rmse_m", "test1")]["agrees"] is False
    assert rows[("drink", "task_error_m", "test2")]["agrees"] is True
    assert rows[("tower", "rmse_m", "test1")]["agrees"] is None
    text = report.ordering_sentence(rows[("cuppile", "rmse_m", "test1")])
    assert "differs from the thesis" in text and "TP-inference lower" in text
    phys = report.physics_sentences(report.summarize(rs))
    assert phys == ["- cuppile, Test 1: success TP-inference 1.00 [0.21, 1.00], ProMP 1.00 [0.21, 1.00]; "
                    "no significant difference (p = 1), n = 1 paired episodes.",
                    "- drink, Test 2: success TP-inference 1.00 [0.21, 1.00], ProMP 0.00 [0.00, 0.79]; "
                    "no significant difference (p = 1), n = 1 paired episodes."]


def test_success_intervals_and_paired_tests_pool_the_seeds():
    """44/45 over three seeds reads "0.98 [0.88, 1.00]"; the paired test uses (position, demo, seed) pairs."""
    rs = []
    for seed in (0, 1, 2):
        for demo in range(1, 16):
            k = 15 * seed + demo
            rs.append(_r("cuppile", "tp", "test2", 1 + demo % 3, demo, 0.01, 0.05, k != 7, seed=seed))
            rs.append(_r("cuppile", "promp", "test2", 1 + demo % 3, demo, 0.01, 0.05, k % 3 != 0, seed=seed))
    s = report.summarize(rs)
    st = s["tasks"]["cuppile"]["tp"]["test2"]
    assert st["n"] == 45 and st["n_success"] == 44 and st["seeds"] == [0, 1, 2] and s["seeds"] == [0, 1, 2]
    assert st["success_ci95"] == pytest.approx([0.8843, 0.9961], abs=1e-4)
    assert report.rate_text(st, counts=True) == "0.98 [0.88, 1.00] (44/45)"
    for pos, ps in st["positions"].items():
        assert ps["success_ci95"][0] <= ps["success_rate"] <= ps["success_ci95"][1], pos
    row = report.find_comparison(s, "cuppile", "test2", "promp", "tp")
    # tp fails only k = 7 (promp succeeds there); promp fails k = 3, 6, ..., 45 (15 episodes, tp succeeds)
    assert (row["a"], row["b"], row["n"], row["a_only"], row["b_only"]) == ("tp", "promp", 45, 15, 1)
    assert row["p_value"] == pytest.approx(2 * 17 / 2**16) and row["significant"]
    md = report.render_markdown(s, {})
    assert "| cuppile | tp | n/a | 0.98 [0.88, 1.00] (44/45) |" in md
    assert "| cuppile | Test 2 | tp | promp | 45 | 0.98 | 0.67 | 15 | 1 | 0.000519 | tp succeeds more often" in md
    assert "Seeds: 0, 1, 2." in md
    one_seed = report.summarize([r for r in rs if r["seed"] == 0])
    row0 = report.find_comparison(one_seed, "cuppile", "test2", "tp", "promp")
    assert row0["n"] == 15 and (row0["a_only"], row0["b_only"]) == (5, 1)
    assert "no significant difference (p = 0.219)" in report.render_markdown(one_seed, {})


def test_success_table_shows_test3_when_it_ran():
    rs = [_r("tower", "tp-em", "test3", 1, k, 0.01, 0.05, k != 2) for k in (1, 2, 3)]
    md = report.render_markdown(report.summarize(rs), {})
    assert "| task | method | Test 1 | Test 2 | Test 3 |" in md
    assert "| tower | tp-em | n/a | n/a | 0.67 [0.21, 0.94] (2/3) |" in md
    md2 = report.render_markdown(report.summarize([_r("tower", "tp", "test2", 1, 1, 0.01, 0.05, True)]), {})
    assert "| task | method | Test 1 | Test 2 |\n" in md2


def test_report_of_a_fake_sweep(tmp_path, fake_physics):  # noqa: F811
    specs = plan_sweep(["fake_line"], ["tp", "promp"], ["test1", "test2"], positions=[1], demos=[1, 2], seed=0)
    results = run_sweep(specs, tmp_path, workers=1, progress=False)
    paths = report.write_report(results, tmp_path, seed=0, command="tpinfer-sim eval --tasks fake_line")
    summary = json.loads((tmp_path / "summary.json").read_text())
    for (method, proto) in [("tp", "test1"), ("tp", "test2"), ("promp", "test1"), ("promp", "test2")]:
        st = summary["tasks"]["fake_line"][method][proto]
        mine = [r for r in results if r["method"] == method and r["protocol"] == proto]
        assert st["n"] == len(mine) == 2
        assert st["success_rate"] == pytest.approx(np.mean([r["success"] for r in mine]))
        assert st["rmse_m"]["mean"] == pytest.approx(np.mean([r["rmse_m"] for r in mine]))
        assert len(st["success_ci95"]) == 2 and st["success_ci95"][0] <= st["success_rate"]
    for name in ("box_fake_line_task_error_m.png", "box_fake_line_rmse_m.png", "model_fake_line.png",
                 "jerk_fake_line.png", "success.png"):
        png = tmp_path / "plots" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    md = paths["report"].read_text()
    assert "| cuppile | end-position error | 0.0156 | n/a |" in md
    assert "tpinfer-sim eval --tasks fake_line" in md
    assert "](plots/model_fake_line.png)" in md
    assert "| fake_line | tp |" in md


def test_a_vary_sweep_reports_success_against_the_varied_quantity(tmp_path):
    from scenarios.report import robustness, write_report

    def rec(method, vary, demo, ok):
        return {"task": "cuppile", "position": 1, "demo": demo, "method": method, "protocol": "test2", "seed": 0,
                "vary": vary, "success": ok, "predicates": {}, "task_error_m": 0.01, "rmse_m": 0.02, "jerk": 1.0,
                "failure": None}
    results = [rec("tp", f"noise={v!r}", d, d <= k) for v, k in ((0.0, 4), (0.005, 1)) for d in range(1, 5)]
    rows = robustness(results)
    assert [(r["value"], r["n_success"], r["n"]) for r in rows] == [(0.0, 4, 4), (0.005, 1, 4)]
    assert rows[1]["success_ci95"][0] < 0.25 < rows[1]["success_ci95"][1]
    paths = write_report(results, tmp_path, plots=False)
    text = paths["report"].read_text()
    assert "## Success against the swept quantity" in text and "| tp | noise = 0.005 | 0.25" in text
    import json
    cells = json.loads(paths["summary"].read_text())["tasks"]["cuppile"]
    assert set(cells) == {"tp @ noise=0", "tp @ noise=0.005"}  # the values are not pooled


def test_success_is_split_by_unseen_frame_relations_when_any_episode_is_flagged(tmp_path):
    from scenarios.report import extrapolation, write_report

    def rec(demo, ok, unseen):
        return {"task": "cuppile", "position": 1 if unseen else 2, "demo": demo, "method": "tp-em",
                "protocol": "test3", "seed": 0, "success": ok, "predicates": {}, "task_error_m": 0.01,
                "rmse_m": 0.02, "jerk": 1.0, "failure": None,
                "unseen_frame_relations": [["robot", "robot_cup"]] if unseen else []}
    results = [rec(d, False, True) for d in range(1, 4)] + [rec(d, True, False) for d in range(1, 5)]
    results.append({**rec(9, True, False), "method": "promp", "unseen_frame_relations": None})  # reports none
    (row,) = extrapolation(results)
    assert row["method"] == "tp-em" and row["unseen"]["n"] == 3 and row["unseen"]["n_success"] == 0
    assert row["others"]["n"] == 4 and row["others"]["n_success"] == 4 and row["others"]["ci95"][0] > 0.4
    text = write_report(results, tmp_path, plots=False)["report"].read_text()
    assert "## Success where the robot model's frames sit as training never showed" in text
    assert "| cuppile | Test 3 | tp-em | 0.00 [0.00, 0.56] (0/3) | 1.00 [0.51, 1.00] (4/4) |" in text
    assert extrapolation([{**r, "unseen_frame_relations": []} for r in results]) == []  # nothing flagged


# ---------------------------------------------------------------- tables from stored records (scenarios.report.tables)
def _table(spec, records):
    from scenarios.report.tables import TableSpec, render_table

    return render_table(TableSpec.parse(spec), records)


def _syn():
    """Two methods, two tasks, two seeds; a: 5/6 successes on cuppile, b: 3/6; errors a 1-6 mm, b 2-7 mm."""
    rs = []
    for task in ("tower", "cuppile"):
        for seed in (3, 4):
            for demo in (1, 2, 3):
                k = 3 * (seed - 3) + demo
                rs.append({**_r(task, "a", "test2", 1, demo, 1e-3 * k, 0.02, k != 6, seed=seed),
                           "unseen_frame_relations": [["robot", "robot_cup"]] if demo == 1 else []})
                rs.append({**_r(task, "b", "test2", 1, demo, 1e-3 * (k + 1), 0.03, k <= 3, seed=seed),
                           "unseen_frame_relations": None})
    return rs


def test_success_table_pools_the_seeds_orders_the_tasks_and_shows_intervals():
    lines = _table("syn success", _syn())
    assert lines[:2] == ["| task | `a` | `b` |", "|---|---|---|"]
    assert lines[2].startswith("| Cuppile | 0.83 [0.44, 0.97] (5/6) | 0.50 [0.19, 0.81] (3/6) |")  # thesis order
    assert lines[3].startswith("| Tower |")
    rows = _table("syn success rows=method cols=task tasks=tower counts=no with=task_error_m corner=m", _syn())
    assert rows[0] == "| m | Tower |" and rows[2] == "| `a` | 0.83 [0.44, 0.97], 3.50 mm |"
    flagged = _table("syn success methods=a rows=task cols=flagged counts=no", _syn())
    assert flagged[0] == "| task | flagged | not flagged |" and "| Tower | 1.00 [0.34, 1.00] | 0.75 [0.30, 0.95] |" \
        in flagged
    assert _table("syn success methods=b cols=flagged", _syn())[0] == "| task | not reported |"
    seeds = _table("syn success seeds=4 rows=method cols=seed tasks=cuppile", _syn())
    assert seeds[0] == "| method | seed 4 |" and seeds[2] == "| `a` | 0.67 [0.21, 0.94] (2/3) |"


def test_errors_paired_and_failures_tables():
    assert _table("syn errors tasks=cuppile", _syn())[2] == "| Cuppile | 3.50 mm | 4.50 mm |"
    assert _table("syn errors stat=max metric=rmse_m digits=1", _syn())[2] == "| Cuppile | 20.0 mm | 30.0 mm |"
    paired = _table("syn paired a=a b=b tasks=cuppile", _syn())
    assert paired[2] == ("| Cuppile | Test 2 | `a` | `b` | 6 | 0.83 | 0.50 | 2 | 0 | 0.5 | "
                         "no significant difference (p = 0.5) |")
    errs = _table("syn paired_errors a=a b=b", _syn())
    assert errs[0].startswith("| task | protocol | A | B | n | A median | B median | A lower | Wilcoxon p |")
    assert errs[2].startswith("| Cuppile | Test 2 | `a` | `b` | 6 | 3.50 mm | 4.50 mm | 6/6 | 0.03")
    fails = _table("syn failures tasks=tower", _syn())
    assert fails[2] == "| Tower | predicate false: on_top (1) | predicate false: on_top (3) |"


def test_a_table_refuses_what_no_record_holds():
    from scenarios.report.tables import TableError

    for spec, match in [("syn success methods=c", "no record has method 'c'"), ("syn success seeds=9", "seed 9"),
                        ("syn success rows=colour", "unknown dimension"), ("syn paired a=a", "b=METHOD"),
                        ("syn errors stat=mode", "stat='mode'"), ("syn success rows=task cols=task", "share"),
                        ("syn", "a study id and a kind"), ("syn success methods", "key=value")]:
        with pytest.raises(TableError, match=match):
            _table(spec, _syn())


def test_a_vary_sweep_is_laid_out_by_the_swept_value_not_pooled():
    rs = [{**_r("cuppile", "tp", "test2", 1, d, 0.01, 0.02, d <= k), "vary": f"noise={v!r}"}
          for v, k in ((0.0, 4), (0.005, 1)) for d in range(1, 5)]
    lines = _table("syn success counts=no", rs)
    assert lines[0] == "| task | `tp` noise = 0 | `tp` noise = 0.005 |"
    assert _table("syn success vary=0.005 cols=method", rs)[2] == "| Cuppile | 0.25 [0.05, 0.70] (1/4) |"


# ---------------------------------------------------------------- compare, report paired, rerun (the CLI)
def _write(path, records):
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return path


def test_compare_passes_on_timings_and_provenance_and_fails_on_an_outcome(capsys, tmp_path):
    from scenarios.cli import main

    old = [{**r, "wall_time_s": 1.0, "code_version": "0.1.0+gaaa"} for r in _syn()]
    new = [{**r, "wall_time_s": 2.0, "method_fit_s": 0.5, "code_version": "0.1.0+gbbb"} for r in _syn()]
    a, b = _write(tmp_path / "old.jsonl", old), _write(tmp_path / "new.jsonl", new)
    assert main(["compare", str(a), str(b)]) == 0
    assert "24 vs 24 episodes; 0 difference(s)" in capsys.readouterr().out
    new[3] = {**new[3], "success": not new[3]["success"], "method_params": {"reg": 1e-3}}
    _write(b, new)
    assert main(["compare", str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "success: False != True" in out or "success: True != False" in out
    assert "keys new in" in out and "method_params" in out and "1 difference(s)" in out
    assert main(["compare", str(a), str(b), "--ignore", "success"]) == 0
    assert main(["compare", str(a), str(b), "--ignore", "success", "--strict"]) == 1
    _write(b, new[1:])
    assert main(["compare", str(a), str(b), "--ignore", "success"]) == 1
    assert "only in old" in capsys.readouterr().out


def test_report_paired_on_a_small_results_file(capsys, tmp_path):
    from scenarios.cli import main

    path = _write(tmp_path / "results.jsonl", _syn())
    assert main(["report", "paired", str(tmp_path), "--a", "a", "--b", "b"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2
    assert out[0].startswith("cuppile    test2  a 3.50 mm vs b 4.50 mm: a lower in 6/6, Wilcoxon p = 0.03")
    assert "success 5/6 vs 3/6, McNemar no significant difference (p = 0.5)" in out[0]
    rc = main(["report", "paired", str(path), "--a", "a", "--b", "zz"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "no record of method 'zz'" in err


def test_rerun_reproduces_a_stored_record_and_catches_a_changed_one(capsys, tmp_path, fake_physics):  # noqa: F811
    from scenarios.cli import main

    specs = plan_sweep(["fake_line"], ["tp"], ["test1"], positions=[1], demos=[2], seed=0)
    run_sweep(specs, tmp_path, workers=1, progress=False)
    assert main(["rerun", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "same outcome True" in out and out.splitlines()[-1] == "same physical outcome in 1/1"
    (rec,) = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    _write(tmp_path / "changed.jsonl", [{**rec, "success": not rec["success"]}])
    assert main(["rerun", str(tmp_path / "changed.jsonl"), "--per", "1"]) == 1
    assert capsys.readouterr().out.splitlines()[-1] == "same physical outcome in 0/1"
