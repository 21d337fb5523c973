"""Studies (studies/index.toml, one folder a study) and the tables generated from their stored records.

No physics: the index, the folders, each study's eval planned against its stored records, ``study list``,
``study run`` of a bad id, and ``report tables --check`` on the repository and on a hand-edited copy.
"""

from __future__ import annotations

import ast
import contextlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from test_protocol import fake_physics, fake_task  # noqa: F401  (fixtures)

from scenarios.cli import main
from scenarios.cli.report import eval_args
from scenarios.cli.sweep import plan
from scenarios.report.studies import STATUSES, StudyError, count_records, find_root, load_index, study_from_entry
from scenarios.report.tables import TableError, find_blocks, table_files
from scenarios.sweep import result_key

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def studies():
    return load_index(ROOT)


def _one_error_line(capsys, rc, match):
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tpinfer-sim: error: "), err
    assert match in lines[0], lines[0]


def test_the_index_names_a_folder_with_records_for_every_study(studies):
    assert len(studies) >= 24 and find_root(ROOT / "studies" / "thesis_protocol") == ROOT
    for s in studies.values():
        assert s.folder.is_dir(), s.id
        assert (s.folder / "README.md").is_file(), s.id
        assert s.status in STATUSES and s.title and s.claim, s.id
        for name in s.scripts:
            assert (s.folder / name).is_file(), (s.id, name)
        for cited in s.cited:
            assert (ROOT / cited).exists(), (s.id, cited)
        if s.is_sweep:
            assert count_records(s.records_path()) > 0, s.id
            assert s.eval_argv()[-2:] == ["--out", f"studies/{s.id}"]
        else:
            script = ROOT / s.command[1]
            assert s.command[0] == "python" and script.is_file() and script.parent == s.folder, s.id
        if s.status == "pre-registered":
            assert (ROOT / s.preregistration).is_file(), s.id
            assert re.fullmatch(r"[0-9a-f]{40}", s.preregistration_commit), s.id


def test_every_pre_registration_commit_added_its_file(studies):
    """The commit the index names is the one that added the PREREGISTERED.md (under its old path)."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    for s in studies.values():
        if s.status != "pre-registered":
            continue
        out = subprocess.run(["git", "-C", str(ROOT), "show", "--name-status", "--format=", s.preregistration_commit],
                             capture_output=True, text=True)
        if out.returncode:
            pytest.skip("shallow clone: the pre-registration commits are not here")
        added = [line.split("\t")[-1] for line in out.stdout.splitlines() if line.startswith("A")]
        assert any(p.endswith(Path(s.preregistration).name) for p in added), (s.id, added)


def test_every_study_eval_plans_exactly_its_stored_episodes(studies, tmp_path):
    """``study run ID`` resumes the stored records with nothing left to run: the index's arguments are the ones
    that made them (and the records' setups path is where the file now lives).

    Planned in a view of the clone whose ``examples/`` holds the user method the held-yaw studies name
    (their records name ``examples/held_yaw_method.py:TPEMHeldYaw``; the study keeps its copy)."""
    (tmp_path / "studies").symlink_to(ROOT / "studies")
    (tmp_path / "examples").mkdir()
    for f in (ROOT / "examples").glob("*.py"):
        shutil.copy(f, tmp_path / "examples")
    if not (tmp_path / "examples" / "held_yaw_method.py").exists():
        shutil.copy(ROOT / "studies" / "held_yaw_cuppile" / "held_yaw_method.py", tmp_path / "examples")
    with contextlib.chdir(tmp_path):
        for s in studies.values():
            if not s.is_sweep:
                continue
            planned = {spec.key for spec in plan(eval_args(s, None, False))}
            stored = {result_key(r) for r in s.records()}
            assert planned == stored, (s.id, len(planned - stored), len(stored - planned))


def test_a_bad_index_entry_is_a_typed_error():
    ok = {"id": "x", "title": "t", "claim": "c", "status": "development", "cited": [], "eval": ["--seeds", "1"]}
    assert study_from_entry(ok, ROOT).eval_argv() == ["eval", "--seeds", "1", "--out", "studies/x"]
    for bad, match in [({"status": "final"}, "status"), ({"eval": ["--out", "x"]}, "must not hold"),
                       ({"status": "pre-registered"}, "preregistration"), ({"id": "Bad-Id"}, "lower-case"),
                       ({"command": ["python", "x.py"]}, "either eval"), ({"seeds": ["1"]}, "integers"),
                       ({"colour": "red"}, "unknown keys")]:
        with pytest.raises(StudyError, match=match):
            study_from_entry({**ok, **bad}, ROOT)


def test_study_list_prints_every_study(capsys, monkeypatch, studies):
    monkeypatch.chdir(ROOT / "studies")  # the root is found above the working folder
    assert main(["study", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == list(studies)
    assert "3456 records" in out[0] and "development" in out[0]
    assert main(["study", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    byid = {r["id"]: r for r in rows}
    assert byid["unseen_seeds_2324"]["preregistration_commit"].startswith("0eab19e")
    assert byid["unseen_seeds_2324"]["records"] == 864 and byid["cuppile_offset"]["records"] == 0


def test_study_run_of_a_bad_id_is_one_line_and_exit_2(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    _one_error_line(capsys, main(["study", "run", "no_such_study"]), "unknown study 'no_such_study'")
    _one_error_line(capsys, main(["study", "run", "cuppile_offset", "--workers", "2"]), "is a script")


FAKE_INDEX = """
[[study]]
id = "fake"
title = "a fake study"
claim = "the fake task's cup goes on the cup"
eval = ["--tasks", "fake_line", "--methods", "tp", "--protocols", "test1", "--positions", "1", "--demos", "1,2",
        "--no-plots", "--quiet"]
seeds = [0]
status = "development"
cited = []
"""


def test_study_run_runs_then_resumes_its_eval_into_its_folder(capsys, monkeypatch, tmp_path, fake_physics):  # noqa: F811
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "index.toml").write_text(FAKE_INDEX)
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "sub")  # run from below the root: the study still goes to ROOT/studies/fake
    assert main(["study", "run", "fake", "--workers", "1"]) == 0
    results = tmp_path / "studies" / "fake" / "results.jsonl"
    recs = [json.loads(x) for x in results.read_text().splitlines()]
    assert len(recs) == 2 and all(r["code_version"] for r in recs)
    assert "--out studies/fake" in (tmp_path / "studies" / "fake" / "report.md").read_text()
    capsys.readouterr()
    results.write_text("".join(json.dumps({k: v for k, v in r.items() if k != "code_version"}) + "\n" for r in recs))
    assert main(["study", "run", "fake"]) == 0
    err = capsys.readouterr().err
    assert "2 of 2 stored records were written by other code" in err and "resuming: 2 of 2 episodes" in err
    assert len(results.read_text().splitlines()) == 2  # nothing ran again
    assert main(["study", "run", "fake", "--fresh"]) == 0
    assert all("code_version" in json.loads(x) for x in results.read_text().splitlines())


def test_study_run_outside_the_clone_says_where_to_run_it(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    _one_error_line(capsys, main(["study", "list"]), "studies/index.toml")


def test_report_tables_check_passes_on_the_repository(capsys, monkeypatch):
    """Every generated table of README.md, docs/ and studies/ is its stored records' rendering."""
    monkeypatch.chdir(ROOT)
    rc = main(["report", "tables", "--check"])
    out = capsys.readouterr().out
    assert rc == 0, out
    m = re.match(r"0 of (\d+) table blocks in (\d+) files", out.splitlines()[-1])
    assert m and int(m.group(1)) >= 29 and int(m.group(2)) >= 24, out
    assert ROOT / "README.md" in table_files(ROOT) and all(f.suffix == ".md" for f in table_files(ROOT))


def test_report_tables_check_catches_a_hand_edited_table_and_the_rewrite_restores_it(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    original = (ROOT / "studies" / "unseen_seeds_2324" / "README.md").read_text()
    assert "| `tp-auto` | 1.00 [0.96, 1.00] (90/90), 0.65 mm |" in original
    copy = tmp_path / "README.md"
    copy.write_text(original.replace("(90/90), 0.65 mm", "(90/90), 0.60 mm", 1))
    assert main(["report", "tables", "--check", str(copy)]) == 1
    out = capsys.readouterr().out
    assert f"{copy}:11: table unseen_seeds_2324 success" in out and "differs from its stored records" in out
    assert "1 of 2 table blocks" in out.splitlines()[-1]
    assert "0.60 mm" in copy.read_text()  # --check changes nothing
    assert main(["report", "tables", str(copy)]) == 0
    assert copy.read_text() == original
    assert main(["report", "tables", "--check", str(copy)]) == 0


def test_table_blocks_in_code_fences_are_examples_and_bad_blocks_are_one_line(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    doc = tmp_path / "doc.md"
    doc.write_text("```markdown\n<!-- table: nosuch success -->\n<!-- /table -->\n```\n")
    assert find_blocks(doc, doc.read_text()) == []
    for text, match in [("<!-- table: nosuch success -->\n<!-- /table -->\n", "unknown study 'nosuch'"),
                        ("<!-- table: thesis_protocol bars -->\n<!-- /table -->\n", "unknown table kind 'bars'"),
                        ("<!-- table: thesis_protocol success colour=red -->\n<!-- /table -->\n", "no option 'colour'"),
                        ("<!-- table: thesis_protocol success methods=tp-nope -->\n<!-- /table -->\n", "tp-nope"),
                        ("<!-- table: thesis_protocol success -->\n", "not closed"),
                        ("<!-- /table -->\n", "without an opening")]:
        doc.write_text(text)
        _one_error_line(capsys, main(["report", "tables", "--check", str(doc)]), match)
    with pytest.raises(TableError, match="inside the block"):
        find_blocks(doc, "<!-- table: a success -->\n<!-- table: a success -->\n<!-- /table -->\n")


def _private_imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0:
            bad += [f"{path}:{node.lineno} {node.module}.{a.name}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")]
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__") \
                and isinstance(node.value, ast.Name) and node.value.id in ("P", "protocol", "tp", "bm"):
            bad.append(f"{path}:{node.lineno} .{node.attr}")
    return bad


def test_study_scripts_parse_and_use_no_private_names():
    scripts = sorted((ROOT / "studies").rglob("*.py")) + sorted((ROOT / "scripts").glob("*.py"))
    assert len(scripts) >= 13
    bad = [b for p in scripts for b in _private_imports(p)]
    assert not bad, "\n".join(bad)
    assert not list((ROOT / "scripts").glob("validate_oracle.py"))
