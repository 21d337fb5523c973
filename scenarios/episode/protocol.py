"""The thesis' evaluation protocol (chapter 6) as physical episodes.

For a task setup (a *position*) nine demonstrations are generated from a seed
derived from (sweep seed, task, position) only, so every episode of that
position sees the same demonstrations whichever process runs it.

- Test 1: fit on all nine demonstrations, retrieve demonstration ``demo``.
- Test 2: fit on the other eight, predict the held-out demonstration ``demo``.
- Test 3 (beyond the thesis: generalisation to an unseen setup, Fig 2.1): fit
  on the demonstrations of every *other* position, predict demonstration
  ``demo`` of the held-out position.

With ``data`` (a file or folder of npz data files, :mod:`scenarios.datasource`)
the demonstrations come from the file instead of the generator; positions and
demonstration numbers are the file's, and the episode's own seed is derived
from the same identity, so a file written by ``tpinfer-sim demos`` gives the
episodes of the generator route with its seed.

The method predicts the robot trajectory from the test demonstration's human
trajectory (and the known seat frames ``"human"`` / ``"robot"``); the robot
tracks it in :mod:`sim`; physical predicates score it. The result also holds
the thesis' metrics on the predicted trajectory: error at the task point,
trajectory RMSE and jerk.

Positions and demonstrations are numbered from 1. A method exception, an
unreachable target or an IK failure is a result with ``failure`` set, never
an exception.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scenarios.episode.record import TIMING_KEYS, EpisodeRecord  # noqa: F401  (TIMING_KEYS: re-exported)
from scenarios.methods import BoundMethod, check_method, make_method
from scenarios.tasks.base import Task, get_task
from tpinfer import Demonstration, Frame, Prediction, TPInferError

#: The two tests of the thesis (section 6) and leave-one-position-out.
PROTOCOLS: tuple[str, ...] = ("test1", "test2", "test3")
#: The thesis' two tests: what a sweep runs unless asked for others.
THESIS_PROTOCOLS: tuple[str, ...] = ("test1", "test2")

#: Frames known at prediction time (the seats); every other frame the method must infer.
KNOWN_FRAMES: tuple[str, ...] = ("human", "robot")



class EpisodeSpecError(TPInferError, ValueError):
    """A position, demonstration number or protocol is out of range."""


def stable_seed(*parts: object) -> int:
    """A 63-bit seed from ``parts`` through SHA-256 and :class:`numpy.random.SeedSequence`.

    Stable across processes, platforms and Python versions (never ``hash()``).
    """
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    words = [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 32, 4)]
    state = np.random.SeedSequence(words).generate_state(2, dtype=np.uint32)
    return (int(state[0]) << 31) ^ int(state[1])


def demos_seed(seed: int, task: str, position: int) -> int:
    """Seed of the demonstrations of (task, position) in a sweep of seed ``seed``."""
    return stable_seed("demos", int(seed), task, int(position))


def episode_seed(seed: int, task: str, position: int, demo: int, protocol: str, method: str) -> int:
    """Seed of one episode (its physics and any random draw in it), from its identity."""
    return stable_seed("episode", int(seed), task, int(position), int(demo), protocol, method)


def variability_setting(vary: str) -> Any:
    """The :class:`scenarios.recording.Variability` of one ``--vary`` value ``"NAME=VALUE"`` (SI units).

    Raises:
        EpisodeSpecError: not ``NAME=VALUE``, an unknown name or a value out of its range.
    """
    from dataclasses import fields

    from scenarios.generator.variability import Variability

    name, sep, value = str(vary).partition("=")
    names = [f.name for f in fields(Variability)]
    if not sep or name.strip() not in names:
        raise EpisodeSpecError(f"--vary {vary!r}: give NAME=VALUE with NAME one of {', '.join(names)} "
                               "(e.g. noise=0.003 for 3 mm marker noise)")
    try:
        number = float(value)
    except ValueError:
        raise EpisodeSpecError(f"--vary {vary!r}: {value!r} is not a number") from None
    try:
        return Variability(**{name.strip(): number})
    except TPInferError as exc:
        raise EpisodeSpecError(f"--vary {vary!r}: {exc}") from None


def resolve_task(task: str | Task, setups: str | None = None, vary: str | None = None) -> Task:
    """A task instance from a name (or the instance itself); with ``setups`` (a JSON file of
    :func:`scenarios.setups.load_setups`) the task on the user's layouts, positions 1..n of the file.

    Raises:
        scenarios.feasibility.UnreachableSetupError: a layout on which the task cannot be done
            (checked by generating its demonstrations once).
    """
    t = task if isinstance(task, Task) else get_task(str(task))
    if vary is not None:
        t = type(t)(**{**dict(t.settings()), "variability": variability_setting(vary)})
    if setups is None:
        return t
    from scenarios.layout.setups import load_setups

    user = type(t)(**{**dict(t.settings()), "setups": load_setups(setups)})
    for p in range(1, user.n_positions + 1):
        _cached_demos(user, p, 0)  # reach, table and clearance checks of every layout, up front
    return user


def check_episode(task: Task, position: int, demo: int, protocol: str, data: str | None = None) -> None:
    """Raise :class:`EpisodeSpecError` unless position, demo and protocol are valid for ``task``
    (and, with ``data``, present in the data)."""
    if protocol not in PROTOCOLS:
        raise EpisodeSpecError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}")
    if data is not None:
        _check_data_episode(task, position, demo, protocol, data)
        return
    if not isinstance(position, int | np.integer) or not 1 <= int(position) <= task.n_positions:
        raise EpisodeSpecError(
            f"position {position!r} is out of range for task {task.name!r}: choose 1..{task.n_positions}"
        )
    if not isinstance(demo, int | np.integer) or not 1 <= int(demo) <= task.n_demos:
        raise EpisodeSpecError(
            f"demonstration {demo!r} is out of range for task {task.name!r}: choose 1..{task.n_demos}"
        )
    if protocol == "test3" and task.n_positions < 2:
        raise EpisodeSpecError(f"test3 leaves one position out and needs at least two; task {task.name!r} "
                               f"has {task.n_positions}")


def _check_data_episode(task: Task, position: int, demo: int, protocol: str, data: str) -> None:
    from scenarios.data import source as datasource

    have = datasource.positions(data, task.name)
    if int(position) not in have:
        raise EpisodeSpecError(f"position {position!r} of task {task.name!r} is not in --data {data!r} "
                               f"(it has {', '.join(map(str, have)) or 'none'})")
    demos = datasource.position_demos(data, task.name, int(position))
    if int(demo) not in demos:
        raise EpisodeSpecError(f"demonstration {demo!r} of {task.name} position {position} is not in --data "
                               f"{data!r} (it has {', '.join(map(str, demos))})")
    if protocol == "test3" and len(have) < 2:
        raise EpisodeSpecError(f"test3 leaves one position out and needs at least two; --data {data!r} holds "
                               f"{task.name} position {have[0]} only")


#: Demonstration sets kept per process, most recent last: {(task class, settings, position, seed): demos}.
_DEMO_CACHE: OrderedDict[tuple, tuple[Demonstration, ...]] = OrderedDict()
_DEMO_CACHE_SIZE = 16


def _cached_demos(task: Task, position: int, seed: int) -> tuple[Demonstration, ...]:
    key = (type(task), repr(task.settings()), position, seed)
    if key in _DEMO_CACHE:
        _DEMO_CACHE.move_to_end(key)
        return _DEMO_CACHE[key]
    rng = np.random.default_rng(demos_seed(seed, task.name, position))
    demos = tuple(task.generate(position, rng))
    _DEMO_CACHE[key] = demos
    while len(_DEMO_CACHE) > _DEMO_CACHE_SIZE:
        _DEMO_CACHE.popitem(last=False)
    return demos


def clear_demo_cache() -> None:
    """Forget the demonstrations cached in this process."""
    _DEMO_CACHE.clear()


def demonstrations(task: str | Task, position: int, seed: int, data: str | None = None) -> list[Demonstration]:
    """The demonstrations of ``position`` (1-based) of ``task`` in a sweep of seed ``seed``.

    Drawn from ``default_rng(demos_seed(seed, task, position))`` and cached
    per process, keyed by the task's class *and its settings*
    (:meth:`scenarios.tasks.base.Task.settings`), the position and the seed.
    """
    return list(numbered_demos(task, position, seed, data).values())


def numbered_demos(task: str | Task, position: int, seed: int, data: str | None = None) -> dict[int, Demonstration]:
    """``{demo number: demonstration}`` of a position: the generator's (numbered from 1) or the data's."""
    t = resolve_task(task)
    if data is not None:
        from scenarios.data import source as datasource

        check_episode(t, position, min(datasource.position_demos(data, t.name, int(position))), PROTOCOLS[0],
                      data)
        return datasource.position_demos(data, t.name, int(position))
    check_episode(t, position, 1, PROTOCOLS[0])
    return dict(enumerate(_cached_demos(t, int(position), int(seed)), start=1))


def all_positions(task: Task, data: str | None = None) -> list[int]:
    """The positions of ``task`` (1..n_positions, or those in the data)."""
    if data is None:
        return list(range(1, task.n_positions + 1))
    from scenarios.data import source as datasource

    return datasource.positions(data, task.name)


def split(demos: list[Demonstration] | dict[int, Demonstration], demo: int, protocol: str
          ) -> tuple[list[Demonstration], Demonstration]:
    """(training set, test demonstration) of demonstration ``demo`` (1-based) of one position under
    ``protocol`` (``test1`` or ``test2``; a list is numbered from 1, a dict by its keys).

    Test 3 needs the other positions too: :func:`episode_split`.
    """
    numbered = demos if isinstance(demos, dict) else dict(enumerate(demos, start=1))
    if demo not in numbered:
        raise EpisodeSpecError(f"demonstration {demo} is out of range: choose one of {', '.join(map(str, numbered))}")
    test = numbered[demo]
    if protocol == "test1":
        return list(numbered.values()), test
    if protocol == "test2":
        return [d for k, d in numbered.items() if k != demo], test
    raise EpisodeSpecError(f"split: protocol {protocol!r} is not test1 or test2 (test3: episode_split)")


def episode_split(task: Task, position: int, demo: int, protocol: str, seed: int, data: str | None = None
                  ) -> tuple[list[Demonstration], Demonstration]:
    """(training set, test demonstration) of one episode under any protocol.

    Test 3 trains on every demonstration of every other position (in position order).
    """
    numbered = numbered_demos(task, position, seed, data)
    if protocol != "test3":
        return split(numbered, demo, protocol)
    train = [d for p in all_positions(task, data) if p != int(position)
             for d in numbered_demos(task, p, seed, data).values()]
    return train, numbered[demo]


def known_frames(task: Task, test: Demonstration, *, true_frames: bool = False) -> dict[str, Frame]:
    """The frames known at prediction time (the seats) of the test demonstration.

    With ``true_frames`` every frame of the test demonstration (the ceiling of a
    method's retrieval: what it would do if it inferred the task frames exactly).
    """
    if true_frames:
        return dict(test.frames)
    names = getattr(task, "known_frames", KNOWN_FRAMES)
    return {n: test.frames[n] for n in names if n in test.frames}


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


def fit_and_predict(task: str | Task, position: int, demo: int, method: str, protocol: str,
                    seed: int, data: str | None = None) -> MethodOutcome:
    """Generate, split, fit and predict one episode (no physics).

    A method error (its exception or an invalid prediction) is returned in
    :attr:`MethodOutcome.failure`; bad episode numbers or an unknown method raise.
    """
    t = resolve_task(task)
    check_episode(t, position, demo, protocol, data)
    method = check_method(method)
    train, test = episode_split(t, position, demo, protocol, seed, data)
    try:
        bound = make_method(method, t, seed=episode_seed(seed, t.name, position, demo, protocol, method))
    except TPInferError:
        raise
    except Exception as exc:  # a user class whose constructor has a bug
        return MethodOutcome(train, test, None, failure=_reason("method construction failed", exc))
    t0 = time.perf_counter()
    try:
        bound.fit(train)
    except Exception as exc:
        return MethodOutcome(train, test, None, failure=_reason("method fit failed", exc), method=bound)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        pred = bound.predict(test, known_frames(t, test, true_frames=bound.true_frames))
    except Exception as exc:
        return MethodOutcome(train, test, None, fit_s, failure=_reason("method predict failed", exc), method=bound)
    return MethodOutcome(train, test, pred, fit_s, time.perf_counter() - t0, method=bound)


def unseen_relations(prediction: Prediction) -> list[list[str]] | None:
    """The frame pairs a prediction reports as sitting as no training demonstration showed
    (``info["frame_relations"]`` of a TP method); None for a method that reports none."""
    rels = (prediction.info or {}).get("frame_relations")
    if not isinstance(rels, list):
        return None
    return [[str(n) for n in r["frames"]] for r in rels if isinstance(r, dict) and r.get("unseen")]


def scores(task: Task, test: Demonstration, robot: np.ndarray) -> dict[str, float | None]:
    """The thesis' metrics of a robot trajectory against the test demonstration's.

    ``task_error_m``: distance at the task point, in [m]; ``rmse_m``:
    trajectory RMSE, in [m]; ``jerk``: the RMS jerk of :func:`tpinfer.metrics.jerk`
    over the robot's real duration, in [m/s^3].
    """
    from tpinfer import metrics

    idx = task.task_point(test)
    out: dict[str, float | None] = {
        "task_error_m": None if idx is None else float(metrics.task_point_error(robot, test.robot, int(idx))),
        "rmse_m": float(metrics.rmse(robot, test.robot)),
        "jerk": float(metrics.jerk(robot, robot_duration(test))[1]),
    }
    return {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}


def jerk_profile(robot: np.ndarray, demo: Demonstration) -> np.ndarray:
    """The (T - 3,) jerk magnitude profile in [m/s^3] of a robot trajectory played over ``demo``'s
    robot duration (Fig 6.6)."""
    from tpinfer import metrics

    return np.asarray(metrics.jerk(robot, robot_duration(demo))[0], dtype=np.float64)


def run_episode(
    task: str | Task,
    position: int,
    demo: int,
    method: str,
    protocol: str,
    seed: int,
    *,
    video: str | None = None,
    observers: tuple = (),
    data: str | None = None,
    setups: str | None = None,
    vary: str | None = None,
    observe: float | None = None,
    replan_hz: float | None = None,
) -> EpisodeRecord:
    """One physical episode of the protocol -> its :class:`~scenarios.record.EpisodeRecord`.

    Args:
        task: task name (or instance).
        position: setup number, 1-based.
        demo: demonstration number, 1-based (the test demonstration).
        method: a built-in method name or ``module:Class``.
        protocol: ``"test1"`` or ``"test2"``.
        seed: the sweep seed; the demonstrations' and the episode's own seeds
            are derived from it (:func:`demos_seed`, :func:`episode_seed`), so
            ``run`` and ``eval`` with the same seed give the same episode.
        video: optional MP4 path; the episode is rendered into it (the record's
            ``video`` names it only when it was written).
        observers: extra ``(callback(episode), rate_hz)`` pairs called during the
            physics (the interactive viewer).
        data: an npz data file or folder to take the demonstrations from
            (:mod:`scenarios.datasource`) instead of the generator; the record's ``data``.
        setups: a JSON file of the user's table layouts (:func:`scenarios.setups.load_setups`):
            the generator demonstrates the task on those; the record's ``setups``.
        vary: ``"NAME=VALUE"``: the generator's human variability with one field changed
            (:func:`variability_setting`); the record's ``vary``.
        observe: the fraction of the human movement's duration the method sees
            before it predicts, in (0, 1]; None or 1.0: the whole movement, then the
            robot (the thesis' protocol, unchanged). Below 1 the robot starts while
            the human finishes (:mod:`scenarios.online`); the record's ``observe``.
        replan_hz: with ``observe`` < 1, predict again at this rate [Hz] while the
            human moves, each new plan blended in smoothly (:func:`scenarios.online.replanned`).
    """
    t_start = time.perf_counter()
    observe = check_observe(observe, replan_hz)
    t = resolve_task(task, setups, vary)
    ep_seed = episode_seed(seed, t.name, position, demo, protocol, method)
    rec = EpisodeRecord(task=t.name, position=int(position), demo=int(demo), method=str(method),
                        protocol=protocol, seed=int(seed), episode_seed=ep_seed, data=data, setups=setups,
                        vary=vary, observe=observe, replan_hz=replan_hz)
    if observe is not None and observe < 1.0:
        from scenarios.episode.online import observe_episode

        rec = rec.update(**observe_episode(t, position, demo, method, protocol, seed, observe, replan_hz,
                                           data=data, video=video, observers=observers))
        return rec.update(wall_time_s=time.perf_counter() - t_start)
    p = fit_and_predict(t, position, demo, method, protocol, seed, data)
    rec = rec.update(method_fit_s=p.fit_s, method_predict_s=p.predict_s)
    if p.prediction is not None:
        known = known_frames(t, p.test, true_frames=bool(p.method and p.method.true_frames))
        rec = rec.update(frame_errors=frame_errors(p.prediction.frames, p.test, known),
                         unseen_frame_relations=unseen_relations(p.prediction),
                         **scores(t, p.test, p.prediction.robot),
                         **simulate(t, p.test, p.prediction.robot, p.prediction.gripper, ep_seed, video=video,
                                  observers=observers))
    else:
        rec = rec.update(failure=p.failure)
    return rec.update(wall_time_s=time.perf_counter() - t_start)


def simulate(
    task: Task,
    demo: Demonstration,
    robot: np.ndarray,
    gripper: np.ndarray,
    seed: int,
    *,
    video: str | None = None,
    observers: tuple = (),
) -> dict[str, Any]:
    """Execute a robot trajectory (T, 3) and gripper schedule (T,) in the demonstration's scene.

    Runs :func:`scenarios.execution.execute_trajectory` (scene, human replay,
    the Jaco tracking the plan, the task's predicates) and returns the
    physical fields of an :class:`~scenarios.record.EpisodeRecord`:
    ``success``, ``predicates``, ``failure``, ``sim_time_s``, ``warnings``,
    ``physics_steps``, ``tracking_rmse_m``, ``video``. A planning error of the
    task (a bad trajectory, an unreachable target) becomes a failure; a
    :class:`sim.errors.SimError` (e.g. a video file that cannot be written)
    propagates.
    """
    from scenarios.episode.execute import execute_trajectory

    robot = np.asarray(robot, dtype=np.float64)
    gripper = np.asarray(gripper, dtype=np.float64)
    try:
        ep = execute_trajectory(task, demo, robot, gripper, seed=int(seed), video=video, observers=observers)
    except TPInferError as exc:
        return {"success": False, "failure": _reason("planning failed", exc)}
    plan_times = np.linspace(0.0, robot_duration(demo), robot.shape[0])
    return physical_fields(ep, demo, plan_times, robot, video)


def physical_fields(ep: Any, demo: Demonstration, plan_times: np.ndarray, plan_points: np.ndarray,
                    video: str | None) -> dict[str, Any]:
    """The physical fields of a record from a :class:`sim.types.EpisodeResult` (see :func:`simulate`),
    with the safety predicate and the fluency of :func:`fluency_fields`."""
    preds = {str(k): bool(v) for k, v in dict(ep.predicates).items()}
    info = dict(getattr(ep, "info", {}) or {})
    if "human_contact_s" in info:  # the episode measured the human-robot distance (sim.safety)
        preds[SAFETY_PREDICATE] = info["human_contact_s"] is None
    return {
        "success": bool(ep.success) and ep.failure is None and preds.get(SAFETY_PREDICATE, True),
        "predicates": preds,
        "failure": ep.failure,
        "sim_time_s": float(ep.sim_time_s),
        "warnings": int(ep.warnings),
        "physics_steps": int(ep.physics_steps),
        "tracking_rmse_m": _tracking_rmse(plan_times, plan_points, ep),
        "video": video,
        **fluency_fields(info, demo),
    }


#: The predicate every protocol episode adds to its task's (``sim.safety.PREDICATE``).
SAFETY_PREDICATE = "no_contact_with_human"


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
    robot and human geoms over the episode, in [m] (``sim.safety``, capped at 1 m).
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
    }


def check_observe(observe: float | None, replan_hz: float | None = None) -> float | None:
    """``observe`` as a float in (0, 1] (None stays None); ``replan_hz`` must be None or > 0.

    Raises:
        EpisodeSpecError: a fraction outside (0, 1] or a replanning rate <= 0.
    """
    if replan_hz is not None and not (isinstance(replan_hz, int | float) and math.isfinite(replan_hz)
                                      and replan_hz > 0):
        raise EpisodeSpecError(f"--replan-hz {replan_hz!r}: give a rate > 0 in Hz (e.g. 5)")
    if observe is None:
        return None
    try:
        f = float(observe)
    except (TypeError, ValueError):
        raise EpisodeSpecError(f"--observe {observe!r}: give a fraction in (0, 1], e.g. 0.7") from None
    if not (math.isfinite(f) and 0.0 < f <= 1.0):
        raise EpisodeSpecError(f"--observe {observe!r}: the observed fraction must lie in (0, 1] (1: the whole "
                               "movement, the thesis' protocol)")
    return f


def execute_episode(task: str | Task, position: int, demo: int, robot: np.ndarray, gripper: np.ndarray,
                    seed: int, *, trajectory: str | None = None, video: str | None = None) -> EpisodeRecord:
    """A given robot trajectory (T, 3) and gripper (T,) executed in a demonstration's scene -> its record.

    The demonstration is demonstration ``demo`` of ``position`` in a sweep of
    seed ``seed``; the thesis' metrics compare the trajectory (resampled to
    the demonstration's T) with the demonstration's own. ``method`` is
    ``"trajectory"``, ``protocol`` None and ``trajectory`` names the file.
    """
    from tpinfer import resample

    t0 = time.perf_counter()
    t = resolve_task(task)
    check_episode(t, position, demo, PROTOCOLS[0])
    test = demonstrations(t, position, seed)[demo - 1]
    ep_seed = stable_seed("execute", seed, t.name, position, demo)
    rec = EpisodeRecord(task=t.name, position=int(position), demo=int(demo), method="trajectory", protocol=None,
                        seed=int(seed), episode_seed=ep_seed, trajectory=trajectory)
    robot = np.asarray(robot, dtype=np.float64)
    on_demo = robot if robot.shape[0] == test.steps else resample(robot, test.steps)
    rec = rec.update(**scores(t, test, on_demo), **simulate(t, test, robot, gripper, ep_seed, video=video))
    return rec.update(wall_time_s=time.perf_counter() - t0)


def generate_task_demos(task, positions: Iterable[int] | None = None, seed: int = 0) -> list[Demonstration]:
    """The demonstrations of ``task`` (a name or a Task) at ``positions`` (default all), for sweep seed ``seed``.

    The same demonstrations the evaluation uses (``scenarios.protocol``: one
    generator per position, seeded from (seed, task, position)), so a file
    written from this and an episode of ``tpinfer-sim run`` agree.
    """
    t = resolve_task(task)
    pos = range(1, t.n_positions + 1) if positions is None else [int(p) for p in positions]
    demos: list[Demonstration] = []
    for p in pos:
        demos.extend(demonstrations(t, p, int(seed)))
    return demos


def robot_duration(demo: Demonstration) -> float:
    """Real duration of the robot's movement in [s] (:func:`scenarios.instance.robot_duration`)."""
    from scenarios.layout.instance import robot_duration as duration

    return duration(demo)


def _tracking_rmse(plan_times: np.ndarray, plan_points: np.ndarray, ep: Any) -> float | None:
    """RMSE in [m] between the executed tracked point and the plan, at the executed times."""
    ee = np.asarray(getattr(ep, "ee_trajectory", np.zeros((0, 3))), dtype=np.float64)
    times = np.asarray(getattr(ep, "ee_times", np.zeros(0)), dtype=np.float64)
    if ee.ndim != 2 or ee.shape[0] < 2 or times.shape != (ee.shape[0],):
        return None
    pts, pt = plan_points, plan_times
    ref = np.stack([np.interp(times, pt, pts[:, d]) for d in range(pts.shape[1])], axis=1)
    val = float(np.sqrt(np.mean(np.sum((ee - ref) ** 2, axis=1))))
    return val if math.isfinite(val) else None


def _reason(what: str, exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{what}: {type(exc).__name__}{': ' + msg if msg else ''}"[:300]
