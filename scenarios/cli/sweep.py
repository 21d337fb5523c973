"""``eval``: a sweep over tasks, positions, demos, protocols, methods and seeds, resumable, with its report;
``layouts draw``: table layouts drawn from the layout distribution, kept by feasibility and the oracle.

(``layouts`` lives here, beside ``eval --layouts draw:N``, and not in a module of its own: the cli folder
holds at most 8 modules, tests/test_import_graph.py.)
"""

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
    UsageError,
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
from scenarios.layout.sampler import describe_setup
from scenarios.methods import RECOMMENDED
from scenarios.sweep import layouts as drawn
from scenarios.sweep.runner import available_cores
from scenarios.tasks import task_names


def plan(args: argparse.Namespace) -> list[EpisodeSpec]:
    """The episodes of an ``eval`` command line (checked before anything runs)."""
    layouts = getattr(args, "layouts", "default")
    if args.data is not None:
        drawn.check_exclusive(layouts, args.setups, args.data)
        tasks = args.tasks or tasks_in(args.data)
    elif drawn.parse_layouts(layouts) is not None:
        tasks = args.tasks or drawn.drawable_task_names()
    else:
        tasks = args.tasks or task_names()
    seeds = args.seeds if args.seeds is not None else [args.seed]
    out = getattr(args, "out", None)
    return sweep.plan_sweep(tasks, args.methods, args.protocols, args.positions, args.demos, seeds,
                            data=args.data, setups=args.setups, vary=args.vary, observe=args.observe,
                            replan_hz=args.replan_hz, layouts=layouts,
                            layouts_dir=None if out is None else Path(out) / drawn.LAYOUTS_FOLDER,
                            workers=_workers(args.workers), say=_say)


def _workers(requested: int | None) -> int:
    """Worker processes for physics outside a sweep: ``requested`` (default all cores), at most the cores."""
    return max(1, min(requested or available_cores(), available_cores()))


def _say(line: str) -> None:
    print(f"{PROG}: {line}", file=sys.stderr, flush=True)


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
    p.add_argument("--layouts", type=layouts_arg, default="default", metavar="default|draw:N",
                   help="default: the tasks' own layouts; draw:N: for each seed and task N layouts drawn from the "
                        "layout distribution and kept by feasibility and the oracle (tpinfer-sim layouts draw), "
                        "written to OUT/layouts/ and reused from there (delete them to draw again); test3 then fits "
                        "on N-1 drawn layouts and predicts on the one left out; not with --setups or --data; tasks "
                        "default to those on the shared table")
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


def layouts_arg(text: str) -> str:
    """``--layouts``: ``default`` or ``draw:N`` (canonical form), else one argparse line."""
    try:
        n = drawn.parse_layouts(text)
    except drawn.LayoutDrawError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return "default" if n is None else f"draw:{n}"


def layout_count(text: str) -> int:
    """``layouts draw N``: a whole number in 1..MAX_LAYOUTS, else one argparse line."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"N {text!r} is not a whole number; give 1..{drawn.MAX_LAYOUTS}") from None
    if not 1 <= n <= drawn.MAX_LAYOUTS:
        raise argparse.ArgumentTypeError(f"N {n}: give 1..{drawn.MAX_LAYOUTS} layouts")
    return n


def cmd_layouts_draw(args: argparse.Namespace) -> int:
    """``layouts draw N --task T --seed S --out F.json``: N kept layouts into F.json; a line a layout, the counts."""
    out = Path(args.out)
    if out.suffix != ".json":
        raise UsageError(f"--out {args.out!r}: give a file name ending in .json")
    if not out.parent.exists():
        raise UsageError(f"--out {args.out!r}: folder {str(out.parent)!r} does not exist")
    if args.max_tries is not None and args.max_tries < 1:
        raise UsageError(f"--max-tries {args.max_tries}: give at least 1")

    def progress(c: drawn.Candidate) -> None:
        if not args.quiet:
            what = f"kept as layout {c.position}" if c.kept else f"refused: {c.reason}: {c.detail}"
            _say(f"candidate {c.index}: {what} ({c.demos_checked} demonstrations checked, {c.physics_s:.1f} s)")

    result = drawn.draw_layouts(args.task, args.n, args.seed, workers=_workers(args.workers),
                                max_tries=args.max_tries, progress=progress)
    drawn.write_layouts(out, result.setups)
    for i, s in enumerate(result.setups, start=1):
        print(f"{i:>3}  {describe_setup(s)}")
    print(f"{result.summary()}; written to {out} (pass it to --setups)")
    return 0


def register(sub: Any) -> None:
    """Add ``eval`` and ``layouts`` to the subcommands."""
    p = sub.add_parser("eval", help="a sweep over tasks, positions, demos, protocols and methods, with a report")
    eval_arguments(p)
    p.add_argument("--out", default="eval_results", metavar="DIR", help="output folder (default eval_results)")
    p.set_defaults(func=cmd_eval)
    p = sub.add_parser("layouts", help="table layouts drawn from the layout distribution, kept by the oracle")
    lsub = p.add_subparsers(dest="layouts_command", required=True, parser_class=type(p))
    q = lsub.add_parser("draw", help="draw N layouts a task can be done and judged on, into a --setups file")
    q.add_argument("n", metavar="N", type=layout_count, help=f"layouts to keep, 1..{drawn.MAX_LAYOUTS}")
    q.add_argument("--task", required=True, help="the task whose feasibility and oracle keep a layout: "
                                                 + ", ".join(drawn.drawable_task_names()))
    q.add_argument("--seed", type=int, default=0, help="seed of the candidates and of the checked demonstrations "
                                                       "(eval --seed S on the file plays those; default 0)")
    q.add_argument("--out", required=True, metavar="F.json", help="the layouts file to write (a --setups file)")
    q.add_argument("--workers", type=int, default=None, help="processes for the physics (default: the cores)")
    q.add_argument("--max-tries", type=int, default=None, metavar="M",
                   help="most candidates to draw (default 20 + 10 N)")
    q.add_argument("--quiet", action="store_true", help="no line a candidate on stderr")
    q.set_defaults(func=cmd_layouts_draw)


__all__ = ["cmd_eval", "cmd_layouts_draw", "eval_arguments", "layout_count", "layouts_arg", "plan", "register"]
