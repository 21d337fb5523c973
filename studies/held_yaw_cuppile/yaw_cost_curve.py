"""How much a human movement says about a task frame's yaw: tp-ml's cost curve for one Test 2 episode.

    python studies/held_yaw_cuppile/yaw_cost_curve.py [--task cuppile] [--seed 2] [--position 2] [--demo 2] \
        [--frame object]

No physics: ``tp-ml`` is fitted on the episode's training demonstrations and the
held-out human movement is aligned as its prediction aligns it; then the
likelihood's cost (:func:`tpinfer.tp_partial.yaw_cost_curve`, the other frames at
their true values) is printed every 15° of the frame's yaw around the true one,
without and with the training frames' angle prior. On a round cup (Cuppile's
object frame) the movement does not show the yaw, yet the data term can be
hundreds above its minimum at the true yaw: the steps are scored as independent.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from scenarios import episode as P
from scenarios.methods import make_method
from scenarios.tasks import get_task
from tpinfer.tp_partial import yaw_cost_curve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="cuppile")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--position", type=int, default=2)
    ap.add_argument("--demo", type=int, default=2)
    ap.add_argument("--frame", default="object")
    args = ap.parse_args()
    task = get_task(args.task)
    train, test = P.episode_split(task, args.position, args.demo, "test2", args.seed)
    model = make_method("tp-ml", task, args.seed).fit(train).model
    known = P.known_frames(task, test)
    target, _ = model.match_targets(test.human, dict(known), None)
    hm = model.human_model_
    frames = {n: test.frames[n] for n in hm.frame_names_}
    true = test.frames[args.frame]
    yaw0 = math.atan2(true.A[1, 0], true.A[0, 0])
    offsets = np.arange(-180, 180, 15)
    thetas = yaw0 + np.radians(offsets)
    prior = model.frame_priors_[args.frame]
    rows = [("data", yaw_cost_curve(hm.frame_names_, hm.means_, hm.precisions_, target, frames, args.frame, thetas,
                                    model.axis_)[0]),
            ("+prior", yaw_cost_curve(hm.frame_names_, hm.means_, hm.precisions_, target, frames, args.frame, thetas,
                                      model.axis_, prior)[0])]
    print(f"{args.task} seed {args.seed} position {args.position} demo {args.demo}, frame {args.frame!r}: "
          f"cost above its minimum against the yaw offset from the true one [deg]")
    print(f"{'offset':>8}" + "".join(f"{d:>7d}" for d in offsets))
    for label, c in rows:
        print(f"{label:>8}" + "".join(f"{v - c.min():>7.0f}" for v in c))


if __name__ == "__main__":
    main()
