"""Why Test 3 misses the robot's cup at a setup whose cup spot training never showed: the product's split, measured.

    python studies/test3_default/grasp_split.py [--task cuppile] [--position 1] [--seed 0] [--method tp-em]

Fits the method as registered on the other positions (``test3``), then, at the grasp step of the
robot model (the training demonstrations' mean ``robot_grasp`` event), prints for every robot-model
frame the in-plane standard deviations of its Gaussian along their principal axes (in the robot
frame's coordinates, [mm]); the held-out setup's cup spot relative to the training mean, along
the robot frame's axes; and, over the held-out position's demonstrations, the predicted grasp's
distance from the true one and the half of the cross-axis offset (what a product of two equally
sure Gaussians, one at each frame's answer, gives). Without physics.
"""

from __future__ import annotations

import argparse

import numpy as np

from scenarios import episode as P
from scenarios.methods import make_method
from scenarios.tasks import get_task


def grasp_step(demos) -> int:
    """The mean ``robot_grasp`` step of ``demos`` (their instance events, a fraction of the movement)."""
    return int(round(np.mean([d.meta["instance"].events["robot_grasp"] for d in demos]) * (demos[0].steps - 1)))


def spot(d) -> np.ndarray:
    """The robot cup's spot in ``d``'s robot frame, in [m]."""
    return d.frames["robot"].apply_inverse(d.frames["robot_cup"].b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="cuppile")
    ap.add_argument("--position", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--method", default="tp-em")
    args = ap.parse_args()
    task = get_task(args.task)
    numbers = sorted(P.numbered_demos(task, args.position, args.seed))
    train, _ = P.episode_split(task, args.position, numbers[0], "test3", args.seed)
    bound = make_method(args.method, task, args.seed).fit(train)
    rm = bound.model.robot_model_
    g = grasp_step(train)
    print(f"{args.task}, Test 3, position {args.position}, seed {args.seed}, {args.method}: the robot model at "
          f"step {g} (lambda {getattr(bound.model, 'reg_', '?')})")
    axes = None
    for f, name in enumerate(rm.frame_names_):
        w, V = np.linalg.eigh(np.linalg.inv(rm.precisions_[f, g])[:2, :2])
        print(f"  {name:10s} in-plane sd {np.round(1e3 * np.sqrt(w), 2)} mm along {np.round(V.T, 2).tolist()}")
        axes = V if name == "robot" else axes
    mean = np.mean([spot(d) for d in train], axis=0)
    errs, halves = [], []
    for k in numbers:
        _, test = P.episode_split(task, args.position, k, "test3", args.seed)
        pred = bound.predict(test, P.known_frames(task, test))
        gi = grasp_step([test])
        errs.append(float(np.linalg.norm(pred.robot[gi, :2] - test.robot[gi, :2])))
        if axes is not None:
            halves.append(0.5 * abs(float(axes[:, 0] @ (spot(test) - mean)[:2])))
    if axes is not None:
        off = axes.T @ (spot(test) - mean)[:2]
        print(f"  the held-out cup spot from the training mean, along those robot-frame axes: {np.round(off, 3)} m")
    print(f"  grasp error in the plane, median over {len(errs)}: {1e3 * np.median(errs):.1f} mm "
          f"(half the offset across the robot frame's tight axis: {1e3 * np.median(halves):.1f} mm)")


if __name__ == "__main__":
    main()
