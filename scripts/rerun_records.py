"""Run a sample of stored episode records again under the current code and compare them.

    python scripts/rerun_records.py docs/results/unseen_seeds_2324/results.jsonl,docs/results/test3/results.jsonl \
        --per 10 [--methods tp-em,tp-auto]

Every sampled record (generator records only: no ``data`` file, no ``vary``) is run again with
its own task, position, demonstration, method, protocol, seed, setups, observed fraction and
re-planning rate (``scenarios.protocol.run_episode``). Printed per record: success and the
physics steps before and after, whether the physical outcome is the same (success and every
predicate), the change of the task-point error [m] and the tracking RMSE [m] before and after.
Exits 1 when any physical outcome differs.

What to expect after a change of the numerics only (rounding-level differences in the
predictions): the same outcomes and physics steps, task-point errors equal to ~1e-16 m, and
tracking RMSEs that differ from the 3rd or 4th significant digit on, because the contact
simulation carries a 1e-16 m change of the plan into the arm's path.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from scenarios.episode import run_episode


def sample(path: str, per: int, rng: np.random.Generator, methods: list[str] | None = None) -> list[dict]:
    """Up to ``per`` generator records of a results file (of ``methods`` only, if given), drawn without
    replacement."""
    with open(path, encoding="utf-8") as fh:
        recs = [json.loads(line) for line in fh if line.strip()]
    recs = [r for r in recs if r.get("data") is None and r.get("vary") is None
            and (methods is None or r["method"] in methods)]
    return [recs[i] for i in rng.choice(len(recs), min(per, len(recs)), replace=False)]


def rerun(r: dict) -> tuple[bool, str]:
    """Whether the record's physical outcome is reproduced, and a one-line summary."""
    e = run_episode(r["task"], r["position"], r["demo"], r["method"], r["protocol"], r["seed"],
                    setups=r.get("setups"), observe=r.get("observe"), replan_hz=r.get("replan_hz"))
    same = e.success == r["success"] and e.predicates == r["predicates"]
    old, new = r.get("task_error_m"), e.task_error_m
    d_err = "n/a" if old is None or new is None else f"{abs(new - old):.1e}"
    line = (f"{r['task']:9s} {r['method']:10s} {r['protocol']} seed {r['seed']} p{r['position']} d{r['demo']} "
            f"observe={r.get('observe')}: success {r['success']} -> {e.success}, steps {r['physics_steps']} -> "
            f"{e.physics_steps}, same outcome {same}, |d task error| {d_err} m, tracking RMSE "
            f"{r.get('tracking_rmse_m')} -> {e.tracking_rmse_m}")
    return same, line


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", help="results.jsonl files, comma-separated")
    ap.add_argument("--per", type=int, default=10, help="records sampled per file")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sampling")
    ap.add_argument("--methods", default=None, help="sample only these methods' records, comma-separated")
    args = ap.parse_args()
    methods = None if args.methods is None else args.methods.split(",")
    rng = np.random.default_rng(args.seed)
    same = total = 0
    for path in args.files.split(","):
        for r in sample(path, args.per, rng, methods):
            ok, line = rerun(r)
            same += ok
            total += 1
            print(line, flush=True)
    print(f"same physical outcome in {same}/{total}")
    return 0 if same == total else 1


if __name__ == "__main__":
    sys.exit(main())
