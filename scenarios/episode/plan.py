"""The duration of the robot's plan: the method's own, else the training demonstrations' mean.

Nothing of the test demonstration but the human's movement and the known
frames reaches the plan (DESIGN.md, "What a verdict must satisfy"). The
predicted movement is on normalised time; its real duration [s] is

1. ``"method"``: the method's own, ``prediction.info["robot_duration_s"]`` (a method that
   models the robot's timing; the oracle, a ceiling, returns the demonstration's own);
2. ``"mean"``: else the training demonstrations' mean robot duration.

A rule from the predicted path's length (``d = a + b L`` fitted on the training
demonstrations) was measured against the mean on tp-planar's predictions (seed 1,
positions 1, 3, 5, demonstrations 2 and 6): closer under Test 2 (median error
2.1-4.0 % against 2.7-5.0 %) but far off where the prediction is (Test 3: up to 57 %
against at most 8.6 % for the mean), so the mean it is. The record carries the plan's
duration (``robot_duration_s``), its source (``robot_duration_source``) and, for
comparison only, the demonstration's (``demo_robot_duration_s``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from scenarios.layout.instance import robot_duration
from tpinfer import Demonstration, Prediction

#: The sources of a plan's duration, in the order they are tried.
DURATION_SOURCES: tuple[str, ...] = ("method", "mean")


def plan_duration(prediction: Prediction, train: Sequence[Demonstration]) -> tuple[float, str]:
    """The plan's duration in [s] and its source (module docstring): from the prediction and the training set."""
    own = (prediction.info or {}).get("robot_duration_s")
    if own is not None:
        try:
            value = float(own)
        except (TypeError, ValueError):
            value = math.nan
        if math.isfinite(value) and value > 0:
            return value, "method"
    return float(np.mean([robot_duration(d) for d in train])), "mean"


__all__ = ["DURATION_SOURCES", "plan_duration"]
