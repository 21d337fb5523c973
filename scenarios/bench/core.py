"""Bench part of the inference core: TPInference fit/predict, vectorised vs per-step retrieval.

Data: 9 synthetic demonstrations x 200 steps x D = 3, human model over
("human", "object"), robot model over ("robot", "object") (2 frames each), as
in the thesis. BLAS is pinned to one thread (threadpoolctl).
"""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from scenarios.bench.run import median_ms
from tpinfer import Demonstration, Frame, TPInference
from tpinfer.task_driven import TaskDrivenModel
from tpinfer.tp_inference import retrieve


def _demos(rng: np.random.Generator, n: int = 9, steps: int = 200) -> list[Demonstration]:
    t = np.linspace(0.0, 1.0, steps)
    a = (0.5 - 0.5 * np.cos(np.pi * t))[:, None]
    local = np.stack([0.3 * np.sin(np.pi * t), 0.2 * np.sin(2 * np.pi * t), 0.15 * t**2], axis=1)
    out = []
    for _ in range(n):
        fr = {k: Frame.from_yaw(rng.uniform(-0.5, 0.5), rng.normal(scale=0.3, size=3)) for k in ("human", "object",
                                                                                                  "robot")}
        human = (1 - a) * fr["human"].apply(local) + a * fr["object"].apply(local + 0.05)
        robot = (1 - a) * fr["robot"].apply(local) + a * fr["object"].apply(0.5 * local)
        out.append(Demonstration(human + rng.normal(scale=0.005, size=human.shape),
                                 robot + rng.normal(scale=0.005, size=robot.shape), fr))
    return out


def retrieve_loop(model: TaskDrivenModel, frames: dict[str, Frame]) -> tuple[np.ndarray, np.ndarray]:
    """The same retrieval as :func:`tpinfer.tp_inference.retrieve`, one time step at a time (eq 3.3-3.6)."""
    T, D = model.means_.shape[1:]
    mean = np.empty((T, D))
    cov = np.empty((T, D, D))
    for t in range(T):
        prec_sum = np.zeros((D, D))
        info = np.zeros(D)
        for f, name in enumerate(model.frame_names_):
            A, b = frames[name].A, frames[name].b
            mu = A @ model.means_[f, t] + b  # eq 3.3
            sigma = A @ model.covs_[f, t] @ A.T  # eq 3.4
            prec = np.linalg.inv(sigma)
            prec_sum += prec
            info += prec @ mu
        cov[t] = np.linalg.inv(prec_sum)  # eq 3.6
        mean[t] = cov[t] @ info  # eq 3.5
    return mean, cov


def bench_core(quick: bool = False) -> dict[str, float]:
    """``tp_fit_ms``, ``tp_predict_ms`` and the retrieval loop/vectorised figures, medians in [ms]."""
    rng = np.random.default_rng(0)
    demos = _demos(rng)
    train, test = demos, demos[-1]  # Test 1: all 9 in training, retrieve one of them
    known = {"robot": test.frames["robot"]}
    reps = 20 if quick else 200
    with threadpool_limits(limits=1):
        model = TPInference().fit(train)
        fit_ms = median_ms(lambda: TPInference().fit(train), repeats=max(5, reps // 10))
        predict_ms = median_ms(lambda: model.predict(test.human, known_frames=known), repeats=reps)
        frames = model.predict(test.human, known_frames=known).frames
        rm = model.robot_model_
        vec_ms = median_ms(lambda: retrieve(rm, frames), repeats=reps)
        loop_ms = median_ms(lambda: retrieve_loop(rm, frames), repeats=max(5, reps // 10))
        m1, c1 = retrieve(rm, frames)
        m2, c2 = retrieve_loop(rm, frames)
        if not (np.allclose(m1, m2, atol=1e-10) and np.allclose(c1, c2, atol=1e-12)):
            raise RuntimeError("bench_core: the vectorised and per-step retrievals disagree")
    return {
        "tp_fit_ms": fit_ms,
        "tp_predict_ms": predict_ms,
        "tp_retrieval_vectorised_ms": vec_ms,
        "tp_retrieval_loop_ms": loop_ms,
        "tp_retrieval_speedup": loop_ms / vec_ms,
    }
