"""Paired task-point errors of two methods on the episodes both ran: who is lower, and the Wilcoxon test.

    python scripts/paired_errors.py docs/results/unseen_seeds_2324/results.jsonl --a tp-auto --b tp-ml,tp-em

For every task, the episodes (protocol, seed, position, demonstration) that both methods ran
with a task-point error are paired; prints the medians [mm], in how many pairs ``a`` is lower,
and the two-sided Wilcoxon signed-rank p-value (scipy). The report's McNemar tests compare
success; this compares the errors behind it.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np
from scipy.stats import wilcoxon


def load(path: str) -> dict[tuple, float]:
    """``{(task, method, protocol, seed, position, demo, observe): task_error_m}`` of the records with an error."""
    out = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            r = json.loads(line)
            if r.get("task_error_m") is not None:
                out[(r["task"], r["method"], r["protocol"], r["seed"], r["position"], r["demo"],
                     r.get("observe", 1.0))] = float(r["task_error_m"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", help="a sweep's results.jsonl")
    ap.add_argument("--a", required=True, help="the method compared")
    ap.add_argument("--b", required=True, help="the methods it is compared with, comma-separated")
    args = ap.parse_args()
    errs = load(args.results)
    for other in args.b.split(","):
        pairs: dict[str, list[tuple[float, float]]] = defaultdict(list)
        for key, e in errs.items():
            if key[1] == args.a and (key[0], other, *key[2:]) in errs:
                pairs[key[0]].append((e, errs[(key[0], other, *key[2:])]))
        for task, pr in sorted(pairs.items()):
            a, b = 1e3 * np.array(pr).T
            p = wilcoxon(a, b).pvalue if np.any(a != b) else 1.0
            print(f"{task:<10} {args.a} {np.median(a):5.2f} mm vs {other} {np.median(b):5.2f} mm: "
                  f"{args.a} lower in {int(np.sum(a < b))}/{len(a)}, Wilcoxon p = {p:.2g}")


if __name__ == "__main__":
    main()
