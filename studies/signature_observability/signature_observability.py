"""Can the Signature paper's pose be seen in the human movement? (DESIGN.md, "What a verdict must satisfy").

    python studies/signature_observability/signature_observability.py [--seeds 0,1,2] [--method tp-planar]

For every seed and each of the nine demonstrations, Test 2 (fit on the other
eight, :func:`scenarios.episode.split`): fit ``--method`` and predict with the
seats as known frames, then compare the inferred object frame with the true
one:

* ``yaw``: the inferred object frame's yaw error, in [deg] (wrapped to [-180, 180]);
* ``pos``: its position error (horizontal distance of the origins), in [mm];
* ``mean yaw``: the baseline, the training demonstrations' circular-mean yaw
  of the object frame relative to the human frame, in [deg];
* ``pen-down``: the predicted robot point at the task point (the pen down at
  the signature's start) against the demonstration's, in [mm].

Prints the median and the max over the nine demonstrations per seed (target:
median yaw error <= 5 deg per seed).
"""

from __future__ import annotations

import argparse

import numpy as np

from scenarios import episode as protocol
from scenarios.methods import make_method
from scenarios.tasks import get_task

TASK = "signature"


def wrap_deg(angle_rad: float) -> float:
    """An angle in [rad] as [deg] wrapped to [-180, 180]."""
    return float(np.degrees(np.arctan2(np.sin(angle_rad), np.cos(angle_rad))))


def mean_relative_yaw(train) -> float:
    """Circular mean over ``train`` of the object yaw relative to the human frame, in [rad]."""
    rel = np.array([d.frames["object"].yaw() - d.frames["human"].yaw() for d in train])
    return float(np.arctan2(np.sin(rel).mean(), np.cos(rel).mean()))


def episode_errors(demos, k: int, method: str = "tp-planar") -> dict[str, float]:
    """Test 2 errors of demonstration ``k`` (1-based): yaw [deg], position [mm], baseline yaw [deg], pen-down [mm]."""
    task = get_task(TASK)
    train, test = protocol.split(demos, k, "test2")
    bound = make_method(method, task=task)
    bound.fit(train)
    pred = bound.predict(test, {"human": test.frames["human"], "robot": test.frames["robot"]})
    inferred, true = pred.frames["object"], test.frames["object"]
    baseline = test.frames["human"].yaw() + mean_relative_yaw(train)
    step = task.task_point(test)
    return {
        "yaw": abs(wrap_deg(inferred.yaw() - true.yaw())),
        "pos": 1e3 * float(np.linalg.norm(inferred.b[:2] - true.b[:2])),
        "mean_yaw": abs(wrap_deg(baseline - true.yaw())),
        "pen_down": 1e3 * float(np.linalg.norm(pred.robot[step] - test.robot[step])),
    }


def seed_errors(seed: int, method: str = "tp-planar") -> dict[str, np.ndarray]:
    """The errors of :func:`episode_errors` for all nine demonstrations of ``seed``, each (9,)."""
    demos = protocol.demonstrations(TASK, 1, seed)
    rows = [episode_errors(demos, k, method) for k in range(1, len(demos) + 1)]
    return {key: np.array([r[key] for r in rows]) for key in rows[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated sweep seeds")
    ap.add_argument("--method", default="tp-planar", help="method whose inferred object frame is measured")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    cols = ("yaw", "mean_yaw", "pos", "pen_down")
    units = {"yaw": "deg", "mean_yaw": "deg", "pos": "mm", "pen_down": "mm"}
    print(f"{TASK}, {args.method}, Test 2, nine demonstrations per seed: median / max")
    print("seed  " + "  ".join(f"{c + ' [' + units[c] + ']':>18}" for c in cols))
    for seed in seeds:
        err = seed_errors(seed, args.method)
        cells = [f"{np.median(err[c]):8.2f} / {err[c].max():7.2f}" for c in cols]
        print(f"{seed:4d}  " + "  ".join(f"{c:>18}" for c in cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
