"""Execution: play a robot plan in the physical scene of a demonstration, and the record's physical fields.

The one place where a task's typed description of a demonstration becomes a
simulator call: the task's scene, human replay, robot plan and predicates go
to :func:`sim.episode.execute_plan`, optionally with a video observer. The
pipeline, ``tpinfer-sim execute`` and the validity checks all run episodes
through :func:`execute_trajectory` or :func:`execute_with_video`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from scenarios.episode.score import tracking_rmse
from scenarios.layout.instance import robot_duration
from sim.episode import execute_plan
from sim.safety import PREDICATE, SEPARATION_PREDICATE, safety_reason
from sim.types import EpisodeResult, RobotPlan
from tpinfer import Demonstration

#: The predicates every protocol episode adds to its task's: no contact, and the separation kept.
SAFETY_PREDICATE, SEPARATION_PREDICATE = PREDICATE, SEPARATION_PREDICATE


def execute_with_video(task: Any, demo: Demonstration, plan: RobotPlan, video: str | None, observers=(),
                       caption: str | None = None, **kwargs: Any) -> EpisodeResult:
    """:func:`sim.episode.execute_plan` of ``plan`` in ``demo``'s scene, rendered into ``video`` when given
    (the planned path drawn in, ``caption`` across the top, the outcome added at the end); ``kwargs`` go
    to ``execute_plan`` (``settle_s``, ``robot_start_s``)."""
    observers = list(observers)
    video_obs = None
    if video is not None:
        from sim.render import VideoObserver  # rendering: only when a video is asked for

        video_obs = VideoObserver(video, polylines={"planned": np.asarray(plan.points)},
                                  caption=caption or task.name)
        observers.append((video_obs, video_obs.hz))
    try:
        res = execute_plan(task.scene(demo), human=task.human_replay(demo), plan=plan,
                           predicates=task.predicates(demo), observers=tuple(observers), **kwargs)
        if video_obs is not None:
            why = res.failure or safety_reason(res.info) or next(
                (f"{k} failed" for k, ok in res.predicates.items() if not ok), None)
            video_obs.finish("success" if why is None else f"failed: {why}")
        return res
    finally:
        if video_obs is not None:
            video_obs.close()


def execute_trajectory(task: Any, demo: Demonstration, robot: np.ndarray, gripper: np.ndarray, seed: int = 0,
                       video: str | None = None, *, duration: float | None = None, settle_s: float = 1.0,
                       compensate_in_hand: bool = False, observers=()) -> EpisodeResult:
    """Play a (T, 3) robot trajectory and (T,) gripper schedule in the scene of ``demo``.

    The scene holds the demonstration's objects at their start poses, the
    human replay puts them where the human put them, then the Jaco tracks
    ``robot`` (the task's tracked point: held cup centre or pen tip) over ``duration``
    (default: the demonstration's own robot duration), and the task's predicates score it.

    Args:
        task: a :class:`scenarios.tasks.base.Task`.
        demo: the demonstration whose scene is used.
        robot: (T, 3) world trajectory, in [m] (any T >= 2).
        gripper: (T,) gripper command in [0, 1].
        seed: seed of any random draw of the episode (the physics itself is
            deterministic); recorded in the result's ``info``.
        video: optional MP4 path to render the episode to.
        duration: the plan's duration in [s]; None: the demonstration's own robot duration (the oracle,
            the validity checks, ``tpinfer-sim execute``).
        settle_s: settling time between the human and the robot, in [s].
        compensate_in_hand: declared controller option (see sim.types.RobotPlan).
        observers: extra ``(callback(episode), rate_hz)`` pairs called while the
            episode runs (the interactive viewer of ``tpinfer-sim view``).
    """
    plan = task.robot_plan(robot, gripper, demo, robot_duration(demo) if duration is None else duration)
    if compensate_in_hand:
        plan = replace(plan, compensate_in_hand=True)
    res = execute_with_video(task, demo, plan, video, observers, settle_s=settle_s)
    res.info.setdefault("seed", int(seed))
    return res


def physical_fields(ep: EpisodeResult, demo: Demonstration, plan: RobotPlan, video: str | None) -> dict[str, Any]:
    """The physical fields of a record from an executed ``plan``: ``success``, ``predicates`` (with the safety
    predicate), ``failure``, ``sim_time_s``, ``warnings``, ``physics_steps``, ``tracking_rmse_m``,
    ``held_floor_lift_m``, ``video`` and the fluency of :func:`fluency_fields`."""
    preds = {str(k): bool(v) for k, v in dict(ep.predicates).items()}
    info = dict(getattr(ep, "info", {}) or {})
    if "human_contact_s" in info:  # the episode measured the human-robot distance (sim.safety)
        preds[SAFETY_PREDICATE] = info["human_contact_s"] is None
        preds[SEPARATION_PREDICATE] = info.get("separation_violation") is None and info["human_contact_s"] is None
    return {
        "success": bool(ep.success) and ep.failure is None and preds.get(SAFETY_PREDICATE, True)
        and preds.get(SEPARATION_PREDICATE, True),
        "predicates": preds,
        "failure": ep.failure if ep.failure is not None else safety_reason(info),
        "sim_time_s": float(ep.sim_time_s),
        "warnings": int(ep.warnings),
        "physics_steps": int(ep.physics_steps),
        "physics_wall_s": info.get("physics_wall_s"),
        "tracking_rmse_m": tracking_rmse(np.asarray(plan.times, dtype=np.float64),
                                         np.asarray(plan.points, dtype=np.float64), ep),
        "held_floor_lift_m": info.get("held_floor_lift_m"),
        "video": video,
        **fluency_fields(info, demo),
    }


def fluency_fields(info: dict[str, Any], demo: Demonstration) -> dict[str, float | None]:
    """``robot_start_s``, ``completion_time_s``, ``human_idle_s`` and ``min_human_robot_distance_m``.

    All times in [s] from the human's start (the episode's t = 0):
    ``robot_start_s``: the robot's first move (its plan's first control step,
    approach included); ``completion_time_s``: the end of the robot's plan (its
    last target commanded: the task is done but for the final settle, which is
    the same for every episode and not counted); ``human_idle_s``: how long the
    human, done with his own movement (``demo.duration``, the withdrawal of the
    hand not counted), waits for the task to be done: ``completion_time_s -
    demo.duration`` (at ``observe`` = 1 this includes the robot's whole
    movement). ``min_human_robot_distance_m``: the smallest distance between
    robot and human geoms over the episode, in [m] (``sim.safety``, capped at 1 m), with
    ``closest_human_part``, ``separation_violation`` and ``min_separation_margin_m``.
    ``handover_s``: when the human let go of an offered object (a handover, ``sim.handover``).
    ``separation_slowed_s``: the time the controller lost keeping the separation (``sim.speed_scaling``).
    None where the episode did not get that far.
    """
    start, end = info.get("robot_start_s"), info.get("robot_end_s")
    dist = info.get("min_human_robot_distance_m")
    idle = None if end is None or demo.duration is None else max(0.0, float(end) - float(demo.duration))
    return {
        "robot_start_s": None if start is None else float(start),
        "completion_time_s": None if end is None else float(end),
        "human_idle_s": idle,
        "min_human_robot_distance_m": None if dist is None else float(dist),
        "closest_human_part": info.get("closest_human_part"),
        "handover_s": None if info.get("handover_s") is None else float(info["handover_s"]),
        "separation_slowed_s": info.get("separation_slowed_s"),
        "separation_violation": info.get("separation_violation"),
        "min_separation_margin_m": info.get("min_separation_margin_m"),
    }


__all__ = ["SAFETY_PREDICATE", "SEPARATION_PREDICATE", "execute_trajectory", "execute_with_video", "fluency_fields",
           "physical_fields"]
