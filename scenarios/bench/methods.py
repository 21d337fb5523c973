"""Bench part of the benchmark methods: interaction ProMP (K = 1, K = 2, partial), DMP-IP, TP-GMM and TP-EM.

Data: 9 synthetic interactions x 200 steps x D = 3 (a human reach to a random
goal, the robot's reach to a point linearly related to it). BLAS is pinned to
one thread (threadpoolctl). ``promp_eq42_predict_ms`` times the textbook form
of eq 4.2 (inverting the 600 x 600 matrix ``Σ_D + H Σ_w Hᵀ``) on the same
model, as the baseline of ``promp_small_form_speedup``. ``dmp_fit_ms`` is a
fit with the DMP roll-out map already cached (as in a sweep), ``dmp_fit_cold_ms``
one that builds it.
"""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from scenarios.bench.run import median_ms
from tpinfer import (
    TPGMM,
    Demonstration,
    DMPInteractionPrimitive,
    Frame,
    InteractionProMP,
    TPInference,
    TPInferenceEM,
    tp_em,
)
from tpinfer.dmp_ip import clear_rollout_cache


def synthetic_demos(
    rng: np.random.Generator, n: int = 9, steps: int = 200, pattern: int | None = None
) -> list[Demonstration]:
    """``n`` synthetic interactions of ``steps`` steps, D = 3, in [m] (the bench and accuracy scripts' data).

    The human makes a minimum-jerk reach from about (0.4, 0.3, 0.1) to a random
    goal; the robot reaches a point related to that goal, with a 0.1 m vertical
    arc. ``pattern`` 0: robot goal = human goal + 0.1 m per coordinate; pattern 1
    (a second interaction pattern, for mixtures): the human goal moves 0.4 m
    along x and the robot goal is ``0.3 - 1.5 (g - mean(g))`` per coordinate;
    None alternates the two. 2 mm Gaussian noise on both
    trajectories; the gripper closes after half the movement; one frame,
    ``"human"``, at the start.
    """
    s = np.linspace(0.0, 1.0, steps)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    out = []
    for i in range(n):
        p = i % 2 if pattern is None else pattern
        start = np.array([0.4, 0.3, 0.1]) + 0.01 * rng.standard_normal(3)
        goal = np.array([0.1, -0.2, 0.1]) + 0.05 * rng.standard_normal(3) + np.array([0.4 * p, 0.0, 0.0])
        human = start + mj[:, None] * (goal - start)
        r_goal = goal + 0.1 if p == 0 else np.array([0.3, 0.3, 0.3]) - 1.5 * (goal - goal.mean())
        robot = mj[:, None] * r_goal + np.sin(np.pi * s)[:, None] * np.array([0.0, 0.0, 0.1])
        noise = rng.normal(scale=0.002, size=(2, steps, 3))
        out.append(Demonstration(human + noise[0], robot + noise[1], {"human": Frame(np.eye(3), start)},
                                 (s > 0.5).astype(float)))
    return out


def tp_demos(rng: np.random.Generator, n: int = 9, steps: int = 200) -> list[Demonstration]:
    """:func:`frame_demos` without time warps (the TP-GMM bench data)."""
    return frame_demos(rng, n, steps, warp=0.0)


def frame_demos(rng: np.random.Generator, n: int = 9, steps: int = 200, warp: float = 0.15,
                object_at: tuple[float, float, float] | None = None) -> list[Demonstration]:
    """``n`` demonstrations with a human, a robot and an object frame (yaw + position), D = 3, in [m].

    The human moves from its own frame to the object (a cosine blend of one local
    shape seen from both), at a time warp of its own (±``warp`` of the phase), with
    5 mm noise; the robot likewise towards the object; the TP-EM bench data. With
    ``object_at`` the object stands at that point of the robot frame (2 mm jitter), with
    its yaw, in every demonstration: Test 3's robot and robot cup, a pair training never moves apart.
    """
    s = np.linspace(0.0, 1.0, steps)
    out = []
    for _ in range(n):
        fr = {k: Frame.from_yaw(rng.uniform(-0.5, 0.5), rng.normal(scale=0.3, size=3)) for k in ("human", "object",
                                                                                                  "robot")}
        if object_at is not None:
            at = np.asarray(object_at) + rng.normal(scale=0.002, size=3)
            fr["object"] = Frame(fr["robot"].A, fr["robot"].apply(at))
        u = s + warp * rng.uniform(-1.0, 1.0) * np.sin(np.pi * s)
        a = (0.5 - 0.5 * np.cos(np.pi * u))[:, None]
        local = np.stack([0.3 * np.sin(np.pi * u), 0.2 * np.sin(2 * np.pi * u), 0.15 * u**2], axis=1)
        human = (1 - a) * fr["human"].apply(local) + a * fr["object"].apply(local + 0.05)
        robot = (1 - a) * fr["robot"].apply(local) + a * fr["object"].apply(0.5 * local)
        out.append(Demonstration(human + rng.normal(scale=0.005, size=human.shape),
                                 robot + rng.normal(scale=0.005, size=robot.shape), fr))
    return out


def bench_tp_gmm(quick: bool = False) -> dict[str, float]:
    """``tp_gmm_fit_ms`` (K chosen on the data), ``tp_gmm_fit_fixed_k_ms`` and ``tp_gmm_predict_ms``, medians [ms].

    9 demonstrations x 200 steps, Test 1 (retrieve one of them), the seats known
    and the object frame inferred; ``tp_gmm_k`` is the K chosen.
    """
    demos = tp_demos(np.random.default_rng(0))
    test = demos[-1]
    known = {"human": test.frames["human"], "robot": test.frames["robot"]}
    reps = 20 if quick else 300
    model = TPGMM(planar_axis="z").fit(demos)
    k = model.n_components_
    return {
        "tp_gmm_fit_ms": median_ms(lambda: TPGMM(planar_axis="z").fit(demos), repeats=3 if quick else 5, warmup=1),
        "tp_gmm_fit_fixed_k_ms": median_ms(lambda: TPGMM(planar_axis="z", n_components=k).fit(demos),
                                           repeats=3 if quick else 10, warmup=1),
        "tp_gmm_predict_ms": median_ms(lambda: model.predict(test.human, known_frames=known), repeats=reps),
        "tp_gmm_partial_predict_ms": median_ms(  # the first 70 %, phase estimated
            lambda: model.predict(test.human[:140], known_frames=known, phase="auto"), repeats=reps),
        "tp_gmm_k": float(k),
    }


def bench_tp_em(quick: bool = False) -> dict[str, float]:
    """``tp_em_*``, ``tp_ml_*``, ``tp_auto_*`` (fit, predict) and the tp-planar baseline on the same data
    (9 demos, T = 200); ``tp_auto_fit_ms`` includes its leave-one-out choice of the estimator.

    All as registered (yaw-only frames, λ by leave-one-out); ``tp_em_over_planar_predict``
    and ``tp_ml_over_planar_predict`` are ratios of predict medians measured in the same run.
    """
    demos = frame_demos(np.random.default_rng(1), n=10)
    train, test = demos[:9], demos[9]
    known = {k: test.frames[k] for k in ("human", "robot")}
    reps = 20 if quick else 300
    out = {}
    with threadpool_limits(limits=1):
        for key, cls, kw in (("tp_em", TPInferenceEM, {}), ("tp_planar", TPInference, {}),
                             ("tp_ml", TPInferenceEM, {"frame_fit": "likelihood"}),
                             ("tp_auto", TPInferenceEM, {"frame_fit": "auto", "reg_score": "frames"})):
            model = cls(planar_axis="z", reg="auto", **kw).fit(train)
            out[f"{key}_fit_ms"] = median_ms(lambda c=cls, k=kw: c(planar_axis="z", reg="auto", **k).fit(train),
                                             repeats=max(3, reps // 30))
            out[f"{key}_predict_ms"] = median_ms(lambda m=model: m.predict(test.human, known_frames=known),
                                                 repeats=reps)
        model_em = TPInferenceEM(planar_axis="z", reg="auto").fit(train)
        em = model_em.predict(test.human, known_frames=known)
        out["tp_em_iterations"] = float(em.info["frames"]["object"]["em"]["iterations"])
        out["tp_em_loop_compiled"] = float(tp_em.em_kernel is not None)  # 0: built without a C compiler
        # what an online episode calls: the first 70 % of the movement, phase estimated (tp-planar's partial path)
        planar = TPInference(planar_axis="z", reg="auto").fit(train)
        prefix = test.human[:140]
        out["tp_partial_predict_ms"] = median_ms(
            lambda: planar.predict(prefix, known_frames=known, phase="auto"), repeats=reps)
        out["tp_em_partial_predict_ms"] = median_ms(
            lambda: model_em.predict(prefix, known_frames=known, phase="auto"), repeats=reps)
        out.update(bench_unseen_relation(reps))
    out["tp_em_over_planar_predict"] = out["tp_em_predict_ms"] / out["tp_planar_predict_ms"]
    out["tp_ml_over_planar_predict"] = out["tp_ml_predict_ms"] / out["tp_planar_predict_ms"]
    return out


def bench_unseen_relation(reps: int) -> dict[str, float]:
    """``tp_auto_rec_unseen_predict_ms``: ``tp-auto-rec``'s predict where its robot-model pair (robot,
    object) stands as training never had it (the object 0.5 m from its training spot relative to the
    robot), so that the pair is reconciled (``tp_auto_rec_reconciled`` 1), and ``tp-auto``'s on the same."""
    rng = np.random.default_rng(2)
    train = frame_demos(rng, object_at=(0.3, 0.2, 0.0))
    test = frame_demos(rng, n=1, object_at=(0.3, -0.3, 0.0))[0]
    known = {k: test.frames[k] for k in ("human", "robot")}
    out = {}
    for key, extra in (("tp_auto_rec_unseen", {"unseen_relations": "reconcile"}), ("tp_auto_unseen", {})):
        model = TPInferenceEM(planar_axis="z", reg="auto", frame_fit="auto", reg_score="frames", **extra).fit(train)
        out[f"{key}_predict_ms"] = median_ms(lambda m=model: m.predict(test.human, known_frames=known), repeats=reps)
        if extra:
            out["tp_auto_rec_reconciled"] = float(bool(model.predict(test.human, known_frames=known).info.get(
                "reconciled")))
    return out


def eq42_predict(model: InteractionProMP, human: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Robot mean and per-step covariance by eq 4.2 as written (observation-size inverse), K = 1."""
    T, D = human.shape
    phi = model.basis(np.linspace(0.0, 1.0, T))
    B = phi.shape[1]
    H = np.zeros((T * D, 2 * D * B))
    for d in range(D):
        H[d * T:(d + 1) * T, d * B:(d + 1) * B] = phi
    mu, sig = model.weight_mean_[0], model.weight_cov_[0]
    s_hw = H @ sig
    gain = np.linalg.solve(float(model.obs_noise) * np.eye(T * D) + s_hw @ H.T, s_hw).T  # Σ_w Hᵀ (Σ_D + H Σ_w Hᵀ)⁻¹
    post_mu = mu + gain @ (human.T.reshape(-1) - H @ mu)
    post_sig = sig - gain @ s_hw
    w_r = post_mu[D * B:].reshape(D, B)
    c_rr = post_sig[D * B:, D * B:].reshape(D, B, D, B)
    return phi @ w_r.T, np.einsum("tb,dbec,tc->tde", phi, c_rr, phi)


def bench_methods(quick: bool = False) -> dict[str, float]:
    """``promp_fit_ms``, ``promp_predict_ms``, ``dmp_fit_ms``, ``dmp_predict_ms`` and more, medians in [ms]."""
    rng = np.random.default_rng(0)
    train = synthetic_demos(rng, pattern=0)
    test = synthetic_demos(rng, n=1, pattern=0)[0]
    mixed = synthetic_demos(rng, n=18)
    reps = 20 if quick else 300
    few = max(5, reps // 10)
    partial = test.human[:100]
    partial70 = test.human[:140]
    with threadpool_limits(limits=1):
        model = InteractionProMP().fit(train)
        out = {
            "promp_fit_ms": median_ms(lambda: InteractionProMP().fit(train), repeats=few),
            "promp_predict_ms": median_ms(lambda: model.predict(test.human), repeats=reps),
            "promp_eq42_predict_ms": median_ms(lambda: eq42_predict(model, test.human), repeats=few),
            "promp_partial_auto_predict_ms": median_ms(lambda: model.predict(partial, phase="auto"), repeats=few),
            # what an online episode calls: the first 70 % of the movement at 100 Hz, phase estimated with velocity
            "promp_partial_predict_ms": median_ms(
                lambda: model.predict(partial70, phase="auto", sample_dt=0.01), repeats=reps),
        }
        m_big, c_big = eq42_predict(model, test.human)
        pred = model.predict(test.human)
        if not (np.allclose(pred.robot, m_big, atol=1e-8) and np.allclose(pred.robot_cov, c_big, atol=1e-10)):
            raise RuntimeError("bench_methods: the small-form and eq 4.2 ProMP predictions disagree")
        out["promp_small_form_speedup"] = out["promp_eq42_predict_ms"] / out["promp_predict_ms"]
        k2 = InteractionProMP(n_components=2, random_state=0).fit(mixed)
        out["promp_k2_fit_ms"] = median_ms(lambda: InteractionProMP(n_components=2, random_state=0).fit(mixed),
                                           repeats=max(3, reps // 30))
        out["promp_k2_predict_ms"] = median_ms(lambda: k2.predict(test.human), repeats=reps)
        out["dmp_fit_ms"] = median_ms(lambda: DMPInteractionPrimitive().fit(train), repeats=few)

        def cold_fit() -> None:
            clear_rollout_cache()  # the roll-out map is cached per parameter set and T
            DMPInteractionPrimitive().fit(train)

        out["dmp_fit_cold_ms"] = median_ms(cold_fit, repeats=max(3, reps // 30))
        dmp = DMPInteractionPrimitive().fit(train)
        out["dmp_predict_ms"] = median_ms(lambda: dmp.predict(test.human), repeats=reps)
        out["dmp_partial_predict_ms"] = median_ms(
            lambda: dmp.predict(partial70, phase="auto", sample_dt=0.01), repeats=reps)
        out.update(bench_tp_gmm(quick))
    out.update(bench_tp_em(quick))
    return out


__all__ = ["bench_methods", "bench_tp_em", "bench_tp_gmm", "eq42_predict", "frame_demos", "synthetic_demos", "tp_demos"]
