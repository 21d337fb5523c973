"""The thesis' metrics of one episode and what a method's prediction says of its frames.

``task_error_m`` (the error at the task point), ``rmse_m`` (trajectory RMSE),
``jerk`` (RMS jerk over the robot's real duration), the inferred frames'
errors against the test demonstration's true frames, and the frame pairs a
TP method reports as standing as no training demonstration had them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from scenarios.layout.instance import robot_duration
from scenarios.tasks.base import Task
from tpinfer import Demonstration, Frame, Prediction, metrics


def frame_errors(predicted: dict[str, Frame], test: Demonstration, known: dict[str, Frame]
                 ) -> dict[str, dict[str, float]]:
    """``{frame: {"position_m", "yaw_deg"}}`` of every frame a method inferred (not given), against the truth.

    ``position_m``: distance between the origins, in [m]; ``yaw_deg``: the
    difference of the rotations about z, wrapped to [-180, 180], in [deg].
    """
    out = {}
    for name, fr in (predicted or {}).items():
        true = test.frames.get(name)
        if name in known or true is None or not isinstance(fr, Frame) or fr.dim != true.dim:
            continue
        dyaw = math.degrees(fr.yaw() - true.yaw())
        out[str(name)] = {"position_m": float(np.linalg.norm(fr.b - true.b)),
                          "yaw_deg": float((dyaw + 180.0) % 360.0 - 180.0)}
    return out


def unseen_relations(prediction: Prediction) -> list[list[str]] | None:
    """The frame pairs a prediction reports as sitting as no training demonstration showed
    (``info["frame_relations"]`` of a TP method); None for a method that reports none."""
    rels = (prediction.info or {}).get("frame_relations")
    if not isinstance(rels, list):
        return None
    return [[str(n) for n in r["frames"]] for r in rels if isinstance(r, dict) and r.get("unseen")]


def scores(task: Task, test: Demonstration, robot: np.ndarray, duration: float | None = None
           ) -> dict[str, float | None]:
    """The thesis' metrics of a robot trajectory against the test demonstration's.

    ``task_error_m``: distance at the task point, in [m]; ``rmse_m``:
    trajectory RMSE, in [m]; ``jerk``: the RMS jerk of :func:`tpinfer.metrics.jerk`
    over ``duration`` [s], the plan's (None: the demonstration's, for its own movement), in [m/s^3].
    """
    idx = task.task_point(test)
    out: dict[str, float | None] = {
        "task_error_m": None if idx is None else float(metrics.task_point_error(robot, test.robot, int(idx))),
        "rmse_m": float(metrics.rmse(robot, test.robot)),
        "jerk": float(metrics.jerk(robot, robot_duration(test) if duration is None else duration)[1]),
    }
    return {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}


def prediction_fields(task: Task, test: Demonstration, pred: Prediction, known: dict[str, Frame],
                      duration: float) -> dict[str, Any]:
    """The record fields of a prediction before physics: the metrics (the jerk over the plan's ``duration``
    [s]), the frame errors, the unseen pairs."""
    return {"frame_errors": frame_errors(pred.frames, test, known), "unseen_frame_relations": unseen_relations(pred),
            **scores(task, test, pred.robot, duration)}


def jerk_profile(robot: np.ndarray, demo: Demonstration) -> np.ndarray:
    """The (T - 3,) jerk magnitude profile in [m/s^3] of a robot trajectory played over ``demo``'s
    robot duration (Fig 6.6)."""
    return np.asarray(metrics.jerk(robot, robot_duration(demo))[0], dtype=np.float64)


def tracking_rmse(plan_times: np.ndarray, plan_points: np.ndarray, ep: Any) -> float | None:
    """RMSE in [m] between the executed tracked point and the plan, at the executed times."""
    ee = np.asarray(getattr(ep, "ee_trajectory", np.zeros((0, 3))), dtype=np.float64)
    times = np.asarray(getattr(ep, "ee_times", np.zeros(0)), dtype=np.float64)
    if ee.ndim != 2 or ee.shape[0] < 2 or times.shape != (ee.shape[0],):
        return None
    ref = np.stack([np.interp(times, plan_times, plan_points[:, d]) for d in range(plan_points.shape[1])], axis=1)
    val = float(np.sqrt(np.mean(np.sum((ee - ref) ** 2, axis=1))))
    return val if math.isfinite(val) else None


__all__ = ["frame_errors", "jerk_profile", "prediction_fields", "scores", "tracking_rmse", "unseen_relations"]
