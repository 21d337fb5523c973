"""``demos`` (write a task's demonstrations), ``import`` (mocap recordings), ``validate`` (the oracle on data)."""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

from scenarios import episode
from scenarios.cli.args import int_list, out_npz
from scenarios.data import import_recordings, load_mapping
from scenarios.data import npz as dataset
from scenarios.data import source as datasource
from scenarios.sweep import validate


def cmd_demos(args: argparse.Namespace) -> int:
    """``tpinfer-sim demos TASK --out DATA.npz``: the generator's demonstrations as an npz data file."""
    task = episode.resolve_task(args.task)
    out = out_npz(args.out)
    for p in args.positions or ():
        episode.check_episode(task, p, 1, "test1")
    demos = episode.generate_task_demos(task, args.positions, seed=args.seed)
    dataset.save_demos(out, demos)
    n_pos = len(args.positions) if args.positions else task.n_positions
    print(f"wrote {len(demos)} demonstrations of {task.name} ({n_pos} positions, seed {args.seed}) to {out}")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    """``tpinfer-sim import TASK FILE... --mapping MAP --out DATA.npz`` (docs/recordings.md)."""
    task = episode.resolve_task(args.task)
    out = out_npz(args.out)
    demos = import_recordings(task, args.files, load_mapping(args.mapping))
    dataset.save_demos(out, demos)
    positions = sorted({d.meta["position"] for d in demos})
    print(f"wrote {len(demos)} recorded demonstrations of {task.name} (positions "
          f"{', '.join(map(str, positions))}) from {len(args.files)} file(s) to {out}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """``tpinfer-sim validate DATA.npz``: every demonstration's oracle and shifted oracle in its scene; exit 1 when
    a demonstration cannot judge a method (its oracle fails, or its shifted oracle succeeds) or none was checked."""
    tasks = datasource.tasks_in(args.data)
    jobs = validate.jobs_for(tasks, data=args.data, shift_radii=args.shift_radii)
    t0 = time.perf_counter()
    outcomes = list(validate.run_checks(jobs, workers=max(1, min(args.workers, os.cpu_count() or 1))))
    if args.json:
        print(json.dumps({"data": args.data, "outcomes": outcomes, "wall_time_s": time.perf_counter() - t0},
                         sort_keys=True))
        return validate.exit_status(outcomes)
    print("\n".join(validate.summary_lines(outcomes)))
    print(f"{2 * len(jobs)} episodes in {time.perf_counter() - t0:.1f} s")
    return validate.exit_status(outcomes)


def register(sub: Any) -> None:
    """Add ``demos``, ``import`` and ``validate`` to the subcommands."""
    p = sub.add_parser("demos", help="write a task's demonstrations (all positions) to an npz")
    p.add_argument("task", help="task name")
    p.add_argument("--positions", type=int_list, default=None, help="e.g. 1,2 or 1-3 (default all)")
    p.add_argument("--seed", type=int, default=0, help="sweep seed (default 0)")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="output file")
    p.set_defaults(func=cmd_demos)

    p = sub.add_parser("import", help="import Motive CSV / C3D recordings as an npz data file (docs/recordings.md)")
    p.add_argument("task", help="task name")
    p.add_argument("files", nargs="+", metavar="FILE", help="Motive CSV (.csv) or C3D (.c3d) recordings")
    p.add_argument("--mapping", required=True, metavar="MAP", help="mapping file (.toml or .json)")
    p.add_argument("--out", required=True, metavar="DATA.npz", help="output file")
    p.set_defaults(func=cmd_import)

    p = sub.add_parser("validate", help="run each demonstration's own robot movement (the oracle) and the "
                                        "oracle shifted 1.5 cup radii in its scene; list those that cannot judge "
                                        "(exit 1 when any)")
    p.add_argument("data", metavar="DATA.npz", help="npz data file (or folder of them)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--shift-radii", type=float, default=1.5, help="shift of the shifted oracle in cup radii")
    p.add_argument("--json", action="store_true", help="print every outcome as one JSON object")
    p.set_defaults(func=cmd_validate)


__all__ = ["cmd_demos", "cmd_import", "cmd_validate", "register"]
