#!/usr/bin/env python3
"""Ablation of TP-inference on the four tasks, without physics: which setting moves the task-point error.

For every task, position, seed and demonstration, Test 1 (fit on all nine,
retrieve one) and Test 2 (fit on the other eight), the factors are changed
one at a time over a full factorial:

- frame constraint: rigid 3-D Procrustes (the thesis) or yaw-only (``planar_axis="z"``);
- λ of eq 3.1 in the covariances behind the eq 3.2 weights (``reg_weights``):
  1e-3 m² (the thesis), 1e-5 m², or ``auto`` (leave-one-out on the training set);
- λ of eq 3.1 in the covariances fused by the product of Gaussians, eq 3.5-3.6
  (``reg_product``): the same three; both ``auto`` is the shared search of
  ``TPInference(reg="auto")`` (the ``tp-planar`` rule);
- inferred frames (the seats known, the object frame inferred by §3.3) or the
  true frames (the test demonstration's own object frame given in
  ``known_frames``, so only the retrieval of §3.4 is measured).

The figure is the median task-point error [mm], ``task_point_error(pred.robot,
test.robot, task.task_point(test))``, over all positions, seeds and
demonstrations. A second table gives the λ the rule chose per task.

    python studies/thesis_protocol/ablation_tp.py [--seeds 0,1,2] [--tasks ...] [--workers 2] [--out table.md]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor

import numpy as np

AUTO = "auto"
CONSTRAINTS = {"rigid": None, "yaw-only": "z"}
LAMBDAS = (1e-3, 1e-5, AUTO)
FRAMES = ("inferred", "true")
TASKS = ("cuppile", "tower", "drink", "signature")
PROTOCOLS = ("test1", "test2")


def model_options(constraint: str, lam_w, lam_p) -> dict:
    """TPInference keywords of one configuration (both auto: the shared search of reg='auto')."""
    opts = {"planar_axis": CONSTRAINTS[constraint]}
    if lam_w == AUTO and lam_p == AUTO:
        opts["reg"] = AUTO
    else:
        opts["reg_weights"], opts["reg_product"] = lam_w, lam_p
    return opts


def configs() -> list[tuple[str, object, object]]:
    return list(itertools.product(CONSTRAINTS, LAMBDAS, LAMBDAS))


def run_unit(args: tuple[str, int, int]) -> tuple[list[tuple], list[tuple]]:
    """All configurations on one (task, seed, position): error rows and chosen-λ rows."""
    from threadpoolctl import threadpool_limits

    from scenarios import episode as protocol
    from scenarios.tasks import get_task
    from tpinfer import TPInference
    from tpinfer.metrics import task_point_error

    task_name, seed, position = args
    task = get_task(task_name)
    demos = protocol.demonstrations(task, position, seed)
    # the thesis' TP model: the human's seat and the objects, the robot's seat and the objects (task facts)
    human_frames = (task.facts.seat("human"), *task.facts.objects())
    robot_frames = (task.facts.seat("robot"), *task.facts.objects())
    errors, lambdas = [], []
    with threadpool_limits(limits=1):
        for proto in PROTOCOLS:
            sets = [(None, list(demos))] if proto == "test1" else [(k, None) for k in range(1, len(demos) + 1)]
            for held, train in sets:
                train = train if train is not None else protocol.split(demos, held, proto)[0]
                tests = list(range(1, len(demos) + 1)) if held is None else [held]
                for cfg in configs():
                    m = TPInference(human_frames=human_frames, robot_frames=robot_frames,
                                    **model_options(*cfg)).fit(train)
                    if cfg[1] == AUTO or cfg[2] == AUTO:
                        scale = m.reg_choice_.scale
                        lambdas.append((task_name, proto, cfg, m.reg_weights_, m.reg_product_, scale))
                    for k in tests:
                        test = demos[k - 1]
                        seats = protocol.known_frames(task, test)
                        for mode in FRAMES:
                            known = seats if mode == "inferred" else {**seats, **{
                                n: test.frames[n] for n in human_frames if n in test.frames}}
                            pred = m.predict(test.human, known_frames=known)
                            err = task_point_error(pred.robot, test.robot, int(task.task_point(test)))
                            errors.append((task_name, proto, cfg, mode, 1e3 * err))
    return errors, lambdas


def label(lam) -> str:
    return lam if isinstance(lam, str) else f"{lam:.0e}".replace("e-0", "e-")


def note(cfg: tuple, mode: str) -> str:
    if mode != "inferred":
        return ""
    return {("rigid", 1e-3, 1e-3): "`tp` (thesis)", ("yaw-only", 1e-5, 1e-5): "old `tp-planar`",
            ("yaw-only", AUTO, AUTO): "`tp-planar` (rule)"}.get(cfg, "")


def error_table(errors: list[tuple], tasks: list[str]) -> list[str]:
    by = defaultdict(list)
    for task, proto, cfg, mode, e in errors:
        by[(task, proto, cfg, mode)].append(e)
    head = "| frames | Procrustes | λ weights | λ product | " + " | ".join(
        f"{t} T{p[-1]}" for t in tasks for p in PROTOCOLS) + " | method |"
    lines = [head, "|" + "---|" * (5 + 2 * len(tasks))]
    for mode in FRAMES:
        for cfg in configs():
            cells = []
            for t in tasks:
                for p in PROTOCOLS:
                    v = by.get((t, p, cfg, mode))
                    cells.append(f"{np.median(v):.1f}" if v else "n/a")
            lines.append(f"| {mode} | {cfg[0]} | {label(cfg[1])} | {label(cfg[2])} | " + " | ".join(cells)
                         + f" | {note(cfg, mode)} |")
    n = {t: len(by.get((t, "test2", configs()[0], "inferred"), [])) for t in tasks}
    lines += ["", "Episodes per cell (Test 1 = Test 2): " + ", ".join(f"{t} {n[t]}" for t in tasks) + "."]
    return lines


def lambda_table(lambdas: list[tuple], tasks: list[str]) -> list[str]:
    lines = ["| task | protocol | fits | λ chosen [m²], median (min-max) | c = λ / s², median (min-max) |",
             "|---|---|---|---|---|"]
    for t in tasks:
        for p in PROTOCOLS:
            rows = [r for r in lambdas if r[0] == t and r[1] == p and r[2] == ("yaw-only", AUTO, AUTO)]
            if not rows:
                continue
            lam = np.array([r[3] for r in rows])
            c = lam / np.array([r[5] for r in rows])
            lines.append(f"| {t} | T{p[-1]} | {len(rows)} | {np.median(lam):.2e} ({lam.min():.1e}-{lam.max():.1e}) "
                         f"| {np.median(c):.1e} ({c.min():.0e}-{c.max():.0e}) |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated sweep seeds (default 0,1,2)")
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--positions", default="all", help="'all' or comma-separated positions")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="write the tables as markdown to this file")
    args = ap.parse_args(argv)
    from scenarios.tasks import get_task

    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    units = []
    for t in tasks:
        n_pos = get_task(t).n_positions
        positions = range(1, n_pos + 1) if args.positions == "all" else \
            [int(p) for p in args.positions.split(",") if int(p) <= n_pos]
        units += [(t, s, p) for s in seeds for p in positions]
    t0 = time.perf_counter()
    errors, lambdas = [], []
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as ex:
        for e, lam in ex.map(run_unit, units):
            errors += e
            lambdas += lam
    wall = time.perf_counter() - t0
    text = ["# TP-inference ablation (no physics)", "",
            f"Median task-point error [mm] over positions {args.positions}, seeds {','.join(map(str, seeds))} and "
            "demonstrations 1-9; T1 = Test 1, T2 = Test 2 (held out).", "",
            *error_table(errors, tasks), "", "## λ chosen by the rule (`tp-planar`: yaw-only, reg='auto')", "",
            *lambda_table(lambdas, tasks), "", f"Wall time {wall:.0f} s on {args.workers} worker(s).", "",
            "Regenerate: `python studies/thesis_protocol/ablation_tp.py " + " ".join(argv or sys.argv[1:]) + "`"]
    out = "\n".join(text) + "\n"
    print(out)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
