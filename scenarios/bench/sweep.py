"""A sweep's wall time against the physics it ran: what the testbed adds around MuJoCo's steps.

``sweep_over_physics`` is the wall time of a sweep of real episodes on one worker (plan, the supervised
child's start, demonstrations, the recommended method's fit and predict, the controller, the predicates,
the records) over the sum of its episodes' bare physics (the time spent in ``mj_step``, each record's
``physics_wall_s``); both measured in the same run, so the ratio does not depend on the machine's speed.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

from scenarios.methods import RECOMMENDED
from scenarios.sweep import plan_sweep, run_sweep


def sweep_figures(demos: int) -> tuple[float, float]:
    """(sweep wall [s], summed bare physics [s]) of Cuppile position 1, Test 2, ``demos`` demonstrations, the
    recommended method, one worker."""
    specs = plan_sweep(["cuppile"], [RECOMMENDED], ["test2"], positions=[1], demos=list(range(1, demos + 1)), seed=0)
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        res = run_sweep(specs, folder, workers=1, progress=False)
        wall = time.perf_counter() - t0
    return wall, float(sum(r.get("physics_wall_s") or 0.0 for r in res))


def bench_sweep(quick: bool = False) -> dict[str, float]:
    """``sweep_over_physics`` (median of the runs' ratios), ``sweep_wall_s`` and ``sweep_bare_physics_s``, from
    sweeps of 3 (quick) or 9 episodes."""
    runs = [sweep_figures(3 if quick else 9) for _ in range(1 if quick else 2)]
    return {
        "sweep_over_physics": float(np.median([w / p for w, p in runs])),
        "sweep_wall_s": float(np.median([r[0] for r in runs])),
        "sweep_bare_physics_s": float(np.median([r[1] for r in runs])),
    }


__all__ = ["bench_sweep", "sweep_figures"]
