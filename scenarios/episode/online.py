"""Online interaction: predict from part of the human movement and start the robot while the human finishes.

``run/eval --observe F`` (0 < F < 1; thesis §7.1, future work). One physical
episode, human and robot moving together:

1. The method is fitted on the training demonstrations as in the protocol.
2. At ``t_obs = F * duration`` [s] of the test human movement it is given the
   movement observed so far (:func:`human_prefix`: sampled at
   ``scenarios.methods.PARTIAL_RATE_HZ``, so its length tells the elapsed time,
   not the fraction) and predicts the whole robot movement
   (:meth:`scenarios.methods.BoundMethod.predict_partial`; a method that cannot
   gives a failure record). The prediction is taken as instantaneous.
3. The robot's plan starts at ``t_obs``. Its timing rule (declared, the controller's; never
   the test movement's future): the human's end is predicted from what the method returned
   (``t_obs / info["phase"]``), else from the training demonstrations' mean duration.
   With a predicted human movement (``info["human"]``) the rule is *timed*
   (:func:`hold_for_predicted_hand`): a plan point executed at time τ must be more than
   :data:`SHARED_RADIUS_M` from every position the hand is predicted to have within
   ±:data:`TIMING_SLACK_S` of τ (the rest of the predicted movement spread over the time to
   the predicted end, then the hand at its last point through the withdrawal); the shortest
   wait, inserted before one plan point, that satisfies it. Without one (the method predicts
   no human movement) it is untimed (:func:`hold_for_human`): the plan waits at its last
   point outside the *shared workspace* (the points within :data:`SHARED_RADIUS_M` of the
   whole observed path) until the predicted end plus the withdrawal plus
   :data:`SAFETY_MARGIN_S`. In a handover (the human waits holding the object out, ``sim.types.Handover``)
   the hand counts only until its predicted end, where the robot is expected: no withdrawal comes first.
4. Optionally (``replan_hz``) the method predicts again from each longer
   prefix while the human moves; each new plan is blended into the current
   one over :data:`BLEND_S` (:func:`replanned`); the wait of step 3 is decided with
   the first prediction (replanning moves the points, not the timing). The plan then runs over the
   training demonstrations' mean duration, not longer at their pace for the first prediction's path
   (later predictions replace its points: a poor first prediction's long path timed a handover plan
   15.8 s where the training mean was 11.5 s); the blended plan's steps are held to the training's
   peak speed (:func:`scenarios.episode.plan.speed_limited`), which only slows it. The plan is composed before
   the physics runs, which is equivalent to replanning online: a plan point
   executed at time t is made only of predictions from prefixes observed by t.
5. ``sim.episode.execute_plan(..., robot_start_s=...)`` runs both; the safety
   predicate ``no_contact_with_human`` and the fluency fields
   (``scenarios.protocol.fluency_fields``) are added to the record.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from scenarios.episode import execute
from scenarios.episode.execute import physical_fields
from scenarios.episode.plan import plan_duration, speed_limited, training_peak_speed
from scenarios.episode.record import failure_reason
from scenarios.episode.score import prediction_fields
from scenarios.layout.instance import robot_duration
from scenarios.methods import PARTIAL_RATE_HZ, BoundMethod, PartialObservationError
from scenarios.tasks.base import Task
from sim.types import RobotPlan
from tpinfer import Demonstration, Frame, Prediction, TPInferError
from tpinfer.demonstration import resample

#: Robot plan points within this of the human's path are in the shared workspace, in [m].
SHARED_RADIUS_M = 0.25
#: Time the robot keeps out of the shared workspace after the human's predicted withdrawal, in [s].
SAFETY_MARGIN_S = 0.5
#: Window over which a new prediction is blended into the current plan, in [s].
BLEND_S = 0.5


def human_prefix(demo: Any, t_obs: float, rate_hz: float) -> np.ndarray:
    """(n, D) human positions of ``demo`` from 0 to ``t_obs`` [s], sampled every ``1 / rate_hz`` s (+ ``t_obs``)."""
    t = np.arange(0.0, t_obs + 1e-9, 1.0 / rate_hz)
    if t[-1] < t_obs - 1e-9:
        t = np.append(t, t_obs)
    if t.size < 2:
        t = np.array([0.0, max(t_obs, 1e-3)])
    s = np.linspace(0.0, float(demo.duration), demo.steps)
    return np.stack([np.interp(t, s, demo.human[:, k]) for k in range(demo.human.shape[1])], axis=1)


def predicted_human_end(pred: Any, t_obs: float, train: list) -> float:
    """When the human's movement will end, predicted from the method's phase (else the training mean), in [s]."""
    phase = (pred.info or {}).get("phase") if pred is not None else None
    if phase is not None and math.isfinite(float(phase)) and float(phase) > 0:
        return max(t_obs, t_obs / float(phase))
    durs = [float(d.duration) for d in train if d.duration]
    return max(t_obs, float(np.mean(durs)) if durs else t_obs)


def hold_for_human(plan: Any, human_path: np.ndarray, t_obs: float, t_clear: float) -> tuple[Any, float]:
    """The plan with a wait before its first point in the shared workspace, and the wait in [s].

    Args:
        plan: a :class:`sim.types.RobotPlan` whose times start at the robot's start (``t_obs``).
        human_path: (K, 3) where the human's hand goes (predicted or observed), in [m].
        t_obs: the robot's start, from the human's start, in [s].
        t_clear: the earliest time, from the human's start, the robot may enter the shared workspace [s].
    """
    pts = np.asarray(plan.points, dtype=float)
    dist = np.min(np.linalg.norm(pts[:, None, :] - np.asarray(human_path)[None, :, :], axis=2), axis=1)
    shared = np.flatnonzero(dist <= SHARED_RADIUS_M)
    if shared.size == 0:
        return plan, 0.0
    i = int(shared[0])
    wait = max(0.0, t_clear - (t_obs + float(plan.times[i])))
    if wait <= 0.0:
        return plan, 0.0
    if i == 0:  # the plan starts in the shared workspace: start later, holding the home posture
        return replace(plan, times=np.asarray(plan.times, dtype=float) + wait), wait
    times = np.asarray(plan.times, dtype=float).copy()
    times[i:] += wait
    return replace(plan, times=times), wait


#: Half-width of the window of the hand's predicted timing a plan point must clear, in [s]
#: (after the withdrawal it is the same margin as :data:`SAFETY_MARGIN_S`).
TIMING_SLACK_S = SAFETY_MARGIN_S
#: Steps of the wait search of :func:`hold_for_predicted_hand`, in [s].
WAIT_STEP_S = 0.05
#: Plan points this close to the first one, before the robot has moved, are its start pose, in [m].
START_POSE_TOL_M = 0.01


def predicted_hand(path: np.ndarray, t_obs: float, t_end: float, t_clear: float,
                   dt: float = WAIT_STEP_S) -> tuple[np.ndarray, np.ndarray]:
    """Where the hand is predicted to be over time: times (K,) from ``t_obs`` to ``t_clear`` [s] and points (K, 3).

    ``path`` (N, 3) is the predicted rest of the hand's movement, from now (``t_obs``) to its
    predicted end ``t_end``, spread uniformly in time; from ``t_end`` to ``t_clear`` (the
    withdrawal) the hand counts as still at the path's last point.
    """
    times = np.arange(t_obs, t_clear + dt, dt)
    u = np.clip((times - t_obs) / max(t_end - t_obs, 1e-9), 0.0, 1.0) * (len(path) - 1)
    k = np.minimum(u.astype(int), len(path) - 2) if len(path) > 1 else np.zeros(len(u), dtype=int)
    frac = (u - k)[:, None]
    pts = path[k] if len(path) == 1 else (1.0 - frac) * path[k] + frac * path[k + 1]
    return times, pts


def _clear(tau: np.ndarray, near: np.ndarray, hand_times: np.ndarray) -> bool:
    """Whether no plan point (times ``tau``) is near a hand position within the timing slack of it."""
    return not np.any((np.abs(tau[:, None] - hand_times[None, :]) <= TIMING_SLACK_S) & near)


def hold_for_predicted_hand(plan: Any, hand_times: np.ndarray, hand_points: np.ndarray, t_obs: float,
                            t_clear: float) -> tuple[Any, float]:
    """The plan with the shortest wait that keeps every point clear of the hand *when it is there*.

    The declared timing rule with a predicted human movement: a plan point executed at time τ
    must be more than :data:`SHARED_RADIUS_M` from every predicted hand position within
    ±:data:`TIMING_SLACK_S` of τ (:func:`predicted_hand`: through the withdrawal; then the hand
    is gone, so a point by the hand's last position waits until the withdrawal + the slack,
    the moment :func:`hold_for_human` would give it). One wait is inserted before one plan
    point; both are searched (the point among those near a predicted hand position, the wait
    in steps of :data:`WAIT_STEP_S` up to the untimed rule's wait), the shortest wait kept
    (the latest point for it). The robot's start pose (the points before it first moves more
    than :data:`START_POSE_TOL_M`) needs no clearing: waiting keeps it in the same place.
    ``t_clear`` is the untimed rule's (:func:`hold_for_human`), also the fallback.
    """
    full, full_wait = hold_for_human(plan, hand_points, t_obs, t_clear)
    if full_wait <= 0.0:
        return full, 0.0
    pts = np.asarray(plan.points, dtype=float)
    times = np.asarray(plan.times, dtype=float)
    near_all = np.linalg.norm(pts[:, None, :] - hand_points[None, :, :], axis=2) <= SHARED_RADIUS_M  # (P, K)
    # the robot still at its start pose: waiting there or not is the same place, so it needs no clearing
    moved = np.flatnonzero(np.linalg.norm(pts - pts[0], axis=1) > START_POSE_TOL_M)
    near_all[: moved[0] if moved.size else len(pts)] = False
    rows = np.flatnonzero(near_all.any(axis=1))
    if rows.size == 0:
        return plan, 0.0
    near = near_all[rows]
    tau0 = t_obs + times[rows]
    best_wait, best_j = full_wait, None
    for j in rows[::-1]:  # latest insertion point first: the robot moves as long as it may
        later = rows >= j
        for wait in np.arange(0.0, best_wait - 1e-9, WAIT_STEP_S):
            if _clear(tau0 + wait * later, near, hand_times):
                best_wait, best_j = float(wait), int(j)
                break
        if best_wait == 0.0:
            return plan, 0.0
    if best_j is None:
        return full, full_wait
    shifted = times.copy()
    shifted[best_j:] += best_wait
    return replace(plan, times=shifted), best_wait


def _smooth(x: np.ndarray) -> np.ndarray:
    """Min-jerk blend weight 10x^3 - 15x^4 + 6x^5 of x clipped to [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def replanned(plan: Any, t_obs: float, updates: list[tuple[float, np.ndarray, np.ndarray]]) -> Any:
    """The plan with each later prediction blended in from its time on, over :data:`BLEND_S`.

    Args:
        plan: the first prediction's plan (times from the robot's start at ``t_obs``, held).
        updates: ``(t_k, points_k, gripper_k)``: prediction k made at ``t_k`` [s] from the human's
            start, on the plan's steps. A point executed at ``t_obs + times[i]`` >= ``t_k`` moves
            towards prediction k with weight ``smooth((t_obs + times[i] - t_k) / BLEND_S)``;
            the gripper command switches to prediction k's there.
    """
    pts = np.asarray(plan.points, dtype=float).copy()
    grip = np.asarray(plan.gripper, dtype=float).copy()
    when = t_obs + np.asarray(plan.times, dtype=float)
    for t_k, points_k, gripper_k in updates:
        alpha = _smooth((when - t_k) / BLEND_S)[:, None]
        pts = pts + alpha * (np.asarray(points_k, dtype=float) - pts)
        later = when >= t_k
        grip[later] = np.asarray(gripper_k, dtype=float)[later]
    return replace(plan, points=pts, gripper=grip)


def _predict(bound: BoundMethod, test: Demonstration, known: dict[str, Frame], t_obs: float, observe: float
             ) -> tuple[Prediction | None, float | None, str | None]:
    """(prediction, seconds, failure) from the prefix observed by ``t_obs``."""
    prefix = human_prefix(test, t_obs, PARTIAL_RATE_HZ)
    t0 = time.perf_counter()
    try:
        pred = bound.predict_partial(test, prefix, known, observe=observe)
    except PartialObservationError as exc:
        return None, None, str(exc)
    except Exception as exc:
        return None, None, failure_reason("method predict failed", exc)
    return pred, time.perf_counter() - t0, None


def _plan(t: Task, test: Demonstration, train: list, pred: Prediction, t_obs: float, prefix_path: np.ndarray,
          duration: float, *, waits: bool = False) -> tuple[RobotPlan, float, float]:
    """The first prediction's plan over ``duration`` [s] (:func:`scenarios.episode.plan.plan_duration`), its steps
    limited to the training's peak speed (:func:`scenarios.episode.plan.speed_limited`), with its wait
    (:func:`hold_for_human`; none for a human who ``waits`` for the robot: the controller's separation reaction
    alone), the wait [s] and the seconds the speed limit added."""
    plan, slowed = speed_limited(t.robot_plan(pred.robot, pred.gripper, test, duration), training_peak_speed(train))
    if waits:
        return plan, 0.0, slowed
    return (*_held(t, pred, t_obs, prefix_path, plan, train), slowed)


def _held(t: Task, pred: Prediction, t_obs: float, prefix_path: np.ndarray, plan: RobotPlan, train: list,
          *, waits: bool = False) -> tuple[RobotPlan, float]:
    """The plan with its wait for the human (:func:`hold_for_human`, :func:`hold_for_predicted_hand`), and the wait.

    ``waits``: the human's movement ends waiting for the robot (a handover: the hand holds the object
    out where it ends until the robot takes it, ``sim.types.Handover``): the hand counts only while it
    moves, to its predicted end; there the robot is expected, once the timing slack has passed.
    """
    path = (pred.info or {}).get("human")
    phase = (pred.info or {}).get("phase")
    t_end = predicted_human_end(pred, t_obs, train)
    t_gone = t_end + (0.0 if waits else float(getattr(t, "withdraw_s", 0.0)))
    t_clear = t_gone + SAFETY_MARGIN_S
    if path is None or phase is None:  # no predicted future: the whole observed path counts, untimed
        return hold_for_human(plan, prefix_path, t_obs, t_clear)
    # where the hand is now and where it is predicted to go from the estimated phase on, and when
    # (still at its last point through the withdrawal; the timing slack is the safety margin)
    path = np.asarray(path, dtype=float)
    path = np.vstack([prefix_path[-1:], path[int(float(phase) * (len(path) - 1)):]])
    hand_times, hand_points = predicted_hand(path, t_obs, t_end, t_gone)
    return hold_for_predicted_hand(plan, hand_times, hand_points, t_obs, t_clear)


def _updates(bound: BoundMethod, test: Demonstration, known: dict[str, Frame], t_obs: float,
             replan_hz: float | None, *, waits: bool = False) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Later predictions ``(t_k, robot (T, 3), gripper (T,))`` every ``1 / replan_hz`` s while the human moves.

    ``waits`` (a human who holds the object out for the robot): once the observed hand has come to
    rest (:func:`rest_time`), its movement is over; the last update is then the method's prediction
    from the whole movement observed (:meth:`BoundMethod.predict`, as offline), none after it.
    """
    out = []
    if not replan_hz:
        return out
    t_rest = rest_time(test, t_obs) if waits else None
    t_end = float(test.duration) if t_rest is None else t_rest
    t_k = t_obs + 1.0 / replan_hz
    while t_k < t_end - 1e-9:
        pred, _, failure = _predict(bound, test, known, t_k, t_k / float(test.duration))
        if failure is None:
            out.append((t_k, pred.robot, pred.gripper))
        t_k += 1.0 / replan_hz
    if t_rest is not None:
        seen = human_prefix(test, t_rest, PARTIAL_RATE_HZ)
        whole = Demonstration(resample(seen, test.steps), test.robot, dict(test.frames), test.gripper, t_rest,
                              dict(test.meta))
        try:
            pred = bound.predict(whole, known)
        except Exception:  # a method that fails here keeps its partial predictions
            return out
        out.append((t_rest, pred.robot, pred.gripper))
    return out


#: The observed hand is at rest when it moved less than this over :data:`REST_WINDOW_S`, in [m].
REST_DISPLACEMENT_M = 0.003
REST_WINDOW_S = 0.25


def rest_time(test: Demonstration, t_from: float, rate_hz: float = PARTIAL_RATE_HZ) -> float | None:
    """The first time [s] after ``t_from`` at which the observed hand has stayed within
    :data:`REST_DISPLACEMENT_M` of where it is for :data:`REST_WINDOW_S` (the human holds still), from the
    prefix as observed (sampled at ``rate_hz``, held at its last point after the recording), or None."""
    horizon = float(test.duration) + 2.0 * REST_WINDOW_S
    path = human_prefix(test, horizon, rate_hz)
    times = np.arange(len(path)) / rate_hz
    n = max(1, round(REST_WINDOW_S * rate_hz))
    for i in range(n, len(path)):
        if times[i] < t_from + REST_WINDOW_S - 1e-9:
            continue
        if np.linalg.norm(path[i - n:i + 1] - path[i], axis=1).max() <= REST_DISPLACEMENT_M:
            return float(times[i])
    return None


def online_fields(t: Task, bound: BoundMethod, train: list[Demonstration], test: Demonstration,
                  known: dict[str, Frame], observe: float, replan_hz: float | None = None, *,
                  video: str | None = None, observers: tuple = ()) -> dict[str, Any]:
    """The record fields of one online episode of a fitted method (module docstring, steps 2-5); failures are
    fields, never exceptions."""
    t_obs = observe * float(test.duration)
    pred, predict_s, failure = _predict(bound, test, known, t_obs, observe)
    out: dict[str, Any] = {"method_predict_s": predict_s}
    if failure is not None:
        return {**out, "failure": failure}
    phase = (pred.info or {}).get("phase")
    duration, source = plan_duration(pred, train, pace=not replan_hz)
    out.update(**prediction_fields(t, test, pred, known, duration), phase_estimate=None if phase is None else
               float(phase), robot_duration_s=duration, robot_duration_source=source,
               demo_robot_duration_s=robot_duration(test))
    try:
        waits = t.human_replay(test).handover is not None  # a handover: the human holds the object out for the robot
        plan, hold, slowed = _plan(t, test, train, pred, t_obs, human_prefix(test, t_obs, PARTIAL_RATE_HZ), duration,
                                   waits=waits)
        updates = _updates(bound, test, known, t_obs, replan_hz, waits=waits)
        if updates:  # the blended predictions are held to the same speed limit (it only ever slows the plan)
            plan, more = speed_limited(replanned(plan, t_obs, updates), training_peak_speed(train))
            slowed += more
        out.update(robot_duration_s=duration + slowed, plan_slowed_s=slowed)
    except TPInferError as exc:
        return {**out, "success": False, "failure": failure_reason("planning failed", exc)}
    out.update(robot_hold_s=hold, predictions=1 + len(updates))
    res = execute.execute_with_video(t, test, plan, video, observers, robot_start_s=t_obs,
                                     caption=f"{t.name} | {bound.name} | observed {observe:g}")
    return {**out, **physical_fields(res, test, plan, video)}


__all__ = ["BLEND_S", "SAFETY_MARGIN_S", "SHARED_RADIUS_M", "TIMING_SLACK_S", "WAIT_STEP_S", "hold_for_human",
           "hold_for_predicted_hand", "human_prefix", "online_fields", "predicted_hand", "predicted_human_end",
           "replanned"]
