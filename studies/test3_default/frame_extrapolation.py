"""Which stored episodes ask a TP model to extrapolate, and how they ended: unseen frame relations against success.

    python studies/test3_default/frame_extrapolation.py studies/test3_default/results.jsonl

For every record (generator records), the episode's training demonstrations are built again
(``scenarios.episode.episode_split``, no fit) and every pair of the frames a TP robot model
reads (``robot``, ``robot_cup`` where the task has it, ``object``) is checked with
:class:`tpinfer.frame_relations.FrameRelation`: does the test demonstration's relative pose of
the pair depart from the training ones beyond anything training showed (``unseen``)? The true
test frames are used, so the flag is the episode's, not a method's (a TP prediction's
``info["frame_relations"]`` does the same with its inferred frames). Printed: the report's
table (``scenarios.report.extrapolation``) of success among the flagged and among the other
episodes per task and method, with 95 % Wilson intervals, and which pairs were flagged.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

from scenarios.episode import episode_split, resolve_task
from scenarios.report import extrapolation, extrapolation_lines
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
    pairs: Counter = Counter()
    for r in recs:
        key = (r["task"], r["position"], r["demo"], r["protocol"], r["seed"], r.get("setups"))
        if key not in cache:
            cache[key] = flagged_pairs(*key)
        r["unseen_frame_relations"] = [list(p) for p in cache[key]]  # the episode's, for every method
        pairs.update(cache[key])
    print("\n".join(extrapolation_lines(extrapolation(recs))))
    print("flagged pairs (over records):", dict(pairs))


if __name__ == "__main__":
    main()
