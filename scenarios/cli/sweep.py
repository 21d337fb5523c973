"""``eval``: a sweep over tasks, positions, demos, protocols, methods and seeds, resumable, with its report."""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
import time
from pathlib import Path
from typing import Any

from scenarios import report, sweep
from scenarios.cli.args import (
    PROG,
    int_list,
    methods_help,
    observe_options,
    spec_list,
    str_list,
    timeout_option,
    vary_list,
)
from scenarios.cli.output import print_summary
from scenarios.data.source import tasks_in
from scenarios.episode import EpisodeSpec
from scenarios.methods import RECOMMENDED
from scenarios.tasks import task_names


def plan(args: argparse.Namespace) -> list[EpisodeSpec]:
    """The episodes of an ``eval`` command line (checked before anything runs)."""
    if args.data is not None:
        tasks = args.tasks or tasks_in(args.data)
    else:
        tasks = args.tasks or task_names()
    seeds = args.seeds if args.seeds is not None else [args.seed]
    return sweep.plan_sweep(tasks, args.methods, args.protocols, args.positions, args.demos, seeds,
                            data=args.data, setups=args.setups, vary=args.vary, observe=args.observe,
                            replan_hz=args.replan_hz)


def cmd_eval(args: argparse.Namespace) -> int:
    """Run (or resume) the sweep of ``args`` into ``--out`` and write its report; print the summary."""
    specs = plan(args)
    out = Path(args.out)
    with sweep.FolderLock(out) as lock:  # held for the whole sweep, --fresh and the report included
        if args.fresh:
            sweep.discard_results(lock)
        _say_resuming(specs, out)
        t0 = time.perf_counter()
        try:
            results = sweep.run_sweep(specs, out, workers=args.workers, executor=args.executor,
                                      progress=not args.quiet, episode_timeout=args.episode_timeout, lock=lock)
        except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM as Interrupted: the workers are stopped
            return _say_interrupted(exc, out)
        wall = time.perf_counter() - t0
        command = " ".join([PROG, *map(shlex.quote, args.argv)])
        paths = report.write_report(results, out, seed=specs[0].seed if specs else 0, plots=not args.no_plots,
                                    command=command, wall_time_s=wall)
    print_summary(json.loads(paths["summary"].read_text()), len(results), wall, out, paths, args.json)
    return 0


def _say_resuming(specs: list[EpisodeSpec], out: Path) -> None:
    """One line on stderr when some of ``specs`` are already in ``out``'s results."""
    path = out / sweep.RESULTS_FILE
    wanted = {s.key for s in specs}
    done = sum(sweep.result_key(r) in wanted for r in sweep.load_results(path))
    if done:
        print(f"{PROG}: resuming: {done} of {len(specs)} episodes already in {path} "
              "(use --fresh to recompute them, e.g. after changing the code)", file=sys.stderr)


def _say_interrupted(exc: BaseException, out: Path) -> int:
    """One line on how to resume a stopped sweep; the exit status 128 + signal (130 SIGINT, 143 SIGTERM)."""
    signum = getattr(exc, "signum", int(signal.SIGINT))
    path = out / sweep.RESULTS_FILE
    done = len(sweep.load_results(path))
    print(f"{PROG}: stopped by {signal.Signals(signum).name}; {done} episode(s) saved in {path}: "
          "run the same command again to resume", file=sys.stderr)
    return 128 + signum


def eval_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``eval`` (a study's arguments are the same)."""
    p.add_argument("--tasks", type=str_list, default=None, help="comma-separated tasks (default all)")
    p.add_argument("--methods", type=spec_list, default=[RECOMMENDED],
                   help=f"comma-separated method specs: {methods_help()} (default {RECOMMENDED})")
    p.add_argument("--protocols", type=str_list, default=["test1", "test2"],
                   help="test1, test2 (the thesis' tests, the default) and test3 (leave one position out)")
    p.add_argument("--positions", type=int_list, default=None, help="e.g. 1,2 or 1-3 (default all)")
    p.add_argument("--demos", type=int_list, default=None, help="e.g. 1-9 (default all)")
    p.add_argument("--seed", type=int, default=0, help="sweep seed (default 0)")
    p.add_argument("--seeds", type=int_list, default=None,
                   help="several demonstration seeds in one sweep, e.g. 0,1,2 (overrides --seed)")
    p.add_argument("--data", metavar="DATA.npz", default=None,
                   help="take the demonstrations from this npz data file (or folder of them); tasks, positions "
                        "and demos default to those in the data")
    p.add_argument("--setups", metavar="FILE.json", default=None,
                   help="demonstrate the tasks on your own table layouts (JSON list of setups)")
    p.add_argument("--vary", type=vary_list, default=None, metavar="NAME=V1,V2,..",
                   help="sweep one variability of the generated demonstrations (SI units), e.g. noise=0,0.002,0.005 "
                        "(marker noise [m]), dropout=0,0.1,0.2 (occluded fraction), big_move_prob=0,0.15,0.3 "
                        "(outlier movements), timing=0,0.3,0.6 (rhythm spread)")
    observe_options(p, sweep=True)
    p.add_argument("--workers", type=int, default=None,
                   help="parallel worker processes (default and at most: the cores available)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local process pool or Ray (RAY_ADDRESS for a cluster)")
    p.add_argument("--fresh", action="store_true", help="discard the results already in --out and recompute")
    timeout_option(p)
    p.add_argument("--no-plots", action="store_true", help="skip the plots (summary.json and report.md only)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print summary.json on stdout")


def register(sub: Any) -> None:
    """Add ``eval`` to the subcommands."""
    p = sub.add_parser("eval", help="a sweep over tasks, positions, demos, protocols and methods, with a report")
    eval_arguments(p)
    p.add_argument("--out", default="eval_results", metavar="DIR", help="output folder (default eval_results)")
    p.set_defaults(func=cmd_eval)


__all__ = ["cmd_eval", "eval_arguments", "plan", "register"]
