"""The stored results: ``report`` (tables generated from stored records, paired tests), ``compare`` (two
sweeps' records), ``rerun`` (stored records run again under this code), ``study list`` (the studies of
``studies/index.toml``) and ``study run ID`` (run or resume one)."""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.cli.args import PROG, Parser, UsageError, spec_list
from scenarios.cli.sweep import cmd_eval, eval_arguments
from scenarios.episode import code_version
from scenarios.report import compare_pair, comparison_sentence, episode_key, paired_errors
from scenarios.report.records import compare_records, load_records, records_path, rerun_record, sample_records
from scenarios.report.studies import Study, count_records, find_root, get_study, load_index
from scenarios.report.tables import KINDS, refresh_tables, table_files


def cmd_tables(args: argparse.Namespace) -> int:
    """``report tables [FILE..] [--check]``: re-render every table block from the stored records (exit 1 with
    ``--check`` when a block differs from its rendering; nothing is written then)."""
    root = find_root()
    files = [Path(f) for f in args.files] if args.files else table_files(root)
    blocks = refresh_tables(files, load_index(root), write=not args.check)
    stale = [b for b in blocks if not b.current]
    for b in stale:
        where = b.path.relative_to(root) if b.path.is_relative_to(root) else b.path
        verb = "differs from its stored records" if args.check else "re-rendered"
        print(f"{where}:{b.line}: table {b.spec_text}: {verb}")
    n_files = len({b.path for b in blocks})
    if args.check:
        print(f"{len(stale)} of {len(blocks)} table blocks in {n_files} files differ from the stored records"
              + ("; run tpinfer-sim report tables to re-render them" if stale else ""))
        return 1 if stale else 0
    print(f"{len(stale)} of {len(blocks)} table blocks in {n_files} files re-rendered from the stored records")
    return 0


def _unit(metric: str, value: float) -> str:
    return f"{1e3 * value:.2f} mm" if metric.endswith("_m") else f"{value:.3g}"


def cmd_paired(args: argparse.Namespace) -> int:
    """``report paired RESULTS --a M --b M2[,M3]``: per task and protocol, the paired errors (medians, who is
    lower, Wilcoxon) and the paired successes (exact McNemar) of ``a`` against each ``b``."""
    records = load_records(args.results)
    methods = {r["method"] for r in records}
    missing = [m for m in [args.a, *args.b] if m not in methods]
    if missing:
        print(f"{PROG}: error: no record of method {missing[0]!r} in {records_path(args.results)} "
              f"(its methods: {', '.join(sorted(methods))})", file=sys.stderr)
        return 2
    for b in args.b:
        success = _paired_success(records, args.a, b)
        for row in paired_errors(records, args.a, b, args.metric):
            s = success.get((row["task"], row["protocol"]))
            tail = "" if s is None else (f"; success {s['a_success']}/{s['n']} vs {s['b_success']}/{s['n']}, "
                                         f"McNemar {comparison_sentence({**s, 'a': args.a, 'b': b})}")
            print(f"{row['task']:<10} {row['protocol']:<6} {args.a} {_unit(args.metric, row['a_median'])} vs {b} "
                  f"{_unit(args.metric, row['b_median'])}: {args.a} lower in {row['a_lower']}/{row['n']}, "
                  f"Wilcoxon p = {row['p_value']:.2g}{tail}")
    return 0


def _paired_success(records: list[dict[str, Any]], a: str, b: str) -> dict[tuple, dict[str, Any]]:
    groups: dict[tuple, dict[str, dict[tuple, bool]]] = {}
    for r in records:
        if r["method"] in (a, b):
            groups.setdefault((r["task"], r.get("protocol")), {a: {}, b: {}})[r["method"]][episode_key(r)] = \
                bool(r.get("success"))
    return {k: compare_pair(g[a], g[b]) for k, g in groups.items()}


def cmd_compare(args: argparse.Namespace) -> int:
    """``compare OLD NEW``: every field of the matched records but the timings; exit 1 when any differs."""
    old, new = load_records(args.old), load_records(args.new)
    ignore = [k for k in (args.ignore or "").split(",") if k]
    result = compare_records(old, new, ignore=ignore, strict=args.strict)
    for line in result.lines:
        print(line)
    if result.added:
        print(f"keys new in {args.new}: {', '.join(sorted(result.added))}")
    print(f"{result.n_old} vs {result.n_new} episodes; {result.differences} difference(s) outside the timings, "
          f"code_version{''.join(', ' + k for k in ignore)}")
    return 1 if result.differences else 0


def cmd_rerun(args: argparse.Namespace) -> int:
    """``rerun RECORDS..``: a sample of stored records run again; exit 1 when a physical outcome differs."""
    rng = np.random.default_rng(args.seed)
    same = total = 0
    for where in args.records:
        for r in sample_records(load_records(where), args.per, rng, args.methods):
            ok, line = rerun_record(r)
            same += ok
            total += 1
            print(line, flush=True)
    print(f"same physical outcome in {same}/{total}")
    return 0 if same == total else 1


def cmd_study_list(args: argparse.Namespace) -> int:
    """``study list [--json]``: a line a study: id, status, seeds, stored records, title."""
    studies = load_index(find_root())
    if args.json:
        print(json.dumps([_describe(s) for s in studies.values()], sort_keys=True))
        return 0
    width = max((len(s) for s in studies), default=0)
    for s in studies.values():
        n = count_records(s.records_path())
        seeds = ",".join(map(str, s.seeds)) or "-"
        kind = f"{n} records" if s.is_sweep else "script"
        print(f"{s.id:<{width}}  {s.status:<14}  seeds {seeds:<17}  {kind:<13}  {s.title}")
    return 0


def _describe(s: Study) -> dict[str, Any]:
    return {"id": s.id, "title": s.title, "claim": s.claim, "status": s.status, "seeds": list(s.seeds),
            "eval": list(s.eval), "command": list(s.command), "cited": list(s.cited), "scripts": list(s.scripts),
            "preregistration": s.preregistration, "preregistration_commit": s.preregistration_commit,
            "records": count_records(s.records_path()), "folder": f"studies/{s.id}"}


def eval_args(study: Study, workers: int | None, fresh: bool) -> argparse.Namespace:
    """The parsed ``eval`` arguments of a study, with ``--out studies/ID`` (and the run's own options)."""
    argv = [*study.eval_argv(), *([f"--workers={workers}"] if workers is not None else []),
            *(["--fresh"] if fresh else [])]
    p = Parser(prog=f"{PROG} eval (study {study.id})")
    eval_arguments(p)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv[1:])
    args.argv = argv
    return args


def _say_versions(study: Study) -> None:
    """One line on stderr when stored records of the study were written by other code than this."""
    versions = study.code_versions()
    other = sum(n for v, n in versions.items() if v != code_version())
    if other:
        print(f"{PROG}: studies/{study.id}: {other} of {sum(versions.values())} stored records were written by "
              f"other code than {code_version()} (or before records carried code_version); they are kept as "
              "they are: --fresh recomputes every episode", file=sys.stderr)


def cmd_study_run(args: argparse.Namespace) -> int:
    """``study run ID [--workers N] [--fresh]``: the study's ``eval`` into ``studies/ID`` (resumed), from the
    repository's root; a script study runs its command."""
    root = find_root()
    study = get_study(load_index(root), args.id)
    if not study.is_sweep:
        if args.workers is not None or args.fresh:
            raise UsageError(f"study {study.id} is a script; --workers and --fresh do not apply")
        cmd = [sys.executable if study.command[0] == "python" else study.command[0], *study.command[1:]]
        print(f"{PROG}: study {study.id}: {' '.join(study.command)}", file=sys.stderr)
        return subprocess.run(cmd, cwd=root, check=False).returncode
    parsed = eval_args(study, args.workers, args.fresh)
    with contextlib.chdir(root):  # the index's paths (--setups, --data, --out) are relative to the root
        if not args.fresh:
            _say_versions(study)
        return cmd_eval(parsed)


def register(sub: Any) -> None:
    """Add ``report``, ``compare``, ``rerun`` and ``study`` to the subcommands."""
    p = sub.add_parser("report", help="tables generated from stored records; paired tests")
    rsub = p.add_subparsers(dest="report_command", required=True, parser_class=type(p))
    t = rsub.add_parser("tables", help="re-render every <!-- table: STUDY KIND ... --> block from the stored "
                                       "records (README.md, docs/, studies/)")
    t.add_argument("files", nargs="*", metavar="FILE.md", help="markdown files (default: README.md, docs/**/*.md, "
                                                               "studies/**/*.md)")
    t.add_argument("--check", action="store_true", help="change nothing; exit 1 listing each block that differs")
    t.epilog = f"kinds: {', '.join(KINDS)} (scenarios/report/tables.py documents each and its options)"
    t.set_defaults(func=cmd_tables)
    q = rsub.add_parser("paired", help="paired errors (Wilcoxon) and successes (McNemar) of two methods")
    q.add_argument("results", metavar="RESULTS", help="a results.jsonl, a folder holding one, or a study id")
    q.add_argument("--a", required=True, help="the method compared")
    q.add_argument("--b", required=True, type=spec_list, help="the methods it is compared with, comma-separated")
    q.add_argument("--metric", default="task_error_m", help="the paired metric (default task_error_m)")
    q.set_defaults(func=cmd_paired)

    c = sub.add_parser("compare", help="two sweeps' records field by field (exit 1 when anything but timings "
                                       "differs)")
    c.add_argument("old", metavar="OLD", help="a results.jsonl, a folder holding one, or a study id")
    c.add_argument("new", metavar="NEW", help="the same, to compare with OLD")
    c.add_argument("--ignore", default="", metavar="KEY,..", help="keys not compared, besides the timings")
    c.add_argument("--strict", action="store_true", help="a key present in NEW only is a difference too")
    c.set_defaults(func=cmd_compare)

    r = sub.add_parser("rerun", help="stored records run again under this code: the same physical outcome? "
                                     "(runs physics)")
    r.add_argument("records", nargs="+", metavar="RECORDS", help="results.jsonl files, folders or study ids")
    r.add_argument("--per", type=int, default=10, help="records sampled per file (default 10)")
    r.add_argument("--seed", type=int, default=0, help="seed of the sampling (default 0)")
    r.add_argument("--methods", type=spec_list, default=None, help="sample only these methods' records")
    r.set_defaults(func=cmd_rerun)
    register_study(sub)


def register_study(sub: Any) -> None:
    """Add ``study`` to the subcommands."""
    p = sub.add_parser("study", help="the stored studies (studies/index.toml): list them, run or resume one")
    ssub = p.add_subparsers(dest="study_command", required=True, parser_class=type(p))
    q = ssub.add_parser("list", help="a line a study: id, status, seeds, stored records, title")
    q.add_argument("--json", action="store_true", help="one JSON list with every field of the index")
    q.set_defaults(func=cmd_study_list)
    q = ssub.add_parser("run", help="run or resume a study: its eval into studies/ID (or its script)")
    q.add_argument("id", metavar="ID", help="the study's id (tpinfer-sim study list)")
    q.add_argument("--workers", type=int, default=None, help="parallel worker processes (default: the cores)")
    q.add_argument("--fresh", action="store_true", help="discard the stored records and recompute every episode")
    q.set_defaults(func=cmd_study_run)


__all__ = ["cmd_compare", "cmd_paired", "cmd_rerun", "cmd_study_list", "cmd_study_run", "cmd_tables", "eval_args",
           "register", "register_study"]
