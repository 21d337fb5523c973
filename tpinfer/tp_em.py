"""TP-inference with EM re-weighting and DTW time alignment (thesis §6.5 and §7.1, future work).

The thesis' TP-inference (ch. 3) matches the human model to a new movement
once, step t to step t, with the fixed eq 3.2 weights. It fell short where the
demonstrations differ in length, shape and timing (§6.5): a differently timed
movement pairs the model's steps with the wrong observed points, and a part of
the movement that does not look like the model (an overshoot, a detour) pulls
the match with its full weight. §7.1 proposes EM "to optimize the task
parameters by re-adjusting the weights". This module does both:

**Time alignment.** The movement is first matched as in the thesis; the human
model's world mean under those frames (eq 3.3-3.6) is the reference, and
dynamic time warping (the C implementation ``dtaidistance`` that
:mod:`tpinfer.phase` uses; a Sakoe-Chiba band of ``align_window`` · T steps, both
ends fixed) pairs every model step j with the observed points warped onto it;
their mean ``ȳ_j`` is the point step j is matched to from then on.

**EM re-weighting.** For one inferred frame f, with the eq 3.2 weighted local
means ``m_t`` (T points) and step weights ``w_t`` (Σ w_t = 1) of the model, the
aligned points ``y_t`` are explained by a mixture: with probability π an inlier
of step t, ``y_t ~ N(s A m_t + b, (κ / c_t) I)`` with ``c_t = T w_t`` (a step
the demonstrations agree on is a tight Gaussian, as eq 3.2 weighs it), else an
outlier, uniform over the bounding box of the observation (volume V). The
matched log-likelihood is

    L(A, b, s, κ, π) = Σ_t log( π N(y_t | s A m_t + b, κ/c_t I) + (1 - π) / V ).

E-step: the responsibilities ``r_t`` of the inlier component (the posterior that
observed point t is explained by the matched model). M-step: ``(A, b, s)`` by
the weighted Procrustes of eq 2.2-2.12 with the weights ``r_t c_t`` (the exact
maximiser of the expected complete log-likelihood for fixed κ; with a planar
axis the exact maximiser among rotations about that axis), then
``κ = Σ r_t c_t ||e_t||² / (D Σ r_t)`` (floored) and ``π = mean r_t`` (clipped to
:data:`PI_BOUNDS`), each a coordinate-wise maximiser, so L never decreases
(generalised EM). The start is the thesis' match (all ``r_t = 1``,
``κ = residual / D``); iterations stop when the frame moves less than ``tol_m``
[m] and ``tol_rad`` [rad] (bounded by ``max_iter``).

**The loop, compiled.** For a rotation about a planar axis (every task here) the iterations
run in ``tpinfer/em_kernel.c`` (built by ``setup.py``; :func:`em_match` ``kernel="auto"``), the
same steps in the same order as the Python loop :func:`_em_loop`, which stays the reference:
the two agree to rounding (tests/test_em_kernel.py; 1e-12 on the frames). Ten iterations of a
dozen numpy calls on 200-row arrays cost about 0.45 ms in Python, most of it per-call overhead,
and were a third of a prediction. Without a C compiler the install goes on without it and the
Python loop runs (``tpinfer-sim bench`` reports ``tp_em_loop_compiled``).

**Maximum-likelihood frames** (``frame_fit="likelihood"``, registered as ``tp-ml``):
after the same alignment, the frames are those that make the aligned movement most
likely under the human model's product of Gaussians (:mod:`tpinfer.tp_partial`, all
T steps), not the EM-refined match of each frame's own local means. Where that
matters (measured without physics, Test 2, development seeds 0-2, 135 episodes per
task; ``python studies/partial_accuracy/partial_accuracy.py --tasks tower,drink,cuppile
--methods tp-em,tp-ml --observe 1.0 --seeds 0,1,2``): on Tower, whose two-cup object frame the match turns
by more than 10° in 36 of 135 episodes, the median task-point error falls from 4.6 to
2.5 mm (90th percentile 9.7 to 5.3 mm; tp-em with Tower's cup frames in its human model
only); on Drink, where the match's eq 3.2 weights single out the few pouring steps that
fix the cup's position, it rises from 1.1 to 2.8 mm. No TP model gets Tower's frame per
cup (a part, rigidly linked to the object frame: :func:`scenarios.methods.registry.fact_params`):
under the likelihood three rigidly linked frames are determined only together.

**The estimator chosen from the training data** (``frame_fit="auto"``, registered as
``tp-auto`` with ``reg_score="frames"``): neither estimator is better on every task, and
which one a task needs is visible in its training demonstrations. Leave-one-out, each fold
scored by the distance between the robot retrieval under the inferred frames and the
retrieval under the held-out demonstration's true frames (the frame inference's own error;
scored against the held-out robot movement itself the two are not told apart, because that
movement's variability, common to both, dominates: the match then won all 90 fits on Tower).
``reg_score="frames"`` chooses λ by the same score, per estimator, and the estimators are
compared at their own λ; the match is kept unless the likelihood is better by more than one
standard error. Development seeds 0-1 (no physics,
``studies/partial_accuracy/partial_accuracy.py --methods tp-auto``): the likelihood chosen in
85 of 90 Tower fits (1.0 mm, against tp-ml's 2.4), the match in 87 of 90 Drink fits (1.2 mm);
Signature 1.4 mm; Cuppile, its cup's yaw held, 0.6 mm.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from dtaidistance import dtw_ndim

from tpinfer import kernels
from tpinfer.demonstration import resample_checked
from tpinfer.errors import ParameterError
from tpinfer.frames import Frame
from tpinfer.phase import phase_estimate, prefix_steps
from tpinfer.procrustes import ProcrustesResult, plane_singular_values
from tpinfer.retrieval import fuse
from tpinfer.task_driven import THESIS_REG
from tpinfer.tp_inference import PartialObservation, TPInference

try:  # the compiled planar EM loop (setup.py); without a C compiler the Python loop runs
    from tpinfer import em_kernel
except ImportError:  # pragma: no cover - depends on the install
    em_kernel = None

#: The inlier probability π is kept in this range (0.5: at least half the points are the model's).
PI_BOUNDS = (0.5, 0.999)
#: Start value of π.
PI_START = 0.9
#: κ is floored at this fraction of the observation's weighted variance (a noise-free match stays finite).
KAPPA_FLOOR = 1e-8


@dataclass(frozen=True)
class EMTrace:
    """How the EM of one frame went.

    Attributes:
        iterations: M-steps taken.
        converged: the frame moved less than the tolerances before ``max_iter``.
        loglik: matched log-likelihood L after the start and after every M-step (non-decreasing).
        inlier: the final inlier probability π.
        kappa: the final variance κ of an average step, in the data's units squared ([m²]).
        responsibilities: (T,) final r_t.
    """

    iterations: int
    converged: bool
    loglik: tuple[float, ...]
    inlier: float
    kappa: float
    responsibilities: np.ndarray

    def as_info(self) -> dict:
        """A plain summary for ``Prediction.info``."""
        return {"iterations": self.iterations, "converged": self.converged, "loglik": list(self.loglik),
                "inlier": self.inlier, "kappa": self.kappa,
                "min_responsibility": float(self.responsibilities.min())}


def dtw_align(observed: np.ndarray, reference: np.ndarray, window: int) -> tuple[np.ndarray, int]:
    """``observed`` (n, D) warped onto the T steps of ``reference`` (T, D) by DTW.

    Returns:
        (T, D): for every reference step j the mean of the observed points the warping
        path pairs with j; and the largest |i·(T-1)/(n-1) - j| of the path, in steps.
    """
    pairs = dtw_ndim.warping_path(np.ascontiguousarray(observed), np.ascontiguousarray(reference),
                                  use_c=True, window=int(window))
    T, D = reference.shape
    if kernels.compiled is not None:  # the same means, compiled (tpinfer.kernels)
        aligned = np.empty((T, D))
        return aligned, kernels.compiled.align(pairs, np.ascontiguousarray(observed), D, T, aligned)
    path = np.fromiter(itertools.chain.from_iterable(pairs), dtype=np.intp, count=2 * len(pairs))
    i, j = path[0::2], path[1::2]
    # the path runs through every j = 0 .. T-1 in order: its pairs of one j are one contiguous run
    starts = np.flatnonzero(np.diff(j, prepend=-1))
    count = np.diff(starts, append=j.shape[0])
    aligned = np.add.reduceat(observed[i], starts, axis=0)
    scale = (T - 1) / max(observed.shape[0] - 1, 1)
    return aligned / count[:, None], int(np.max(np.abs(i * scale - j)))


class _Fit(NamedTuple):
    """One M-step's similarity transform ``y ≈ s A x + b`` and its weighted cross-covariance ``M``,
    as plain floats (``A`` and ``M`` row-major, D² each; ``b`` D): the EM loop's 3 x 3 algebra runs
    on Python floats, in about half the time numpy takes on arrays this small (an M-step 10 µs
    against 19 µs, measured)."""

    A: list[float]
    b: list[float]
    scale: float
    M: list[float]


def _planar(M: list[float], axis: int, mirrored: bool) -> tuple[list[float], float]:
    """The rotation about ``axis`` maximising tr(Aᵀ M F) (F the mirror of :func:`mirror_matrix` when
    ``mirrored``, else I; ``M`` 3 x 3 row-major), and that trace: with ``p = tr`` and ``q = skew`` of the
    in-plane block, ``cos θ = p / hypot(p, q)``, ``sin θ = q / hypot(p, q)``, trace ``hypot(p, q) + M_kk``."""
    i, j = [k for k in range(3) if k != axis]
    if mirrored:  # M F flips column j
        p, q = M[3 * i + i] - M[3 * j + j], M[3 * j + i] + M[3 * i + j]
    else:
        p, q = M[3 * i + i] + M[3 * j + j], M[3 * j + i] - M[3 * i + j]
    h = math.hypot(p, q)
    c, s = (p / h, q / h) if h > 0 else (1.0, 0.0)
    A = [0.0] * 9
    A[3 * axis + axis] = 1.0
    A[3 * i + i] = A[3 * j + j] = c
    A[3 * j + i], A[3 * i + j] = s, -s
    return A, h + M[3 * axis + axis]


def _n_feats(D: int) -> int:
    """The number of c-weighted columns of :class:`_Moments`: D², D, D, ||Xc||² and 1."""
    return D * D + 2 * D + 2


@dataclass(frozen=True)
class _Moments:
    """The per-step products an M-step reads, built once per match.

    With ``x̄ = w @ X`` and ``ȳ = w @ Y`` (the start weights), ``Xc = X - x̄``, ``Yc = Y - ȳ`` and
    ``c_t = T w_t``, the columns of ``G`` (T, :func:`_n_feats` + 1) are ``c_t`` times ``Yc Xcᵀ``
    (D², row-major), ``Xc`` (D), ``Yc`` (D), ``||Xc||²`` and 1, then 1: one product ``r @ G`` gives
    every sum an M-step needs with the weights ``r_t c_t``, and Σ r_t c_t and Σ r_t (centred, so
    no large cancellation).
    """

    G: np.ndarray
    x0: list[float]
    y0: list[float]

    @classmethod
    def of(cls, X: np.ndarray, Y: np.ndarray, c: np.ndarray, x0: np.ndarray, y0: np.ndarray) -> _Moments:
        T, D = X.shape
        Xc, Yc = X - x0, Y - y0
        n = _n_feats(D)
        G = np.empty((T, n + 1))
        G[:, :D * D].reshape(T, D, D)[...] = Yc[:, :, None] * Xc[:, None, :]
        G[:, D * D:D * D + D] = Xc
        G[:, D * D + D:D * D + 2 * D] = Yc
        G[:, n - 2] = np.einsum("td,td->t", Xc, Xc)
        G[:, n - 1] = 1.0
        G[:, :n] *= c[:, None]
        G[:, n] = 1.0
        return cls(G, x0.tolist(), y0.tolist())


def _m_step(mom: _Moments, sums: list[float], scaling: bool, reflection: bool, axis: int | None) -> _Fit:
    """Weighted Procrustes (eq 2.2-2.12) with the weights ``r_t c_t`` of ``sums = r @ mom.G``,
    the EM loop's lean form.

    The same maximiser as :func:`tpinfer.procrustes.similarity_fit` without its input and
    degeneracy checks (the start of the loop went through them). With the normalised weights
    (Σ wn = 1), eq 2.7's ``Σ w ỹ x̃ᵀ`` is ``Σ w y xᵀ - μ_y μ_xᵀ`` (on the centred points of
    :class:`_Moments`), so the whole step reads the one weighted sum.
    """
    D = len(mom.x0)
    DD = D * D
    inv = 1.0 / sums[DD + 2 * D + 1]  # 1 / Σ r c: the normalised weights
    mu_x = [v * inv for v in sums[DD:DD + D]]
    mu_y = [v * inv for v in sums[DD + D:DD + 2 * D]]
    M = [sums[D * a + b] * inv - mu_y[a] * mu_x[b] for a in range(D) for b in range(D)]  # eq 2.7: Σ w ỹ x̃ᵀ
    if axis is None:
        U, _, Vt = np.linalg.svd(np.array(M).reshape(D, D))
        R = U @ Vt
        if not reflection and np.linalg.det(R) < 0:
            U[:, -1] *= -1.0  # eq 2.3
            R = U @ Vt
        A = R.ravel().tolist()
        trace = math.fsum(a * m for a, m in zip(A, M, strict=True))
    else:
        A, trace = _planar(M, axis, False)
        if reflection:  # a mirror through a plane holding the axis: the rotation fitted to X Fᵀ
            A_m, trace_m = _planar(M, axis, True)
            if trace_m > trace:
                k = [m for m in range(3) if m != axis][1]  # A F: column k of mirror_matrix flipped
                A, trace = [-v if e % 3 == k else v for e, v in enumerate(A_m)], trace_m
    # eq 2.12, with Σ w ||x̃||² = Σ w ||x - x̄||² - ||μ_x||² (x̃ = x - x̄ - μ_x)
    scale = trace / (sums[DD + 2 * D] * inv - sum(v * v for v in mu_x)) if scaling else 1.0
    px = [mu_x[b] + mom.x0[b] for b in range(D)]
    b = [mu_y[a] + mom.y0[a] - scale * sum(A[D * a + e] * px[e] for e in range(D)) for a in range(D)]
    return _Fit(A, b, float(scale), M)


def _weighted_sq_residuals(fit: _Fit, X1: np.ndarray, Yw: np.ndarray) -> np.ndarray:
    """``c_t ||y_t - (s A x_t + b)||²`` (T,) from ``X1 = √c [X, 1]`` (T, D + 1) and ``Yw = √c Y``: one
    product ``Yw - X1 [s Aᵀ; bᵀ]``, computed directly (the exact fits of noise-free data keep their
    tiny residuals, which a quadratic form in the moments would lose to cancellation)."""
    D = Yw.shape[1]
    s, A = fit.scale, fit.A
    Mt = np.array([[s * A[D * a + e] for a in range(D)] for e in range(D)] + [fit.b])  # [s Aᵀ; bᵀ]
    e = Yw - X1 @ Mt
    return np.einsum("td,td->t", e, e)


def _singular_values(M: np.ndarray, axis: int | None) -> np.ndarray:
    """Singular values of ``M`` (D x D), or of its in-plane 2 x 2 block with a planar ``axis``."""
    if axis is None:
        return np.linalg.svd(M, compute_uv=False)
    i, j = [k for k in range(3) if k != axis]
    return plane_singular_values(M[i, i], M[i, j], M[j, i], M[j, j])


def reference_mean(names: Sequence[str], means: np.ndarray, precisions: np.ndarray,
                   frames: dict[str, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The product-of-Gaussians mean of eq 3.3-3.6, ``μ = (Σ_j Σ̂_j⁻¹)⁻¹ Σ_j Σ̂_j⁻¹ μ̂_j``.

    Args:
        names: the F frame names; means (F, T, D) and precisions (F, T, D, D) local.
        frames: ``{name: (A, b)}`` for every name.
    Returns:
        (T, D) world mean (:func:`tpinfer.retrieval.fuse`, the numbers of :func:`tpinfer.retrieve`).
    """
    return fuse(names, means, precisions, frames)[0]


def _moved(new: _Fit, old: _Fit, tol_m: float, tol_rad: float) -> bool:
    """Whether the frame moved by at least ``tol_m`` [m] or ``tol_rad`` [rad] (rotation or log scale)."""
    db = math.dist(new.b, old.b)
    turn = math.dist(new.A, old.A) / math.sqrt(2.0)  # ≈ the angle, small turns
    return bool(db >= tol_m or turn >= tol_rad or abs(math.log(new.scale / old.scale)) >= tol_rad)


def em_match(X: np.ndarray, Y: np.ndarray, w: np.ndarray, start: ProcrustesResult, *, scaling: bool,
             reflection: bool, axis: int | None, max_iter: int = 20, tol_m: float = 5e-4,
             tol_rad: float = 1e-3, kernel: str = "auto") -> tuple[ProcrustesResult, EMTrace]:
    """EM re-weighting of one frame's match (module docstring): source ``X`` (T, D), target ``Y`` (T, D).

    Args:
        X: the model's weighted local means; Y: the (aligned) observed points, [m].
        w: (T,) the model's step weights (eq 3.2, summing to 1).
        start: the thesis' match of ``X`` to ``Y`` with ``w`` (eq 2.2-2.12).
        scaling, reflection, axis: the Procrustes setting (:func:`tpinfer.procrustes.similarity_fit`).
        max_iter: the most M-steps; tol_m, tol_rad: the frame counts as still when it moves less.
        kernel: ``"auto"`` (the compiled loop :mod:`tpinfer.em_kernel` for a planar ``axis`` with
            D = 3 when it is built, else the Python loop), ``"python"`` or ``"c"``.
    Returns:
        the final fit (with the singular values of its weighted cross-covariance and its
        weighted residual under the final weights ``r_t c_t``) and its :class:`EMTrace`.

    The two loops are the same iterations in the same order (:func:`_em_loop`, the reference, and
    ``tpinfer/em_kernel.c``); they agree to rounding (tests/test_em_kernel.py).
    """
    T, D = X.shape
    if kernel not in ("auto", "python", "c"):
        raise ParameterError(f"em_match: kernel must be 'auto', 'python' or 'c', got {kernel!r}")
    compiled = kernel == "c" or (kernel == "auto" and em_kernel is not None and axis is not None and D == 3)
    if compiled and (em_kernel is None or axis is None or D != 3):
        raise ParameterError("em_match: kernel='c' needs tpinfer.em_kernel built and a planar axis with D = 3")
    if compiled:  # the same quantities in C (the loop's inputs, to rounding)
        c, half_d_log_c = np.empty(T), np.empty(T)
        x0, y0, floor, log_u = em_kernel.em_prepare(np.ascontiguousarray(X, dtype=float),
                                                    np.ascontiguousarray(Y, dtype=float),
                                                    np.ascontiguousarray(w, dtype=float), KAPPA_FLOOR, c, half_d_log_c)
    else:
        c = np.maximum(T * w, 1e-12)
        x0, y0 = w @ X, w @ Y
        spread = Y - y0
        floor = KAPPA_FLOOR * float(w @ np.einsum("td,td->t", spread, spread)) + np.finfo(float).tiny
        ptp = np.ptp(Y, axis=0)
        log_u = -float(np.sum(np.log(np.maximum(ptp, 1e-3 * ptp.max() + np.finfo(float).tiny))))  # log 1/V
        half_d_log_c = 0.5 * D * np.log(c)
    start_fit = _Fit(start.A.ravel().tolist(), start.b.tolist(), float(start.scale), [0.0] * (D * D))
    kappa = max(start.residual / D, floor)
    if compiled:
        r, history = np.empty(T), np.empty(max_iter + 1)
        it, converged, A, b, scale, M, pi, kappa, residual, n = em_kernel.planar(
            np.ascontiguousarray(X, dtype=float), np.ascontiguousarray(Y, dtype=float), c, half_d_log_c,
            x0, y0, (start_fit.A, start_fit.b, start_fit.scale), kappa, PI_START,
            floor, log_u, int(axis), bool(scaling), bool(reflection), int(max_iter), float(tol_m), float(tol_rad),
            PI_BOUNDS[0], PI_BOUNDS[1], r, history, np.empty(4 * T))
        fit, history, converged = _Fit(list(A), list(b), scale, list(M)), tuple(history[:n].tolist()), bool(converged)
    else:
        mom = _Moments.of(X, Y, c, x0, y0)
        loop = _em_loop(mom, X, Y, c, half_d_log_c, start_fit, kappa, floor, log_u,
                        (scaling, reflection, axis), (int(max_iter), float(tol_m), float(tol_rad)))
        it, converged, fit, pi, kappa, residual, history, r = loop
    if it == 0:
        return start, EMTrace(0, False, history, pi, kappa, r)
    res = ProcrustesResult(np.array(fit.A).reshape(D, D), np.array(fit.b), fit.scale, residual,
                           _singular_values(np.array(fit.M).reshape(D, D), axis))
    return res, EMTrace(it, converged, history, pi, kappa, r)


def _em_loop(mom: _Moments, X: np.ndarray, Y: np.ndarray, c: np.ndarray, half_d_log_c: np.ndarray, fit: _Fit,
             kappa: float, floor: float, log_u: float, setting: tuple, stop: tuple
             ) -> tuple[int, bool, _Fit, float, float, float, tuple[float, ...], np.ndarray]:
    """The EM iterations of :func:`em_match` in Python: (iterations, converged, fit, π, κ, the weighted
    residual, L per iteration, r).

    Every iteration is one product ``r @ G`` with the moments of :class:`_Moments` for the
    M-step, one for the residuals (:func:`_weighted_sq_residuals`) and the E-step's few
    element-wise operations over the T steps (:func:`_e_step`).
    """
    (scaling, reflection, axis), (max_iter, tol_m, tol_rad) = setting, stop
    T, D = X.shape
    n = _n_feats(D)
    pi = PI_START
    root_c = np.sqrt(c)[:, None]
    X1, Yw = np.hstack([X, np.ones((T, 1))]) * root_c, Y * root_c
    csq = _weighted_sq_residuals(fit, X1, Yw)
    loglik, r = _e_step(csq, half_d_log_c, kappa, pi, log_u, D)
    history, converged, it, used, rc_used = [loglik], False, 0, r, 0.0
    while it < max_iter:
        sums = (r @ mom.G).tolist()
        if not sums[n - 1] > 0:  # every point an outlier (responsibilities underflowed): keep the last fit
            break
        it += 1
        new = _m_step(mom, sums, scaling, reflection, axis)
        used, rc_used = r, sums[n - 1]
        csq = _weighted_sq_residuals(new, X1, Yw)
        r_sum = sums[n]
        kappa = max(float(r @ csq) / (D * r_sum), floor)  # Σ r c ||e||² / (D Σ r)
        pi = min(max(r_sum / T, PI_BOUNDS[0]), PI_BOUNDS[1])
        moved = _moved(new, fit, tol_m, tol_rad)
        fit = new
        loglik, r = _e_step(csq, half_d_log_c, kappa, pi, log_u, D)
        history.append(loglik)
        if not moved:
            converged = True
            break
    # the weighted residual Σ wn ||e||² = Σ r c ||e||² / Σ r c of the last M-step's weights (r = used)
    residual = float(used @ csq) / rc_used if it else float("nan")
    return it, converged, fit, pi, kappa, residual, tuple(history), r


def _e_step(csq: np.ndarray, half_d_log_c: np.ndarray, kappa: float, pi: float, log_u: float, D: int
            ) -> tuple[float, np.ndarray]:
    """E-step at the weighted squared residuals ``csq = c_t ||e_t||²`` (T,): (L, responsibilities r_t).

    ``half_d_log_c``: ``D/2 · log c_t``, computed once per match (module docstring).
    """
    const = math.log(pi) - 0.5 * D * math.log(2.0 * math.pi * kappa)
    log_in = csq * (-0.5 / kappa)  # minus const, which is added to the sum once
    log_in += half_d_log_c
    tot = np.logaddexp(log_in, math.log1p(-pi) + log_u - const)
    r = np.exp(np.subtract(log_in, tot, out=log_in), out=log_in)
    return float(tot.sum()) + csq.shape[0] * const, r


class TPInferenceEM(TPInference):
    """TP-inference with DTW time alignment and EM re-weighting of the frame match (module docstring).

    Takes every :class:`tpinfer.TPInference` argument, the first three positionally and the rest by
    keyword, with the same defaults (``scaling`` / ``reflection`` ``"auto"`` included: the
    leave-one-out of the evidence rule then runs this estimator, EM and alignment included), and:

    Args:
        human_frames, robot_frames, reg, n_keep, scaling, reflection, planar_axis, gripper_threshold,
            reg_weights, reg_product, loo_known, frame_fit, held_yaw, reg_score, unseen_relations, loo_folds,
            held_yaw_choice, align_robot: as
            :class:`tpinfer.TPInference` (``reg`` and the other λ in the data's units squared, [m²];
            ``frame_fit="likelihood"`` and ``"auto"`` run after the same alignment).
        align: ``"dtw"`` (default) or None (match step t to step t, as the thesis).
        align_window: the DTW band half-width as a fraction of T (0 < w <= 1).
        em_max_iter: the most EM iterations per frame (0: the thesis' single match).
        em_tol_m: EM stops when the frame's origin moves less than this, in [m] ...
        em_tol_rad: ... and its rotation (and log scale) less than this, in [rad].

    ``predict`` adds to ``Prediction.info``: ``"alignment"`` (``max_shift_steps``, the
    largest shift of the warping path) and ``"frames"``: ``{name: {"em": EMTrace.as_info()}}``
    (iterations, converged, the log-likelihood per iteration, π, κ).
    """

    def __init__(self, human_frames: Sequence[str] = ("human", "object"),
                 robot_frames: Sequence[str] = ("robot", "object"), reg: float | str = THESIS_REG, *,
                 n_keep: int | None = None, scaling: bool | str = False, reflection: bool | str = False,
                 planar_axis: str | int | None = None, gripper_threshold: float = 0.5,
                 reg_weights: float | str | None = None, reg_product: float | str | None = None,
                 loo_known: Sequence[str] = ("human", "robot"), frame_fit: str = "match",
                 held_yaw: Mapping[str, str] | None = None, reg_score: str = "movement",
                 unseen_relations: str = "product", loo_folds: int | None = None, held_yaw_choice: str = "fixed",
                 align_robot: str | None = None, align: str | None = "dtw", align_window: float = 0.1,
                 em_max_iter: int = 20, em_tol_m: float = 5e-4, em_tol_rad: float = 1e-3) -> None:
        super().__init__(human_frames, robot_frames, reg, n_keep=n_keep, scaling=scaling, reflection=reflection,
                         planar_axis=planar_axis, gripper_threshold=gripper_threshold, reg_weights=reg_weights,
                         reg_product=reg_product, loo_known=loo_known, frame_fit=frame_fit, held_yaw=held_yaw,
                         reg_score=reg_score, unseen_relations=unseen_relations, loo_folds=loo_folds,
                         held_yaw_choice=held_yaw_choice, align_robot=align_robot)
        self.align = align
        self.align_window = align_window
        self.em_max_iter = em_max_iter
        self.em_tol_m = em_tol_m
        self.em_tol_rad = em_tol_rad

    def _check_em(self) -> None:
        if self.align not in ("dtw", None):
            raise ParameterError(f"TPInferenceEM: align must be 'dtw' or None, got {self.align!r}")
        if isinstance(self.align_window, bool) or not isinstance(self.align_window, int | float) \
                or not 0 < self.align_window <= 1:
            raise ParameterError(f"TPInferenceEM: align_window must be in (0, 1], got {self.align_window!r}")
        if isinstance(self.em_max_iter, bool) or not isinstance(self.em_max_iter, int | np.integer) \
                or self.em_max_iter < 0:
            raise ParameterError(f"TPInferenceEM: em_max_iter must be an integer >= 0, got {self.em_max_iter!r}")
        for name in ("em_tol_m", "em_tol_rad"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int | float) or not val > 0 or not np.isfinite(val):
                raise ParameterError(f"TPInferenceEM: {name} must be a finite number > 0, got {val!r}")

    def fit(self, demos) -> TPInferenceEM:
        """Check the EM settings, then :meth:`tpinfer.TPInference.fit`; return self."""
        self._check_em()
        super().fit(demos)
        return self

    def match_targets(self, human: np.ndarray, known: dict[str, Frame],
                      partial: PartialObservation | None = None) -> tuple[np.ndarray, dict]:
        """``human`` warped onto the model's steps by DTW against the human model's world mean.

        For a ``partial`` observation the warp is open-ended: the observed points are aligned
        to the reference's first ``j* + 1`` steps, ``j*`` the end of the cheapest open-end
        alignment (:mod:`tpinfer.phase`, positions and velocities when the sample period and
        the training durations are known), which refines an estimated phase to ``j* / (T - 1)``;
        a phase the caller gave fixes ``j*``.
        """
        if self.align is None:
            return human, {}
        model = self.human_model_
        if any(n in self.frame_issues_ for n in model.frame_names_ if n not in known):
            return human, {}  # a frame cannot be inferred; the caller says why
        frames: dict[str, tuple[np.ndarray, np.ndarray]] = {n: (fr.A, fr.b) for n, fr in known.items()}
        if partial is not None:
            frames.update({n: (fr.A, fr.b) for n, fr in self.partial_frames(human, known)[0].items()})
        for f, name in enumerate(model.frame_names_):
            if name not in frames:
                res, _ = super().match_frame(f, human)
                frames[name] = (res.scale * res.A, res.b)
        reference = reference_mean(model.frame_names_, model.means_, model.precisions_, frames)
        window = max(1, int(round(self.align_window * self.steps_)))
        info: dict = {}
        if partial is not None:
            m = human.shape[0]
            if partial.estimated:
                m = prefix_steps(phase_estimate(partial.points, reference, partial.sample_dt, self.human_duration_),
                                 self.steps_)
                info["phase"] = (m - 1) / (self.steps_ - 1)
            human, reference = resample_checked(partial.points, m), reference[:m]
            info["matched_steps"] = m
        aligned, shift = dtw_align(human, reference, window)
        info["alignment"] = {"max_shift_steps": shift, "window_steps": window}
        return aligned, info

    def match_frame(self, f: int, target: np.ndarray) -> tuple[ProcrustesResult, dict]:
        """The thesis' match of frame ``f`` to ``target`` (m, D), refined by EM re-weighting (:func:`em_match`)."""
        start, _ = super().match_frame(f, target)
        if self.em_max_iter == 0:
            return start, {}
        model = self.human_model_
        m = target.shape[0]
        w = model.step_weights_[f]
        if m < w.shape[0]:
            w = w[:m] / float(w[:m].sum())  # the observed steps' eq 3.2 weights, renormalised
        res, trace = em_match(model.weighted_means_[f][:m], target, w, start,
                              scaling=self.scaling_, reflection=self.reflection_, axis=self.axis_,
                              max_iter=int(self.em_max_iter), tol_m=float(self.em_tol_m),
                              tol_rad=float(self.em_tol_rad))
        return res, {"em": trace.as_info()}


__all__ = ["EMTrace", "KAPPA_FLOOR", "PI_BOUNDS", "PI_START", "TPInferenceEM", "dtw_align", "em_match",
           "reference_mean"]
