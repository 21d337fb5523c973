"""Held-out accuracy of prediction from a partial human movement, per method, task and observed fraction.

    python studies/partial_accuracy/partial_accuracy.py [--tasks cuppile,drink] [--methods tp-planar,tp-em,promp]
                                       [--observe 0.5,0.7,0.9,1.0] [--seeds 3] [--positions 1-5]

No physics: for every Test 2 episode (each demonstration held out of its
position's set) the method is fitted on the others and given the held-out
human movement up to the observed fraction, sampled at
``scenarios.methods.PARTIAL_RATE_HZ`` as in an online episode
(:func:`scenarios.episode.online.human_prefix`); at 1.0 the whole movement on its T
steps (today's protocol). Prints the median and 90th percentile of the
task-point error [mm] and the median |phase error| (the method's phase
estimate against the true fraction), over all episodes.
"""

from __future__ import annotations

import argparse

import numpy as np

from scenarios import episode as P
from scenarios.episode.online import human_prefix
from scenarios.methods import PARTIAL_RATE_HZ, make_method
from scenarios.tasks import get_task
from tpinfer import metrics


def parse_list(text: str, kind=str) -> list:
    out = []
    for part in text.split(","):
        if "-" in part and kind is int:
            lo, hi = part.split("-")
            out += list(range(int(lo), int(hi) + 1))
        else:
            out.append(kind(part))
    return out


def episode_errors(task_name: str, method: str, observe: float, seed: int, positions: list[int]
                   ) -> tuple[list[float], list[float]]:
    task = get_task(task_name)
    errs, phase_errs = [], []
    for pos in positions:
        for demo in sorted(P.numbered_demos(task, pos, seed)):
            train, test = P.episode_split(task, pos, demo, "test2", seed)
            bound = make_method(method, task, seed).fit(train)
            known = P.known_frames(task, test)
            if observe >= 1.0:
                pred = bound.predict(test, known)
            else:
                prefix = human_prefix(test, observe * float(test.duration), PARTIAL_RATE_HZ)
                pred = bound.predict_partial(test, prefix, known, observe=observe)
                ph = (pred.info or {}).get("phase")
                if ph is not None:
                    phase_errs.append(abs(float(ph) - observe))
            idx = task.task_point(test)
            errs.append(float(metrics.task_point_error(pred.robot, test.robot, int(idx))))
    return errs, phase_errs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", default="cuppile,drink")
    ap.add_argument("--methods", default="tp-planar,tp-em,promp")
    ap.add_argument("--observe", default="0.5,0.7,0.9,1.0")
    ap.add_argument("--seeds", default="3")
    ap.add_argument("--positions", default="1-5")
    args = ap.parse_args()
    seeds, positions = parse_list(args.seeds, int), parse_list(args.positions, int)
    print(f"{'task':<10}{'method':<12}{'observe':>8}{'median mm':>11}{'p90 mm':>9}{'|phase err|':>13}{'n':>5}")
    for task in parse_list(args.tasks):
        for method in parse_list(args.methods):
            for obs in parse_list(args.observe, float):
                errs, ph = [], []
                for seed in seeds:
                    e, p = episode_errors(task, method, obs, seed, positions)
                    errs += e
                    ph += p
                e = 1e3 * np.array(errs)
                phs = f"{np.median(ph):13.3f}" if ph else f"{'-':>13}"
                print(f"{task:<10}{method:<12}{obs:8.2f}{np.median(e):11.1f}{np.percentile(e, 90):9.1f}{phs}"
                      f"{len(e):5d}", flush=True)


if __name__ == "__main__":
    main()
