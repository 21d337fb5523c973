"""One episode as a straight pipeline: spec -> source -> split -> fit / predict -> execute -> score.

:func:`run` receives one :class:`~scenarios.episode.spec.EpisodeSpec` and
enters each step once:

1. **source and split**: the task on its layouts (:func:`scenarios.episode.spec.resolve_task`),
   the position's demonstrations, the training set and the test demonstration
   (:func:`scenarios.episode.split.episode_split`);
2. **fit**: the method (:func:`scenarios.methods.make_method`, the task's facts) fitted on
   the training set;
3. **predict**: from the test demonstration's human movement and the frames the task
   declares known (:func:`scenarios.episode.split.known_frames`), nothing else of the test
   episode; with ``observe`` < 1 from the first part of the movement, the robot starting
   while the human finishes (:mod:`scenarios.episode.online`);
4. **execute**: the robot tracks the prediction in the physical scene (:mod:`scenarios.episode.execute`);
5. **score**: the physical predicates, the thesis' metrics (:mod:`scenarios.episode.score`),
   one :class:`~scenarios.episode.record.EpisodeRecord`.

A method exception, an unreachable target or an IK failure is a record with
``failure`` set, never an exception; a bad spec (a position out of range, an
unknown method) raises a :class:`tpinfer.TPInferError` before anything runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scenarios.episode import execute, online
from scenarios.episode.execute import physical_fields
from scenarios.episode.plan import plan_duration, speed_limited, training_peak_speed
from scenarios.episode.record import EpisodeRecord, code_version, failure_reason
from scenarios.episode.score import prediction_fields, scores
from scenarios.episode.spec import (
    PROTOCOLS,
    EpisodeSpec,
    check_episode,
    episode_seed,
    resolve_task,
    stable_seed,
)
from scenarios.episode.split import demonstrations, episode_split, known_frames
from scenarios.layout.instance import InstanceError, instance_of, robot_duration
from scenarios.methods import BoundMethod, check_method, make_method
from scenarios.tasks.base import Task
from tpinfer import Demonstration, Frame, Prediction, TPInferError, resample


@dataclass
class MethodOutcome:
    """What a method made of one episode, before physics: the fitted method's prediction or its failure."""

    train: list[Demonstration]
    test: Demonstration
    prediction: Prediction | None
    fit_s: float | None = None
    predict_s: float | None = None
    failure: str | None = None
    method: BoundMethod | None = field(default=None, repr=False)


def prepare(spec: EpisodeSpec) -> Task:
    """The task of ``spec`` on its layouts, after checking the position, demo and method against it.

    Raises:
        tpinfer.TPInferError: a position or demonstration out of range, an unknown method.
    """
    task = resolve_task(spec.task, spec.setups, spec.vary)
    check_episode(task, spec.position, spec.demo, spec.protocol, spec.data)
    check_method(spec.method)
    return task


def fit_method(spec: EpisodeSpec, task: Task, train: list[Demonstration]
               ) -> tuple[BoundMethod | None, float | None, str | None]:
    """(the fitted method, the fit's wall time [s], None) or (method or None, None, the failure)."""
    try:
        bound = make_method(spec.method, task, seed=spec.episode_seed)
    except TPInferError:
        raise
    except Exception as exc:  # a user class whose constructor has a bug
        return None, None, failure_reason("method construction failed", exc)
    t0 = time.perf_counter()
    try:
        bound.fit(train)
    except Exception as exc:
        return bound, None, failure_reason("method fit failed", exc)
    return bound, time.perf_counter() - t0, None


def predict(bound: BoundMethod, test: Demonstration, known: dict[str, Frame]
            ) -> tuple[Prediction | None, float | None, str | None]:
    """(prediction, wall time [s], None) from the whole human movement, or (None, None, the failure)."""
    t0 = time.perf_counter()
    try:
        pred = bound.predict(test, known)
    except Exception as exc:
        return None, None, failure_reason("method predict failed", exc)
    return pred, time.perf_counter() - t0, None


def offline_fields(task: Task, bound: BoundMethod, train: list[Demonstration], test: Demonstration,
                   known: dict[str, Frame], *, video: str | None = None, observers: tuple = ()) -> dict[str, Any]:
    """Predict from the whole human movement, then execute after it (the thesis' protocol): record fields."""
    pred, predict_s, failure = predict(bound, test, known)
    if failure is not None:
        return {"failure": failure}
    duration, source = plan_duration(pred, train)
    out = {"method_predict_s": predict_s, **prediction_fields(task, test, pred, known, duration),
           "robot_duration_s": duration, "robot_duration_source": source,
           "demo_robot_duration_s": robot_duration(test)}
    try:
        plan, slowed = speed_limited(task.robot_plan(pred.robot, pred.gripper, test, duration),
                                     training_peak_speed(train))
        out.update(robot_duration_s=duration + slowed, plan_slowed_s=slowed)
        ep = execute.execute_with_video(task, test, plan, video, observers, settle_s=1.0,
                                        caption=f"{task.name} | {bound.name} | observed 1.0")
    except TPInferError as exc:  # a bad trajectory, an unreachable target
        return {**out, "success": False, "failure": failure_reason("planning failed", exc)}
    return {**out, **physical_fields(ep, test, plan, video)}


def layout_of(demo: Demonstration) -> dict[str, Any] | None:
    """The table layout of a demonstration (its task instance's setup) as a dict, or None when it has no instance."""
    try:
        return instance_of(demo).setup.to_dict()
    except InstanceError:
        return None


def run(spec: EpisodeSpec, *, video: str | None = None, observers: tuple = ()) -> EpisodeRecord:
    """One physical episode of ``spec`` -> its :class:`~scenarios.episode.record.EpisodeRecord` (module docstring).

    Args:
        spec: the episode.
        video: optional MP4 path; the episode is rendered into it (the record's ``video`` names it
            only when it was written).
        observers: extra ``(callback(episode), rate_hz)`` pairs called during the physics (the
            interactive viewer).
    """
    t_start = time.perf_counter()
    task = prepare(spec)
    rec = EpisodeRecord(task=task.name, position=spec.position, demo=spec.demo, method=spec.method,
                        protocol=spec.protocol, seed=spec.seed, episode_seed=spec.episode_seed, data=spec.data,
                        setups=spec.setups, vary=spec.vary, observe=spec.observe, replan_hz=spec.replan_hz,
                        code_version=code_version())
    train, test = episode_split(task, spec.position, spec.demo, spec.protocol, spec.seed, spec.data)
    bound, fit_s, failure = fit_method(spec, task, train)
    rec = rec.update(method_fit_s=fit_s, method_params=None if bound is None else bound.params,
                     layout=layout_of(test))
    if failure is None:
        known = known_frames(task, test, true_frames=bound.true_frames)
        if spec.online:
            fields = online.online_fields(task, bound, train, test, known, spec.observe, spec.replan_hz,
                                          video=video, observers=observers)
        else:
            fields = offline_fields(task, bound, train, test, known, video=video, observers=observers)
        rec = rec.update(**fields)
    else:
        rec = rec.update(failure=failure)
    return rec.update(wall_time_s=time.perf_counter() - t_start)


def run_episode(task: str | Task, position: int, demo: int, method: str, protocol: str, seed: int, *,
                video: str | None = None, observers: tuple = (), data: str | None = None, setups: str | None = None,
                vary: str | None = None, observe: float | None = None, replan_hz: float | None = None
                ) -> EpisodeRecord:
    """:func:`run` of the :class:`~scenarios.episode.spec.EpisodeSpec` of these fields (the sweep's episode
    function; a registered task by its name or its instance)."""
    name = task.name if isinstance(task, Task) else str(task)
    return run(EpisodeSpec(name, position, demo, protocol, method, seed, data, setups, vary, observe, replan_hz),
               video=video, observers=observers)


def fit_and_predict(task: str | Task, position: int, demo: int, method: str, protocol: str,
                    seed: int, data: str | None = None) -> MethodOutcome:
    """Split, fit and predict one episode (no physics), as :func:`run` does.

    A method error (its exception or an invalid prediction) is returned in
    :attr:`MethodOutcome.failure`; bad episode numbers or an unknown method raise.
    """
    t = resolve_task(task)
    spec = EpisodeSpec(t.name, position, demo, protocol, method, seed, data)
    check_episode(t, position, demo, protocol, data)
    train, test = episode_split(t, position, demo, protocol, seed, data)
    bound, fit_s, failure = fit_method(spec, t, train)
    if failure is not None:
        return MethodOutcome(train, test, None, fit_s, failure=failure, method=bound)
    pred, predict_s, failure = predict(bound, test, known_frames(t, test, true_frames=bound.true_frames))
    return MethodOutcome(train, test, pred, fit_s, predict_s, failure, bound)


def execute_episode(task: str | Task, position: int, demo: int, robot: np.ndarray, gripper: np.ndarray,
                    seed: int, *, trajectory: str | None = None, video: str | None = None) -> EpisodeRecord:
    """A given robot trajectory (T, 3) and gripper (T,) executed in a demonstration's scene -> its record.

    The demonstration is demonstration ``demo`` of ``position`` in a sweep of
    seed ``seed``; the thesis' metrics compare the trajectory (resampled to
    the demonstration's T) with the demonstration's own. ``method`` is
    ``"trajectory"``, ``protocol`` None and ``trajectory`` names the file; it is played over the
    demonstration's own robot duration (DESIGN.md, ``execute --trajectory``).
    """
    t0 = time.perf_counter()
    t = resolve_task(task)
    check_episode(t, position, demo, PROTOCOLS[0])
    test = demonstrations(t, position, seed)[demo - 1]
    ep_seed = stable_seed("execute", seed, t.name, position, demo)
    rec = EpisodeRecord(task=t.name, position=int(position), demo=int(demo), method="trajectory", protocol=None,
                        seed=int(seed), episode_seed=ep_seed, trajectory=trajectory, code_version=code_version())
    robot = np.asarray(robot, dtype=np.float64)
    gripper = np.asarray(gripper, dtype=np.float64)
    on_demo = robot if robot.shape[0] == test.steps else resample(robot, test.steps)
    rec = rec.update(**scores(t, test, on_demo), robot_duration_s=robot_duration(test),
                     robot_duration_source="demonstration", demo_robot_duration_s=robot_duration(test))
    try:
        plan = t.robot_plan(robot, gripper, test, robot_duration(test))
        ep = execute.execute_with_video(t, test, plan, video, settle_s=1.0, caption=f"{t.name} | given trajectory")
    except TPInferError as exc:
        return rec.update(success=False, failure=failure_reason("planning failed", exc),
                          wall_time_s=time.perf_counter() - t0)
    return rec.update(**physical_fields(ep, test, plan, video), wall_time_s=time.perf_counter() - t0)


__all__ = ["MethodOutcome", "episode_seed", "execute_episode", "fit_and_predict", "fit_method", "offline_fields",
           "predict", "prepare", "run", "run_episode"]
