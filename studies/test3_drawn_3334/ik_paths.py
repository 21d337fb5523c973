"""Where the recommended method's plan loses the arm on drawn layouts: its speed and its nearness to the base.

    python studies/test3_drawn_3334/ik_paths.py [--layouts cuppile:33:1,cuppile:33:2,drink:34:5,tower:33:1]
        [--method tp-auto-rec]

For every Test 3 episode of the named drawn layouts (``TASK:SEED:POSITION``, from ``layouts/``), fits
the method on the other layouts and predicts as the episode did
(:func:`scenarios.episode.fit_and_predict`, no physics), times it as this study's plans were timed
(:func:`scenarios.episode.plan.plan_duration`, without the per-step speed limit that this study led
to, :func:`scenarios.episode.plan.speed_limited`) and prints, beside the stored record's outcome:
the plan's peak speed [m/s] with its step, the training demonstrations' peak robot speed at their
own timing [m/s], and the predicted path's least horizontal distance from the robot base's axis [m]
(the IK's arm folds near it). A plan faster than anything training showed, or one that passes
near the base, is what the arm's IK cannot follow.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scenarios.episode import fit_and_predict
from scenarios.episode.plan import plan_duration
from scenarios.episode.spec import resolve_task
from scenarios.layout.instance import robot_duration
from scenarios.report.records import load_records

HERE = Path(__file__).resolve().parent


def stored_outcomes(method: str) -> dict[tuple, dict]:
    """The study's records of ``method`` by (task, seed, position, demo)."""
    return {(r["task"], r["seed"], r["position"], r["demo"]): r for r in load_records(HERE) if r["method"] == method}


def peak_speed(points: np.ndarray, duration: float) -> tuple[float, int]:
    """(the largest speed [m/s] of a (T, 3) path played uniformly over ``duration`` [s], its step)."""
    v = np.linalg.norm(np.diff(points, axis=0), axis=1) * (len(points) - 1) / duration
    i = int(np.argmax(v))
    return float(v[i]), i


def episode_figures(task, position: int, demo: int, method: str, seed: int) -> dict[str, float]:
    """The plan's peak speed and step, the training's peak speed and the least distance from the base axis."""
    o = fit_and_predict(task, position, demo, method, "test3", seed)
    if o.failure is not None:
        raise SystemExit(f"{task.name} position {position} demo {demo}: {o.failure}")
    robot = np.asarray(o.prediction.robot)
    duration, _ = plan_duration(o.prediction, o.train)
    v, step = peak_speed(robot, duration)
    train_v = max(peak_speed(np.asarray(d.robot), robot_duration(d))[0] for d in o.train)
    base = np.asarray(task.scene(o.test).robot_base, dtype=float)
    radius = float(np.linalg.norm(robot[:, :2] - base[None, :2], axis=1).min())
    return {"speed": v, "step": step, "train_speed": train_v, "radius": radius}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", default="cuppile:33:1,cuppile:33:2,drink:34:5,tower:33:1")
    ap.add_argument("--method", default="tp-auto-rec")
    args = ap.parse_args()
    stored = stored_outcomes(args.method)
    print("task     seed layout demo  peak [m/s] at step  training peak [m/s]  base distance [m]  stored outcome")
    for item in args.layouts.split(","):
        name, seed, position = item.split(":")
        seed, position = int(seed), int(position)
        task = resolve_task(name, str(HERE / "layouts" / f"{name}_seed{seed}_draw5.json"))
        for demo in range(1, 10):
            f = episode_figures(task, position, demo, args.method, seed)
            r = stored.get((name, seed, position, demo))
            outcome = "-" if r is None else ("success" if r["success"] else (r["failure"] or "predicate false")[:40])
            print(f"{name:8s} {seed:4d} {position:6d} {demo:4d}  {f['speed']:10.2f} {f['step']:7d}  "
                  f"{f['train_speed']:19.2f}  {f['radius']:17.2f}  {outcome}")


if __name__ == "__main__":
    main()
