"""What the command line prints: an episode record, a sweep's summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from scenarios.episode import EpisodeRecord


def _yes(b: Any) -> str:
    return "yes" if b else "no"


def _num(x: Any, unit: str, nd: int = 4) -> str:
    return "n/a" if x is None else f"{x:.{nd}g} {unit}".rstrip()


def print_episode(res: EpisodeRecord, as_json: bool) -> None:
    """Print an episode record: one JSON object, or a few readable lines."""
    if as_json:
        print(json.dumps(res.to_json(), sort_keys=True, allow_nan=False))
        return
    protocol = res.get("protocol")
    proto = f"Test {protocol[-1]}" if protocol in ("test1", "test2", "test3") else (protocol or "-")
    print(f"{res['task']} position {res['position']} demo {res['demo']}, method {res['method']}, "
          f"{proto}, seed {res['seed']}")
    preds = ", ".join(f"{k} {_yes(v)}" for k, v in res.get("predicates", {}).items()) or "none evaluated"
    print(f"success: {_yes(res['success'])}  (predicates: {preds})")
    if res.get("failure"):
        print(f"failure: {res['failure']}")
    print(f"task-point error {_num(res.get('task_error_m'), 'm')}, RMSE {_num(res.get('rmse_m'), 'm')}, "
          f"jerk {_num(res.get('jerk'), 'm/s^3')}")
    unseen = res.get("unseen_frame_relations")
    if unseen:
        pairs = ", ".join("/".join(p) for p in unseen)
        print(f"extrapolation: the robot model's frames {pairs} sit relative to each other as no training "
              "demonstration showed")
    fit, pr = res.get("method_fit_s"), res.get("method_predict_s")
    extra = "" if fit is None else f" (fit {fit:.3g} s, predict {pr:.3g} s)" if pr is not None else \
        f" (fit {fit:.3g} s)"
    print(f"simulated {res.get('sim_time_s', 0.0):.2f} s in {res.get('wall_time_s', 0.0):.2f} s wall{extra}")
    if res.get("video"):
        print(f"video: {res['video']}")


def print_summary(summary: dict[str, Any], n: int, wall: float, out: Path, paths: dict[str, Any],
                  as_json: bool) -> None:
    """Print a sweep's summary: ``summary.json``, or one line a cell with its interval."""
    if as_json:
        print(json.dumps(summary, sort_keys=True))
        return
    print(f"{n} episodes in {wall:.1f} s -> {out}")
    for task, methods in summary["tasks"].items():
        for m, protos in methods.items():
            cells = ", ".join(f"{p} {st['success_rate']:.2f} [{st['success_ci95'][0]:.2f}, "
                              f"{st['success_ci95'][1]:.2f}] ({st['n_success']}/{st['n']})"
                              if st.get("success_ci95") else f"{p} n/a (0/0)" for p, st in protos.items())
            print(f"  {task:<10} {m:<8} success {cells}")
    print(f"report: {paths['report']}")


__all__ = ["print_episode", "print_summary"]
