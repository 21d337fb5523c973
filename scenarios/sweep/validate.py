"""Validity of demonstrations: the oracle must succeed in its own scene, the shifted oracle must fail.

For every demonstration (of a data file, or of the generator) two physical
episodes: the demonstration's own robot movement executed in its own scene
(the oracle), and the same movement moved 1.5 cup radii horizontally at the
task point, in a random direction drawn from a seed of the demonstration's
identity (the shifted oracle). A demonstration whose oracle fails, or whose
shifted oracle succeeds, cannot judge a method: ``tpinfer-sim validate``
lists them and why, before a sweep is trusted on them (DESIGN.md, "What a
verdict must satisfy").
"""

from __future__ import annotations

import math
import multiprocessing
import time
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from scenarios import episode as protocol
from scenarios.episode import execute_trajectory
from scenarios.sweep.isolation import blas_env, pin_blas
from scenarios.tasks import task_names
from tpinfer import TPInferError

#: Shift of the shifted oracle, in cup radii.
SHIFT_RADII = 1.5
#: The largest shift ``--shift-radii`` accepts, in cup radii (beyond it the movement leaves the table).
MAX_SHIFT_RADII = 10.0


class ValidityError(TPInferError, ValueError):
    """A validity check is asked for something it cannot do (a shift that is not a positive number)."""


def exit_status(outcomes: Sequence[dict]) -> int:
    """``validate``'s exit status: 0 when every demonstration can judge a method, 1 when one cannot or none
    was checked."""
    return 0 if outcomes and all(o["valid"] for o in outcomes) else 1


@dataclass(frozen=True)
class ValidityJob:
    """One demonstration to check: its task, position, demo number, and where it comes from."""

    task: str
    position: int
    demo: int
    seed: int = 0
    data: str | None = None
    shift_radii: float = SHIFT_RADII
    setups: str | None = None  # a --setups file of table layouts (the task's own when None)


def jobs_for(tasks: Iterable[str], seed: int = 0, data: str | None = None, positions: Sequence[int] | None = None,
             demos: Sequence[int] | None = None, shift_radii: float = SHIFT_RADII) -> list[ValidityJob]:
    """Every demonstration of ``tasks`` (optionally only ``positions`` / ``demos``) as jobs.

    Raises:
        ValidityError: ``shift_radii`` not a finite number in (0, :data:`MAX_SHIFT_RADII`].
    """
    if not (isinstance(shift_radii, int | float) and math.isfinite(shift_radii) and 0 < shift_radii <= MAX_SHIFT_RADII):
        raise ValidityError(f"--shift-radii {shift_radii!r}: give the shifted oracle's displacement in cup radii, a "
                            f"number in (0, {MAX_SHIFT_RADII:g}] (the validity check uses 1.5)")
    out = []
    for name in tasks:
        task = protocol.resolve_task(name)
        for p in protocol.all_positions(task, data):
            if positions and p not in positions:
                continue
            for k in protocol.numbered_demos(task, p, seed, data):
                if not demos or k in demos:
                    out.append(ValidityJob(task.name, int(p), int(k), int(seed), data, float(shift_radii)))
    return out


def check_one(job: ValidityJob) -> dict:
    """Oracle and shifted oracle of one demonstration -> a plain dict of the outcome."""
    with threadpool_limits(1):
        task = protocol.resolve_task(job.task, job.setups)
        demo = protocol.numbered_demos(task, job.position, job.seed, job.data)[job.demo]
        out = {"task": job.task, "position": job.position, "demo": job.demo, "data": job.data}
        t0 = time.perf_counter()
        res = execute_trajectory(task, demo, demo.robot, demo.gripper, seed=job.seed)
        out["oracle"] = {"success": bool(res.success), "predicates": dict(res.predicates), "failure": res.failure}
        index = task_names().index(job.task) if job.task in task_names() else 0
        rng = np.random.default_rng([job.seed, job.position, job.demo, index])
        shifted = task.shifted_robot(demo, job.shift_radii * task.cup_radius, rng)
        tp = task.task_point(demo)
        vec = shifted[tp] - demo.robot[tp]
        line = demo.robot[tp, :2] - np.asarray(task.scene(demo).robot_base)[:2]
        rel = float(np.degrees(np.arctan2(vec[1], vec[0]) - np.arctan2(line[1], line[0])))
        res2 = execute_trajectory(task, demo, shifted, demo.gripper, seed=job.seed)
        out["shifted"] = {"success": bool(res2.success), "predicates": dict(res2.predicates),
                          "failure": res2.failure, "shift_m": [float(v) for v in vec],
                          "angle_from_base_line_deg": (rel + 180) % 360 - 180}
        out["valid"] = out["oracle"]["success"] and not out["shifted"]["success"]
        out["shift_radii"] = float(job.shift_radii)
        out["wall_s"] = time.perf_counter() - t0
    return out


def run_checks(jobs: Sequence[ValidityJob], workers: int = 1) -> Iterator[dict]:
    """The outcomes of ``jobs`` in order (in ``workers`` processes when more than one)."""
    if workers > 1 and len(jobs) > 1:
        with blas_env(), ProcessPoolExecutor(max_workers=min(workers, len(jobs)), initializer=pin_blas,
                                             mp_context=multiprocessing.get_context("spawn")) as pool:
            yield from pool.map(check_one, jobs, chunksize=1)
        return
    for job in jobs:
        yield check_one(job)


def why(outcome: dict) -> str:
    """One line: why a demonstration cannot judge a method (empty when it is valid)."""
    parts = []
    o, s = outcome["oracle"], outcome["shifted"]
    if not o["success"]:
        failed = [k for k, v in o["predicates"].items() if not v]
        parts.append("its own robot movement fails" + (f" ({o['failure']})" if o["failure"] else "")
                     + (f": {', '.join(failed)} false" if failed else ""))
    if s["success"]:
        parts.append(f"the movement shifted {outcome.get('shift_radii', SHIFT_RADII):g} cup radii still succeeds "
                     f"(shift at "
                     f"{s['angle_from_base_line_deg']:.0f} deg from the base line)")
    return "; ".join(parts)


def summary_lines(outcomes: Sequence[dict]) -> list[str]:
    """The table of ``validate``: per task oracle and shifted successes, then one line per invalid demo."""
    lines = [f"{'task':<10} {'oracle':>14} {'shifted':>14}"]
    for name in dict.fromkeys(r["task"] for r in outcomes):
        rs = [r for r in outcomes if r["task"] == name]
        n, o = len(rs), sum(r["oracle"]["success"] for r in rs)
        s = sum(r["shifted"]["success"] for r in rs)
        lines.append(f"{name:<10} {o:>3}/{n:<3} {100 * o / n:5.1f}% {s:>3}/{n:<3} {100 * s / n:5.1f}%")
    bad = [r for r in outcomes if not r["valid"]]
    for r in bad:
        lines.append(f"  {r['task']} position {r['position']} demo {r['demo']}: {why(r)}")
    lines.append(f"{len(outcomes) - len(bad)} of {len(outcomes)} demonstrations can judge a method"
                 + ("" if not bad else f"; {len(bad)} cannot (listed above)"))
    return lines
