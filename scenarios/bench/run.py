"""``tpinfer-sim bench``: speed figures of the core, the methods and the simulator.

Each part lives next to what it measures and returns a flat ``{key: number}``
dict; this module only runs them in one process and merges the figures, so
ratios are always against a baseline measured in the same run.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable

#: (module, function) of each bench part, run in this order.
PARTS: tuple[tuple[str, str], ...] = (
    ("scenarios.bench.core", "bench_core"),
    ("scenarios.bench.methods", "bench_methods"),
    ("scenarios.bench.recommended", "bench_recommended"),
    ("scenarios.bench.sim", "bench_sim"),
    ("scenarios.bench.sweep", "bench_sweep"),
)


def median_ms(fn: Callable[[], object], repeats: int = 50, warmup: int = 3) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls, in [ms]."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    times.sort()
    return 1e3 * times[len(times) // 2]


def run_bench(quick: bool = False) -> dict[str, float]:
    """Run every bench part and merge their figures."""
    out: dict[str, float] = {}
    for mod_name, fn_name in PARTS:
        out.update(getattr(importlib.import_module(mod_name), fn_name)(quick=quick))
    return out
