"""Predict speed of two checkouts of this project, interleaved in one process: a ratio, not a noisy figure.

    git worktree add /tmp/base 78ea104
    python scripts/bench_ab.py /tmp/base .          # baseline first, then the candidate

The bench's predict calls (``scenarios.bench.methods``' data: 9 demonstrations, T = 200) are
built from each checkout's own ``tpinfer`` and ``scenarios`` (imported one after the other).
Every round times 20 calls of every key for the baseline and then for the candidate, so both see
the same machine state; printed per key: the median over rounds of each [ms] and the median of
the per-round ratios candidate / baseline. On a shared, noisy machine a figure can move by 2x
between runs of ``tpinfer-sim bench``, the ratio within a round far less.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits


def load(root: str):
    """``tpinfer`` and the bench's data module imported from the checkout at ``root`` (``scenarios.bench.methods``;
    ``scenarios.bench_methods`` in a checkout from before the wings)."""
    for name in [k for k in sys.modules if k.split(".")[0] in ("tpinfer", "scenarios")]:
        del sys.modules[name]
    sys.path.insert(0, root)
    try:
        try:
            bm = importlib.import_module("scenarios.bench.methods")
        except ModuleNotFoundError:
            bm = importlib.import_module("scenarios.bench_methods")
        import tpinfer
    finally:
        sys.path.pop(0)
    return tpinfer, bm


def calls(tp, bm) -> dict:
    """The bench's predict calls, as zero-argument callables, on fitted models of one checkout."""
    demos = bm.frame_demos(np.random.default_rng(1), n=10)
    train, test = demos[:9], demos[9]
    known = {k: test.frames[k] for k in ("human", "robot")}
    em = tp.TPInferenceEM(planar_axis="z", reg="auto").fit(train)
    planar = tp.TPInference(planar_axis="z", reg="auto").fit(train)
    ml = tp.TPInferenceEM(planar_axis="z", reg="auto", frame_fit="likelihood").fit(train)
    auto = tp.TPInferenceEM(planar_axis="z", reg="auto", frame_fit="auto", reg_score="frames").fit(train)
    rng = np.random.default_rng(0)
    pm_train, pm_test = bm.synthetic_demos(rng, pattern=0), bm.synthetic_demos(rng, n=1, pattern=0)[0]
    promp = tp.InteractionProMP().fit(pm_train)
    h, prefix, p70 = test.human, test.human[:140], pm_test.human[:140]
    return {"tp_em_predict": lambda: em.predict(h, known_frames=known),
            "tp_planar_predict": lambda: planar.predict(h, known_frames=known),
            "tp_ml_predict": lambda: ml.predict(h, known_frames=known),
            "tp_auto_predict": lambda: auto.predict(h, known_frames=known),
            "tp_partial_predict": lambda: planar.predict(prefix, known_frames=known, phase="auto"),
            "promp_partial_predict": lambda: promp.predict(p70, phase="auto", sample_dt=0.01)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", help="root of the baseline checkout")
    ap.add_argument("candidate", help="root of the candidate checkout")
    ap.add_argument("--rounds", type=int, default=25)
    args = ap.parse_args()
    fns = {"baseline": calls(*load(args.baseline)), "candidate": calls(*load(args.candidate))}
    times: dict[str, dict[str, list[float]]] = {tag: {k: [] for k in fns[tag]} for tag in fns}
    with threadpool_limits(limits=1):
        for tag in fns:
            for f in fns[tag].values():
                for _ in range(10):
                    f()
        for _ in range(args.rounds):
            for key in fns["baseline"]:
                for tag in ("baseline", "candidate"):
                    f, t0 = fns[tag][key], time.perf_counter()
                    for _ in range(20):
                        f()
                    times[tag][key].append((time.perf_counter() - t0) / 20 * 1e3)
    for key in fns["baseline"]:
        base, cand = np.array(times["baseline"][key]), np.array(times["candidate"][key])
        print(f"{key:24s} baseline {np.median(base):6.3f} ms  candidate {np.median(cand):6.3f} ms  "
              f"candidate / baseline {np.median(cand / base):.2f}")


if __name__ == "__main__":
    main()
