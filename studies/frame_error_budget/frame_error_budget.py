"""Where a TP method's task-point error comes from: the retrieval itself, or the inferred frame's origin or yaw.

    python studies/frame_error_budget/frame_error_budget.py [--task tower] [--method tp-ml] [--frame object] \
        [--seeds 0,1]

No physics: for every Test 2 episode (each demonstration held out of its position's set)
the method is fitted on the others and predicts the held-out robot movement from its
human movement, then again with parts of the inferred frame replaced by the held-out
demonstration's true one: every frame true (the retrieval's own error, the ceiling),
the true origin with the inferred yaw, the true yaw with the inferred origin, and the
inferred frame with only its height made true. Prints the median and 90th percentile
of each task-point error [mm] and of the frame's own errors (origin in the plane and in
height [mm], |yaw| [deg]). The method must have yaw-only frames about z (the TP methods
as registered).
"""

from __future__ import annotations

import argparse

import numpy as np

from scenarios import episode as P
from scenarios.methods import make_method
from scenarios.tasks import get_task
from tpinfer import Frame, metrics
from tpinfer.held_yaw import yaw_of


def episode_budget(task, method: str, frame: str, seed: int, position: int, demo: int) -> dict[str, float]:
    """The task-point errors [mm] of one episode with the frame inferred, partly true and all true."""
    train, test = P.episode_split(task, position, demo, "test2", seed)
    bound = make_method(method, task, seed).fit(train)
    known = P.known_frames(task, test)
    idx = int(task.task_point(test))
    pred = bound.predict(test, known)
    got, true = pred.frames[frame], test.frames[frame]

    def err(frames: dict) -> float:
        p = bound.predict(test, frames)
        return 1e3 * float(metrics.task_point_error(p.robot, test.robot, idx))

    every = {n: test.frames[n] for n in pred.frames}
    dyaw = (np.degrees(yaw_of(got.A, 2) - yaw_of(true.A, 2)) + 180.0) % 360.0 - 180.0
    return {
        "error": 1e3 * float(metrics.task_point_error(pred.robot, test.robot, idx)),
        "every frame true (ceiling)": err(every),
        "true origin, inferred yaw": err({**known, frame: Frame(got.A, true.b)}),
        "true yaw, inferred origin": err({**known, frame: Frame(true.A, got.b)}),
        "inferred, true height": err({**known, frame: Frame(got.A, np.array([*got.b[:2], true.b[2]]))}),
        "origin error in the plane": 1e3 * float(np.linalg.norm((got.b - true.b)[:2])),
        "origin error in height": 1e3 * abs(float(got.b[2] - true.b[2])),
        "|yaw error| [deg]": abs(float(dyaw)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="tower")
    ap.add_argument("--method", default="tp-ml")
    ap.add_argument("--frame", default="object", help="the inferred frame to take apart")
    ap.add_argument("--seeds", default="0,1")
    args = ap.parse_args()
    task = get_task(args.task)
    rows = [episode_budget(task, args.method, args.frame, int(seed), pos, demo)
            for seed in args.seeds.split(",")
            for pos in range(1, task.n_positions + 1)
            for demo in sorted(P.numbered_demos(task, pos, int(seed)))]
    print(f"{args.task}, {args.method}, frame {args.frame!r}, seeds {args.seeds}: {len(rows)} episodes "
          "(task-point errors and origin errors in mm)")
    for key in rows[0]:
        v = np.array([r[key] for r in rows])
        print(f"  {key:<28}median {np.median(v):7.2f}   p90 {np.percentile(v, 90):7.2f}")


if __name__ == "__main__":
    main()
