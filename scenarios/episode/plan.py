"""The timing of the robot's plan: the method's own, else from the training demonstrations, never the test's.

Nothing of the test demonstration but the human's movement and the known
frames reaches the plan (DESIGN.md, "What a verdict must satisfy"). The
predicted movement is on normalised time; its real duration [s] is

1. ``"method"``: the method's own, ``prediction.info["robot_duration_s"]`` (a method that
   models the robot's timing; the oracle, a ceiling, returns the demonstration's own);
2. else the training demonstrations' mean robot duration (``"mean"``), or longer where the
   predicted path is longer than theirs at their pace (``"pace"``):
   ``max(mean(d_i), L * median(d_i / L_i))`` with ``d_i`` a training demonstration's robot
   duration, ``L_i`` its robot path length and ``L`` the prediction's. The robot never moves
   faster than the demonstrations did: a plan timed on the mean alone, on a drawn layout whose
   robot path is longer than the training ones' (cuppile, seed 101, layout 2: 11 s for a
   12.4 s movement), outran the arm's joint velocity limit (IK error 11.8 cm).

A rule from the path length alone (``d = a + b L`` fitted on the training demonstrations) was
measured against the mean on tp-planar's predictions (seed 1, positions 1, 3, 5, demonstrations
2 and 6): closer under Test 2 (median error 2.1-4.0 % against 2.7-5.0 %) but up to 57 % off where
the prediction is poor (Test 3), shortening plans too. The record carries the plan's duration
(``robot_duration_s``), its source (``robot_duration_source``) and, for comparison only, the
demonstration's (``demo_robot_duration_s``).

The pace holds over the whole path, not over each part of it: where the product of Gaussians hands
over between frames within a few steps, a prediction jumps, and on drawn layouts such plans moved
at 0.66-1.23 m/s where no training demonstration moved faster than 0.38 m/s, and the arm's IK lost
them (``studies/test3_drawn_3334/ik_paths.py``). So the plan's steps are timed last by
:func:`speed_limited`: a step faster than the fastest training demonstration's peak speed
(:func:`training_peak_speed`, each at its own duration) is stretched to it; the others keep their
time. The record's ``robot_duration_s`` is the plan's duration after it, and ``plan_slowed_s``
what it added.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from scenarios.layout.instance import robot_duration
from sim.types import RobotPlan
from tpinfer import Demonstration, Prediction

#: The sources of a plan's duration.
DURATION_SOURCES: tuple[str, ...] = ("method", "mean", "pace")


def path_length(points: np.ndarray) -> float:
    """Length of a polyline (T, D), in [m]."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(points, dtype=np.float64), axis=0), axis=1)))


def plan_duration(prediction: Prediction, train: Sequence[Demonstration], *, pace: bool = True) -> tuple[float, str]:
    """The plan's duration in [s] and its source (module docstring): from the prediction and the training set.

    ``pace=False``: the training mean even where the prediction's path is longer (an online plan
    whose points later predictions replace: the first prediction's path length says nothing of
    theirs; the blended plan's steps are held to the training's peak speed instead).
    """
    own = (prediction.info or {}).get("robot_duration_s")
    if own is not None:
        try:
            value = float(own)
        except (TypeError, ValueError):
            value = math.nan
        if math.isfinite(value) and value > 0:
            return value, "method"
    durations = np.array([robot_duration(d) for d in train], dtype=np.float64)
    lengths = np.array([path_length(d.robot) for d in train], dtype=np.float64)
    mean = float(np.mean(durations))
    ok = lengths > 0
    if pace and ok.any():
        paced = path_length(prediction.robot) * float(np.median(durations[ok] / lengths[ok]))
        if paced > mean:
            return paced, "pace"
    return mean, "mean"


def peak_speed(points: np.ndarray, duration: float) -> float:
    """The largest speed of a (T, D) path played at uniform steps over ``duration`` [s], in [m/s]."""
    steps = np.linalg.norm(np.diff(np.asarray(points, dtype=np.float64), axis=0), axis=1)
    return float(steps.max() * len(steps) / duration) if steps.size else 0.0


def training_peak_speed(train: Sequence[Demonstration]) -> float | None:
    """The fastest any training demonstration's robot moved, each at its own duration, in [m/s] (None: none moved)."""
    speeds = [peak_speed(d.robot, robot_duration(d)) for d in train]
    top = max(speeds, default=0.0)
    return top if top > 0 else None


def speed_limited(plan: RobotPlan, v_max: float | None) -> tuple[RobotPlan, float]:
    """The plan with every step faster than ``v_max`` [m/s] stretched to it, and the seconds that added.

    Only the times change, never the points or the gripper schedule (module docstring). ``v_max``
    None: the plan unchanged.
    """
    if v_max is None:
        return plan, 0.0
    times = np.asarray(plan.times, dtype=np.float64)
    dt = np.diff(times)
    need = np.linalg.norm(np.diff(np.asarray(plan.points, dtype=np.float64), axis=0), axis=1) / float(v_max)
    if not (need > dt * (1.0 + 1e-9)).any():  # (at the limit to rounding: unchanged)
        return plan, 0.0
    stretched = np.concatenate([times[:1], times[0] + np.cumsum(np.maximum(dt, need))])
    return replace(plan, times=stretched), float(stretched[-1] - times[-1])


__all__ = ["DURATION_SOURCES", "path_length", "peak_speed", "plan_duration", "speed_limited", "training_peak_speed"]
