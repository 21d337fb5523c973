"""``study list`` (the studies of ``studies/index.toml``) and ``study run ID`` (run or resume one)."""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
from typing import Any

from scenarios.cli.args import PROG, Parser, UsageError
from scenarios.cli.sweep import cmd_eval, eval_arguments
from scenarios.episode import code_version
from scenarios.report.studies import Study, count_records, find_root, get_study, load_index


def cmd_list(args: argparse.Namespace) -> int:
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


def cmd_run(args: argparse.Namespace) -> int:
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
    """Add ``study`` to the subcommands."""
    p = sub.add_parser("study", help="the stored studies (studies/index.toml): list them, run or resume one")
    ssub = p.add_subparsers(dest="study_command", required=True, parser_class=type(p))
    q = ssub.add_parser("list", help="a line a study: id, status, seeds, stored records, title")
    q.add_argument("--json", action="store_true", help="one JSON list with every field of the index")
    q.set_defaults(func=cmd_list)
    q = ssub.add_parser("run", help="run or resume a study: its eval into studies/ID (or its script)")
    q.add_argument("id", metavar="ID", help="the study's id (tpinfer-sim study list)")
    q.add_argument("--workers", type=int, default=None, help="parallel worker processes (default: the cores)")
    q.add_argument("--fresh", action="store_true", help="discard the stored records and recompute every episode")
    q.set_defaults(func=cmd_run)


__all__ = ["cmd_list", "cmd_run", "eval_args", "register"]
