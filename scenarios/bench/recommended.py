"""Bench part of the recommended method (issue 24 item 5): its fit from 8, 36 and 81 demonstrations, its predict.

Data: a simulator task's generated demonstrations (T = 200), Tower, the task whose frames the recommended
preset infers by the likelihood (the slowest estimator): Test 2 of seed 0, position 2, demonstration 1 (8
training demonstrations); Test 3 of the same (the 36 of the four other positions); and 81 of those four
positions (seeds 0 and 1, and the first position of seed 2): a Test 3 training set of nine layouts' size. The
preset is built as an episode builds it (``make_method("tp-auto-rec", task)``: the task's facts, the registry's
parameters); ``*_all_folds`` keys refit with ``loo_folds=None`` (every training demonstration held out once),
whatever the preset says.

Keys (medians; fits in [s], predictions in [ms]): ``recommended_fit_s_n8``, ``recommended_fit_s_n36``,
``recommended_fit_s_n81`` (and ``..._all_folds``); ``recommended_predict_ms`` (the whole movement, Test 2's
model), ``recommended_partial_predict_ms`` (the first 70 % of the human movement sampled at 100 Hz, as an
online episode observes it, ``phase="auto"`` and ``sample_dt``), ``recommended_predict_2d_ms`` (the preset's
estimator with its settings but the planar axis, on 2-D data, :func:`demos_2d`); ``recommended_predict_ms_<task>``
and ``recommended_partial_predict_ms_<task>`` of Cuppile and Drink (the match, the cup's yaw held);
``recommended_predict_ms_reconciled_<task>`` (Tower, Cuppile: Test 3 of position 1, whose robot's cup stands where
no training layout had it, so that the robot model's unseen pairs are reconciled; ``recommended_reconciled_<task>``
1 where they were); ``recommended_frame_fit_likelihood`` (1: the Tower model's estimator is the likelihood);
``recommended_kernels_compiled`` (0: built without a C compiler, :mod:`tpinfer.kernels`). BLAS is pinned to
one thread (threadpoolctl).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from scenarios.bench.run import median_ms
from scenarios.episode.online import human_prefix
from scenarios.episode.split import episode_split, known_frames, numbered_demos
from scenarios.methods import PARTIAL_RATE_HZ, make_method
from scenarios.tasks import get_task
from tpinfer import Demonstration, Frame, kernels

#: The episode whose data the bench uses (Test 2 and Test 3 of it), and the fraction of the movement observed.
SEED, POSITION, DEMO, OBSERVED = 0, 2, 1, 0.7
#: The Test 3 position whose robot's cup no training layout had where it stands (the reconciled predictions).
RECONCILED_POSITION = 1


def training_sets(task_name: str = "tower") -> tuple[object, dict[str, tuple[list[Demonstration], Demonstration]]]:
    """The task and ``{"n8": (train, test), "n36": ..., "n81": ...}`` (module docstring)."""
    task = get_task(task_name)
    n8 = episode_split(task, POSITION, DEMO, "test2", SEED)
    n36 = episode_split(task, POSITION, DEMO, "test3", SEED)
    others = [p for p in range(1, task.n_positions + 1) if p != POSITION]
    more = [d for p in others for d in numbered_demos(task, p, SEED + 1).values()]
    more += list(numbered_demos(task, others[0], SEED + 2).values())
    return task, {"n8": n8, "n36": n36, "n81": ((n36[0] + more)[:81], n36[1])}


def demos_2d(rng: np.random.Generator, n: int = 9, steps: int = 200, warp: float = 0.15) -> list[Demonstration]:
    """``n`` 2-D demonstrations with a human, a robot and an object frame (yaw + position), in [m]: the human
    moves from its own frame to the object (a blend of one local shape seen from both, 2 mm noise), the robot
    likewise, each at a time warp of its own (as recorded 2-D data sets are)."""
    s = np.linspace(0.0, 1.0, steps)
    out = []
    for _ in range(n):
        fr = {"human": Frame.from_yaw(rng.uniform(-0.3, 0.3), [0.0, -0.4] + rng.normal(scale=0.02, size=2), dim=2),
              "robot": Frame.from_yaw(np.pi + rng.uniform(-0.3, 0.3), [0.0, 0.4] + rng.normal(scale=0.02, size=2),
                                      dim=2),
              "object": Frame.from_yaw(rng.uniform(-0.6, 0.6), rng.uniform(-0.2, 0.2, 2), dim=2)}
        u = s + warp * rng.uniform(-1.0, 1.0) * np.sin(np.pi * s)
        a = (0.5 - 0.5 * np.cos(np.pi * u))[:, None]
        local = np.stack([0.2 * np.sin(np.pi * u), 0.1 * np.sin(2 * np.pi * u)], axis=1)
        human = (1 - a) * fr["human"].apply(local) + a * fr["object"].apply(local + 0.03)
        robot = (1 - a) * fr["robot"].apply(local) + a * fr["object"].apply(0.5 * local)
        out.append(Demonstration(human + rng.normal(scale=0.002, size=human.shape),
                                 robot + rng.normal(scale=0.002, size=robot.shape), fr, duration=3.0))
    return out


def median_s(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls, in [s] (no warm-up: a fit is long)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def predict_calls(task_name: str) -> tuple[Callable[[], object], Callable[[], object], object]:
    """(predict from the whole movement, predict from its first 70 %, the fitted model) of Test 2's model."""
    task, sets = training_sets(task_name) if task_name == "tower" else (get_task(task_name), None)
    train, test = sets["n8"] if sets else episode_split(task, POSITION, DEMO, "test2", SEED)
    model = make_method("tp-auto-rec", task).model.fit(train)
    known = known_frames(task, test)
    prefix = human_prefix(test, OBSERVED * float(test.duration), PARTIAL_RATE_HZ)
    dt = 1.0 / PARTIAL_RATE_HZ
    return (lambda: model.predict(test.human, known),
            lambda: model.predict(prefix, known, phase="auto", sample_dt=dt), model)


def reconciled_call(task_name: str) -> tuple[Callable[[], object], bool]:
    """(predict, whether it reconciles) of Test 3's model on position 1 (:data:`RECONCILED_POSITION`), whose robot's
    cup stands where no training layout had it: the robot model's unseen pairs reconciled (``unseen_relations``)."""
    task = get_task(task_name)
    train, test = episode_split(task, RECONCILED_POSITION, DEMO, "test3", SEED)
    model = make_method("tp-auto-rec", task).model.fit(train)
    known = known_frames(task, test)
    return (lambda: model.predict(test.human, known)), bool(model.predict(test.human, known).info.get("reconciled"))


def predict_2d_call() -> Callable[[], object]:
    """Predict of the preset's estimator on 2-D data (its settings but ``planar_axis``, which has no meaning in 2-D)."""
    preset = make_method("tp-auto-rec").model
    params = {**preset.get_params(), "planar_axis": None, "held_yaw": None, "human_frames": ("human", "object"),
              "robot_frames": ("robot", "object"), "loo_known": ("human", "robot")}
    demos = demos_2d(np.random.default_rng(0))
    train, test = demos[:8], demos[8]
    model = type(preset)(**params).fit(train)
    known = {k: test.frames[k] for k in ("human", "robot")}
    return lambda: model.predict(test.human, known)


def bench_recommended(quick: bool = False) -> dict[str, float]:
    """The ``recommended_*`` figures (module docstring)."""
    reps = 20 if quick else 200
    out: dict[str, float] = {}
    task, sets = training_sets("tower")
    with threadpool_limits(limits=1):
        for key, (train, _) in sets.items():
            repeats = (2 if quick else 5) if key == "n8" else (1 if quick else 3)
            out[f"recommended_fit_s_{key}"] = median_s(lambda tr=train: make_method("tp-auto-rec", task).model.fit(tr),
                                                       repeats)
            if key != "n8":
                out[f"recommended_fit_s_{key}_all_folds"] = median_s(
                    lambda tr=train: make_method("tp-auto-rec(loo_folds=None)", task).model.fit(tr), repeats)
        full, partial, model = predict_calls("tower")
        out["recommended_predict_ms"] = median_ms(full, repeats=reps)
        out["recommended_partial_predict_ms"] = median_ms(partial, repeats=reps)
        out["recommended_frame_fit_likelihood"] = float(model.frame_fit_ == "likelihood")
        out["recommended_predict_2d_ms"] = median_ms(predict_2d_call(), repeats=reps)
        for name in ("cuppile", "drink"):
            full, partial, _ = predict_calls(name)
            out[f"recommended_predict_ms_{name}"] = median_ms(full, repeats=reps)
            out[f"recommended_partial_predict_ms_{name}"] = median_ms(partial, repeats=reps)
        for name in ("tower", "cuppile"):
            call, reconciled = reconciled_call(name)
            out[f"recommended_predict_ms_reconciled_{name}"] = median_ms(call, repeats=reps)
            out[f"recommended_reconciled_{name}"] = float(reconciled)
    out["recommended_kernels_compiled"] = float(kernels.available())
    return out


__all__ = ["bench_recommended", "demos_2d", "predict_2d_call", "predict_calls", "reconciled_call", "training_sets"]
