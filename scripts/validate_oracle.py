"""Validity of the testbed: the oracle must succeed, the shifted oracle must fail (DESIGN.md, verdicts).

For every task, position and demonstration this runs two physical episodes in
the demonstration's own scene:

* the *oracle*: the demonstration's own robot movement (target: >= 98 %
  success per task);
* the *shifted oracle*: the same movement moved by 1.5 cup radii (4.5 cm) in a
  random horizontal direction around the task point, blended in and out
  smoothly (``Task.shifted_robot``; target: <= 2 % success per task).

Usage::

    python scripts/validate_oracle.py [--tasks cuppile,tower] [--positions 1,2] [--demos 1-9]
                                      [--seed 0] [--workers 2] [--shift-radii 1.5] [--json out.json]

Prints one line per task (success rates, counts, wall time) and the failures
of the oracle and the successes of the shifted oracle with their reasons.
Demonstrations are those of the evaluation (``scenarios.dataset.generate_task_demos``
with ``--seed``); the shift direction of (task, position, demo) comes from a
generator seeded with (seed, position, demo, task index).
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def _int_list(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def main(argv: list[str] | None = None) -> int:
    from scenarios.sweep import validate as validate
    from scenarios.tasks import task_names

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default=",".join(task_names()))
    ap.add_argument("--positions", type=_int_list, default=None)
    ap.add_argument("--demos", type=_int_list, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", default=None, help="an npz data file (or folder) instead of the generator")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--shift-radii", type=float, default=validate.SHIFT_RADII, help="shift in cup radii (default 1.5)")
    ap.add_argument("--json", default=None, help="write every outcome to this JSON file")
    args = ap.parse_args(argv)

    jobs = validate.jobs_for(args.tasks.split(","), args.seed, args.data, args.positions, args.demos,
                             args.shift_radii)
    t0 = time.perf_counter()
    results = list(validate.run_checks(jobs, workers=args.workers))
    wall = time.perf_counter() - t0
    print("\n".join(validate.summary_lines(results)))
    ok = True
    for name in dict.fromkeys(j.task for j in jobs):
        rs = [r for r in results if r["task"] == name]
        ok &= sum(r["oracle"]["success"] for r in rs) / len(rs) >= 0.98
        ok &= sum(r["shifted"]["success"] for r in rs) / len(rs) <= 0.02
    print(f"{len(jobs)} demonstrations, {2 * len(jobs)} episodes, shift {args.shift_radii} cup radii, "
          f"{args.workers} workers, wall {wall:.1f} s: {'met' if ok else 'NOT met'}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"results": results, "wall_s": wall, "workers": args.workers, "seed": args.seed,
                       "shift_radii": args.shift_radii}, fh, indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
