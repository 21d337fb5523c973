"""Which stored episodes ask a TP model to extrapolate, and how they ended: unseen frame relations against success.

    python scripts/frame_extrapolation.py docs/results/test3/results.jsonl

For every record (generator records), the episode's training demonstrations are built again
(``scenarios.protocol.episode_split``, no fit) and every pair of the frames a TP robot model
reads (``robot``, ``robot_cup`` where the task has it, ``object``) is checked with
:class:`tpinfer.frame_relations.FrameRelation`: does the test demonstration's relative pose of
the pair depart from the training ones beyond anything training showed (``unseen``)? The true
test frames are used, so the flag is the episode's, not a method's (a TP prediction's
``info["frame_relations"]`` does the same with its inferred frames). Printed per task and
method: success among the flagged and among the other episodes, with 95 % Wilson intervals,
and which pairs were flagged.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict

from scenarios.protocol import episode_split, resolve_task
from scenarios.stats import wilson_interval
from tpinfer.frame_relations import frame_relations


def flagged_pairs(task: str, position: int, demo: int, protocol: str, seed: int, setups: str | None) -> tuple:
    """The frame pairs whose relative pose in the test demonstration training never showed."""
    t = resolve_task(task, setups)
    train, test = episode_split(t, position, demo, protocol, seed)
    names = [n for n in ("robot", "robot_cup", "object") if n in test.frames]
    return tuple(d["frames"] for r in frame_relations(names, [d.frames for d in train])
                 for d in [r.departure(test.frames)] if d["unseen"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="a results.jsonl")
    args = ap.parse_args()
    with open(args.results, encoding="utf-8") as fh:
        recs = [json.loads(line) for line in fh if line.strip()]
    recs = [r for r in recs if r.get("data") is None and r.get("vary") is None]
    cache: dict[tuple, tuple] = {}
    table: dict[tuple, list[int]] = defaultdict(lambda: [0, 0, 0, 0])  # flagged: n, ok; others: n, ok
    pairs: Counter = Counter()
    for r in recs:
        key = (r["task"], r["position"], r["demo"], r["protocol"], r["seed"], r.get("setups"))
        if key not in cache:
            cache[key] = flagged_pairs(*key)
        flags = cache[key]
        row = table[(r["task"], r["protocol"], r["method"])]
        i = 0 if flags else 2
        row[i] += 1
        row[i + 1] += bool(r["success"])
        pairs.update(flags)
    print("| task | protocol | method | success, unseen frame relation | success, the others |")
    print("|---|---|---|---|---|")
    for (task, protocol, method), (nf, okf, no, oko) in sorted(table.items()):
        cells = []
        for n, ok in ((nf, okf), (no, oko)):
            if n:
                lo, hi = wilson_interval(ok, n)
                cells.append(f"{ok}/{n} = {ok / n:.2f} [{lo:.2f}, {hi:.2f}]")
            else:
                cells.append("none")
        print(f"| {task} | {protocol} | {method} | {cells[0]} | {cells[1]} |")
    print("flagged pairs (over records):", dict(pairs))


if __name__ == "__main__":
    main()
