"""Why the recommended method's cup slips after a correct grasp on two drawn layouts: the carry's dip, measured.

    python studies/test3_drawn_3132/carry_dip.py [--tasks cuppile,tower] [--seeds 31,32] [--method tp-auto-rec]

For every Test 3 episode of the study's drawn layouts (``layouts/``), fits the method on the other
layouts and predicts as the episode did (:func:`scenarios.episode.fit_and_predict`, no physics), then
prints, beside the stored record's outcome: the predicted pinch point at the gripper's close relative
to the robot's cup (the grasp, [mm]) and the *dip*, how far the predicted path goes below the close's
height within the 40 steps after it ([mm]; 0 where it does not go down). A dip of several centimetres
pushes the closed hand, and the cup in it, into the table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scenarios.episode import fit_and_predict
from scenarios.episode.spec import resolve_task
from scenarios.report.records import load_records

HERE = Path(__file__).resolve().parent
#: Steps after the close over which the dip is measured.
WINDOW = 40


def stored_outcomes(method: str) -> dict[tuple, dict]:
    """The study's records of ``method`` by (task, seed, position, demo)."""
    return {(r["task"], r["seed"], r["position"], r["demo"]): r for r in load_records(HERE) if r["method"] == method}


def grasp_and_dip(task, position: int, demo: int, method: str, seed: int) -> tuple[np.ndarray, float]:
    """(pinch point at the close minus the robot cup's origin [mm], the dip after the close [mm])."""
    o = fit_and_predict(task, position, demo, method, "test3", seed)
    if o.failure is not None:
        raise SystemExit(f"{task.name} position {position} demo {demo}: {o.failure}")
    robot = np.asarray(o.prediction.robot)
    closed = np.asarray(o.prediction.gripper) > 0.5
    i = int(np.argmax(closed))
    cup = o.test.frames["robot_cup"].b
    dip = float(robot[i, 2] - robot[i:i + WINDOW, 2].min())
    return (robot[i] - cup) * 1000.0, dip * 1000.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="cuppile,tower")
    ap.add_argument("--seeds", default="31,32")
    ap.add_argument("--method", default="tp-auto-rec")
    args = ap.parse_args()
    stored = stored_outcomes(args.method)
    print("task     seed layout demo  grasp - cup [mm]          dip [mm]  stored outcome")
    for name in args.tasks.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            task = resolve_task(name, str(HERE / "layouts" / f"{name}_seed{seed}_draw5.json"))
            for position in range(1, 6):
                for demo in range(1, 10):
                    grasp, dip = grasp_and_dip(task, position, demo, args.method, seed)
                    r = stored.get((name, seed, position, demo))
                    outcome = "-" if r is None else ("success" if r["success"] else
                                                    (r["failure"] or "predicate false")[:40])
                    print(f"{name:8s} {seed:4d} {position:6d} {demo:4d}  {np.array2string(grasp, precision=1):24s}"
                          f"  {dip:8.1f}  {outcome}")


if __name__ == "__main__":
    main()
