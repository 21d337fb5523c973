"""Cup-pile success against placement offset, measured in the testbed's scene.

The Jaco picks its cup (real finger contacts) and releases it on the human's
cup, its centre commanded at a horizontal offset of 0, 1, 2, 2.5, 3 and 4 cm
from the support's centre, in a random direction, with 2 mm of jitter (seeded).
The plan uses the declared ``compensate_in_hand`` option so that the offset at
release is the commanded one rather than the commanded one plus the cup's
shift in the hand; the table also prints the offset actually measured at
release. Success: the cup rests on the support (sim.predicates.resting_on:
touching, centre within the support's radius, upright, off the table) and is
static after 2 s of settling.

    python studies/cuppile_offset/cuppile_offset_table.py [--trials 10] [--seed 0] [--no-compensate]

The prototype's table (DESIGN.md): 0-2 cm 10/10, 2.5 cm 8/10, 3 cm 4/10, 4 cm 0/10.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

from sim import predicates as P
from sim import scene as S
from sim.episode import Episode
from sim.robot import pick_place_plan
from sim.types import ObjectSpec, SceneSpec

BASE = (0.0, -0.30, 0.75)
YAW = math.pi / 2
SUPPORT = np.array([-0.10, 0.05, 0.75])
ROBOT_CUP = np.array([0.15, 0.0, 0.75])
CENTRE = np.array([0.0, 0.0, 0.045])
OFFSETS_CM = (0.0, 1.0, 2.0, 2.5, 3.0, 4.0)
JITTER = 0.002  # [m], per axis


def trial(offset: float, rng: np.random.Generator, compensate: bool) -> tuple[bool, float, str | None]:
    """One placement at ``offset`` [m]: (success, offset measured at release [m], failure)."""
    angle = rng.uniform(0.0, 2.0 * math.pi)
    target_xy = SUPPORT[:2] + offset * np.array([math.cos(angle), math.sin(angle)]) + rng.normal(0.0, JITTER, 2)
    scene = SceneSpec(
        BASE,
        YAW,
        objects=(ObjectSpec("cup_h", "cup", tuple(SUPPORT)), ObjectSpec("cup_r", "cup", tuple(ROBOT_CUP))),
    )
    ep = Episode(scene)
    start = ep.site_pos(S.GRASP_SITE) - [0.0, 0.0, 0.02]
    place = np.array([*target_xy, ep.site_pos("cup_h/rim")[2] + 0.045])  # released touching the rim
    plan = replace(pick_place_plan(start, ROBOT_CUP + CENTRE, place), compensate_in_hand=compensate)
    i_open = int(np.argmax((plan.gripper[1:] < 0.5) & (plan.gripper[:-1] >= 0.5))) + 1
    t_open = float(plan.times[i_open])
    at_release: list[float] = []

    def watch(e: Episode) -> None:
        if not at_release and e.time >= t_open:
            at_release.append(float(np.linalg.norm(e.site_pos("cup_r/center")[:2] - SUPPORT[:2])))

    ep.add_observer(watch, 100.0)
    ep.execute(plan)
    ep.settle(2.0)
    ok = ep.failure is None and P.resting_on(ep, "cup_r", "cup_h") and P.static(ep, "cup_r")
    return ok, (at_release[0] if at_release else float("nan")), ep.failure


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-compensate", action="store_true", help="place without the in-hand correction")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(
        f"cup pile: solid cup r 3 cm, h 9 cm, 100 g on another; {args.trials} trials per offset, seed {args.seed}, "
        f"compensate_in_hand={not args.no_compensate}"
    )
    print("| offset (cm) | success | offset at release, mean (cm) |")
    print("|---|---|---|")
    for off_cm in OFFSETS_CM:
        results = [trial(off_cm / 100.0, rng, not args.no_compensate) for _ in range(args.trials)]
        n_ok = sum(r[0] for r in results)
        rel = np.nanmean([r[1] for r in results]) * 100.0
        fails = {r[2] for r in results if r[2]}
        extra = f" (failures: {', '.join(sorted(fails))})" if fails else ""
        print(f"| {off_cm:g} | {n_ok}/{args.trials} | {rel:.2f} |{extra}")


if __name__ == "__main__":
    main()
