"""Held-out accuracy of the benchmark methods on synthetic interactions (and optionally the task demos).

    python studies/promp_check/promp_accuracy.py [--seeds 5] [--tasks]

Prints, for each data set, the median over seeds of the mean trajectory RMSE
[m] of: the training mean (no inference), the interaction ProMP with K = 1 and
K = 2, and the DMP interaction primitive; Test 1 (retrieve a training
demonstration) and Test 2 (leave-one-out). Then the phase-estimation error
(open-end DTW against the ProMP's human mean) on held-out partial movements.

Data sets:
- ``one``: 9 demonstrations, one interaction pattern (the robot reaches a point
  linearly related to the human's goal, with an arc), 2 mm noise;
- ``two``: 18 demonstrations, two patterns (human goals 40 cm apart, different
  human-to-robot relations), Test 2 on 10 fresh demonstrations;
- ``--tasks``: the task generator's demonstrations (``scenarios.episode``),
  position 1 of each task, Test 2.
"""

from __future__ import annotations

import argparse

import numpy as np

from scenarios.bench.methods import synthetic_demos
from tpinfer import DMPInteractionPrimitive, InteractionProMP, MeanTrajectory, resample

METHODS = {
    "mean": MeanTrajectory,
    "promp K=1": InteractionProMP,
    "promp K=2": lambda: InteractionProMP(n_components=2, random_state=0),
    "dmp-ip": DMPInteractionPrimitive,
}


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


def loo(demos, make) -> tuple[float, float]:
    """Mean RMSE of Test 1 (all in training) and Test 2 (leave-one-out)."""
    full = make().fit(demos)
    t1 = np.mean([rmse(full.predict(d.human).robot, d.robot) for d in demos])
    t2 = []
    for i, d in enumerate(demos):
        model = make().fit(demos[:i] + demos[i + 1:])
        t2.append(rmse(model.predict(d.human).robot, d.robot))
    return float(t1), float(np.mean(t2))


def table(title: str, rows: dict[str, list[tuple[float, ...]]], cols: tuple[str, ...]) -> None:
    print(f"\n{title}")
    print(f"  {'method':<10}" + "".join(f"{c:>12}" for c in cols))
    for name, vals in rows.items():
        med = np.median(np.array(vals), axis=0)
        print(f"  {name:<10}" + "".join(f"{v:12.4f}" for v in np.atleast_1d(med)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--tasks", action="store_true", help="also evaluate on the task demonstrations")
    args = ap.parse_args()

    one = {k: [] for k in METHODS}
    two = {k: [] for k in METHODS}
    phase_err: dict[float, list[float]] = {f: [] for f in (0.3, 0.5, 0.7, 0.9)}
    for seed in range(args.seeds):
        rng = np.random.default_rng(seed)
        demos = synthetic_demos(rng, pattern=0)
        for name, make in METHODS.items():
            one[name].append(loo(demos, make))
        train, test = synthetic_demos(rng, n=18), synthetic_demos(rng, n=10)
        for name, make in METHODS.items():
            model = make().fit(train)
            two[name].append((np.mean([rmse(model.predict(t.human).robot, t.robot) for t in test]),))
        model = InteractionProMP().fit(demos)
        for t in synthetic_demos(rng, n=5, pattern=0):
            scale = rng.uniform(0.6, 1.6)
            n = int(round(200 * scale))
            full = resample(t.human, n)
            for f in phase_err:
                k = int(round(f * (n - 1))) + 1
                phase_err[f].append(abs(model.estimate_phase(full[:k]) - (k - 1) / (n - 1)))
    table("one pattern, 9 demos: RMSE [m]", one, ("Test 1", "Test 2"))
    table("two patterns, 18 demos, 10 held out: RMSE [m]", two, ("held out",))
    print("\nphase estimation |error| on held-out time-scaled partial movements (median / 90th percentile)")
    for f, e in phase_err.items():
        print(f"  observed {f:.0%}: {np.median(e):.3f} / {np.quantile(e, 0.9):.3f}")

    if args.tasks:
        from scenarios.episode import demonstrations, split

        rows = {k: [] for k in ("mean", "promp K=1", "dmp-ip")}
        names = ("cuppile", "tower", "drink", "signature")
        for task in names:
            ds = demonstrations(task, 1, 0)
            for name in rows:
                errs = []
                for k in range(len(ds)):
                    train, test = split(ds, k + 1, "test2")
                    errs.append(rmse(METHODS[name]().fit(train).predict(test.human).robot, test.robot))
                rows[name].append(float(np.mean(errs)))
        print("\ntask demonstrations, position 1, Test 2: mean RMSE [m]")
        print(f"  {'method':<10}" + "".join(f"{n:>11}" for n in names))
        for name, vals in rows.items():
            print(f"  {name:<10}" + "".join(f"{v:11.4f}" for v in vals))


if __name__ == "__main__":
    main()
