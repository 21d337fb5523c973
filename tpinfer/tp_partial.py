"""Task frames from the first part of a human movement, by the likelihood of the product of Gaussians (§7.1).

The thesis' frame inference (§3.3) matches each frame's *own* local means to
the observed points with the eq 3.2 weights. That is sound for a whole
movement, whose end (where an object frame's demonstrations agree) is seen.
Early in a movement an object frame's local means are averages of points the
demonstrations do not agree on; matching them to the observation alone gives
any answer. What the model does say about the first part of a movement is
the product of Gaussians (eq 3.3-3.6): at step t the hand is expected at
``μ_t = P_t⁻¹ Σ_g P_g μ_g`` (``P_g`` the world precisions of frame g's Gaussian,
``μ_g = A_g m_g + b_g``, ``P_t = Σ_g P_g``), and an unknown frame f moves that
mean only where its precision is not negligible.

**Planar frames: a global yaw search.** For a rotation ``R`` about the planar axis
the best origin is a closed-form (weighted linear least-squares) solution and
the cost a function of the angle alone, ``c(θ) = min_b Σ_t (y_t - μ_t)ᵀ P_t (y_t - μ_t)``
(:func:`_yaw_costs`, the precisions turned with ``R`` exactly). It is evaluated on
24 angles over the circle (on a subsample of the steps), then on two finer grids
around the best, each closed by a parabola's vertex (:data:`YAW_LEVELS`); one
frame at a time, the others held, until no frame moves.

**Other frames (3-D rotations, scaling, mirrors): maximum likelihood, re-linearised.**
With the world precisions held at the
current frames, ``μ_t = k_t + K_t (A_f m_t + b_f)`` with ``K_t = P_t⁻¹ P_f`` and
``k_t = P_t⁻¹ Σ_{g≠f} P_g μ_g``, which is linear in the entries of ``(A_f, b_f)``:
``A_f m_t + b_f = B_t q + c_t`` (planar: ``q = (cos θ, sin θ, b)``; 3-D: ``q = (vec A, b)``).
The step's Gaussian term ``(y_t - μ_t)ᵀ P_t (y_t - μ_t)`` summed over the observed
steps is then a linear least-squares problem in q with the matrix weights
``W_t = K_tᵀ P_t K_t = P_f P_t⁻¹ P_f``: a step where frame f's precision is small
next to the others' weighs almost nothing, a step it dominates weighs ``≈ P_f``.
The solution is projected back to a rotation (the angle of ``(cos θ, sin θ)``,
or the nearest rotation of ``A`` by SVD, as eq 2.3; with ``scaling`` its norm or
mean singular value is the scale), the origin re-solved for that rotation, the
precisions recomputed (they turn with ``A_f``), and the step repeated for every
unknown frame in turn until no frame moves more than ``tol_m`` / ``tol_rad``
(bounded by ``max_iter``). The objective is not convex in the angle, so
:meth:`tpinfer.TPInference.partial_frames` runs it from two starts (the training
demonstrations' mean frame and the thesis' match of the observed steps) and keeps
the one of lower ``cost``. Because the step holds the precisions that turn with the
frame, it can overshoot: a step is taken only if it does not raise the data cost plus
the frame's prior terms (:func:`_descends`). Measured on rigid 3-D synthetic data
(tests/test_tp_partial.py, 8 held-out demonstrations): without that check the search
ended at 4-17 times the true frame's data cost (4 checked), 10-24 cm from it; with it, it keeps the
better start (the thesis' match) in all 8, so for 3-D frames this estimator is no
better than the match, and a global search like the planar one is what it lacks.

**The origin's prior.** What the first part of a movement says about an
unknown frame's origin can be little in some direction (the height of a frame
on the table, from a hand still in the air). The origin therefore carries a
Gaussian prior from the training demonstrations' frames (:class:`Prior`: their
mean and covariance, floored at :data:`PRIOR_FLOOR_M`), added to the cost:
``(b - μ_b)ᵀ Λ (b - μ_b)``. A direction the training frames share (the table
height) is held there; one they spread over (the placement on the table) is
barely constrained. A planar frame's angle likewise (``wrap(θ - θ̄)² / σ²_θ``,
circular mean and wrapped variance of the training angles, floored at
:data:`PRIOR_FLOOR_RAD`): the yaw of a round cup's frame barely changes the
human model's likelihood, and without the prior the search put it 130-230°
from every training frame (measured on Cuppile, seed 4, position 3,
demonstration 9), which turns the robot model's anisotropic Gaussians and
pulls its predicted grasp 14 cm below the table.

On a whole movement this is the likelihood the thesis approximates; the
package keeps the thesis' form there (bit for bit) and uses this one only for
a partial observation (:meth:`tpinfer.TPInference.predict` with ``phase``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tpinfer import kernels
from tpinfer.frames import Frame
from tpinfer.procrustes import ProcrustesResult, plane_singular_values
from tpinfer.retrieval import world_terms
from tpinfer.small_linalg import inv_sym_cf, matmul_cf, matvec, matvec_cf


@dataclass(frozen=True)
class PartialTrace:
    """How the partial-observation frame inference went.

    Attributes:
        iterations: sweeps over the unknown frames.
        converged: no frame moved more than the tolerances in the last sweep.
        observed_weight: ``{frame: tr Σ_t W_t / tr Σ_t P_f,t}`` of the last sweep: the share of
            the frame's own precision over the observed steps that reaches the observation
            (1: the frame dominates every observed step; near 0: the observed steps are
            explained by the other frames and say little about this one).
        cost: ``Σ_t (y_t - μ_t)ᵀ P_t (y_t - μ_t)`` at the result (the negative log-likelihood
            up to terms a rotation does not change), which compares starts.
    """

    iterations: int
    converged: bool
    observed_weight: dict[str, float]
    cost: float = float("nan")

    def as_info(self) -> dict:
        """A plain summary for ``Prediction.info``."""
        return {"iterations": self.iterations, "converged": self.converged,
                "observed_weight": dict(self.observed_weight), "cost": self.cost}


@dataclass(frozen=True)
class Prior:
    """A Gaussian prior on an inferred frame's origin, from the training frames (:meth:`from_frames`).

    Attributes:
        mean: (D,) the training origins' mean, in [m].
        precision: (D, D) the inverse of their covariance plus :data:`PRIOR_FLOOR_M` ² I, in [1/m²].
    """

    mean: np.ndarray
    precision: np.ndarray
    yaw_mean: float | None = None
    yaw_var: float | None = None

    @classmethod
    def from_frames(cls, frames: Sequence[Frame], axis: int | None = None) -> Prior:
        """The prior of the origins of ``frames`` (mean, covariance floored at :data:`PRIOR_FLOOR_M`) and,
        with a planar ``axis``, of their angle about it (circular mean, wrapped variance floored at
        :data:`PRIOR_FLOOR_RAD`)."""
        b = np.array([fr.b for fr in frames])
        if axis is None:
            return cls.from_arrays(b)
        i, j = [k for k in range(3) if k != axis]
        return cls.from_arrays(b, np.array([math.atan2(fr.A[j, i], fr.A[i, i]) for fr in frames]))

    @classmethod
    def from_arrays(cls, b: np.ndarray, yaws: np.ndarray | None = None) -> Prior:
        """:meth:`from_frames` from the frames' origins ``b`` (N, D) and, with a planar axis, their angles about it
        ``yaws`` (N,) [rad] (None: no yaw prior)."""
        cov = np.cov(b.T, bias=True) if len(b) > 1 else np.zeros((b.shape[1], b.shape[1]))
        precision = np.linalg.inv(np.atleast_2d(cov) + PRIOR_FLOOR_M ** 2 * np.eye(b.shape[1]))
        if yaws is None:
            return cls(b.mean(axis=0), precision)
        mu = math.atan2(float(np.mean(np.sin(yaws))), float(np.mean(np.cos(yaws))))
        dev = _wrap(yaws - mu)
        return cls(b.mean(axis=0), precision, mu, float(np.mean(dev ** 2)) + PRIOR_FLOOR_RAD ** 2)

    def yaw_cost(self, thetas: np.ndarray) -> np.ndarray:
        """``wrap(θ - yaw_mean)² / yaw_var`` per angle (0 without a yaw prior)."""
        if self.yaw_mean is None or self.yaw_var is None:
            return np.zeros(np.shape(thetas))
        return _wrap(np.asarray(thetas) - self.yaw_mean) ** 2 / self.yaw_var


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-π, π)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


#: The standard-deviation floor of :class:`Prior`, in [m]: an origin every training frame shares
#: (the table height of a planar task) is held within about this much.
PRIOR_FLOOR_M = 2e-3
#: The standard-deviation floor of the angle of :class:`Prior`, in [rad] (2°).
PRIOR_FLOOR_RAD = math.radians(2.0)


def _world(A: np.ndarray, b: np.ndarray, mean: np.ndarray, prec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World precision ``A⁻ᵀ P A⁻¹`` (m, D, D) and information ``P_w (A m + b)`` (m, D) of one frame (eq 3.3-3.4;
    :func:`tpinfer.retrieval.world_terms`, compiled when the kernels are)."""
    return world_terms(mean[None], prec[None], [(A, b)])


def _moved(new: Frame, old: Frame, tol_m: float, tol_rad: float) -> bool:
    db = math.dist(new.b.tolist(), old.b.tolist())
    turn = math.dist(new.A.ravel().tolist(), old.A.ravel().tolist()) / math.sqrt(2.0)
    return db >= tol_m or turn >= tol_rad


def _design(mean: np.ndarray, axis: int | None) -> tuple[np.ndarray, np.ndarray]:
    """``B`` (m, D, Q) and ``c`` (m, D) with ``A m_t + b = B_t q + c_t`` (module docstring)."""
    m, D = mean.shape
    if axis is None and D == 3:  # q = (vec A row-major, b)
        B = np.zeros((m, 3, 12))
        for r in range(3):
            B[:, r, 3 * r:3 * r + 3] = mean
            B[:, r, 9 + r] = 1.0
        return B, np.zeros((m, 3))
    i, j = (0, 1) if axis is None else [k for k in range(3) if k != axis]
    B = np.zeros((m, D, 2 + D))
    c = np.zeros((m, D))
    B[:, i, 0], B[:, i, 1] = mean[:, i], -mean[:, j]
    B[:, j, 0], B[:, j, 1] = mean[:, j], mean[:, i]
    B[:, :, 2:] = np.eye(D)
    if axis is not None:
        c[:, axis] = mean[:, axis]
    return B, c


def _rotation(q: np.ndarray, D: int, axis: int | None, scaling: bool, reflection: bool) -> tuple[np.ndarray, float]:
    """The rotation (and scale) nearest the least-squares solution ``q``."""
    if axis is None and D == 3:
        U, S, Vt = np.linalg.svd(q[:9].reshape(3, 3))
        if not reflection and np.linalg.det(U @ Vt) < 0:
            U[:, -1] *= -1.0  # eq 2.3
            S = S.copy()
            S[-1] *= -1.0
        return U @ Vt, float(np.mean(S)) if scaling else 1.0
    i, j = (0, 1) if axis is None else [k for k in range(3) if k != axis]
    h = math.hypot(q[0], q[1])
    cth, sth = (q[0] / h, q[1] / h) if h > 0 else (1.0, 0.0)
    A = np.eye(D)
    A[i, i] = A[j, j] = cth
    A[j, i], A[i, j] = sth, -sth
    return A, (h if scaling and h > 0 else 1.0)


def _update(y: np.ndarray, mean: np.ndarray, P_t: np.ndarray, P_f: np.ndarray, k: np.ndarray, axis: int | None,
            scaling: bool, reflection: bool, prior: Prior | None = None) -> tuple[ProcrustesResult, float]:
    """One re-linearised step for one frame: its fit and the weight share of the observed steps."""
    D = y.shape[1]
    K = np.linalg.solve(P_t, P_f)  # K_t = P_t⁻¹ P_f
    W = P_f @ K  # W_t = P_f P_t⁻¹ P_f
    B, c = _design(mean, axis)
    Py = np.einsum("tij,tj->ti", P_f, y - k)  # Σ (K_t B_t)ᵀ P_t (y_t - k_t - K_t c_t) = Σ B_tᵀ (P_f (y - k) - W c)
    G = np.einsum("tai,taj->ij", B, W @ B)
    q = np.linalg.lstsq(G, np.einsum("tai,ta->i", B, Py - np.einsum("tij,tj->ti", W, c)), rcond=None)[0]
    A, scale = _rotation(q, D, axis, scaling, reflection)
    W_sum = W.sum(axis=0)
    rhs = (Py - np.einsum("tij,tj->ti", W, mean @ (scale * A).T)).sum(axis=0)
    b = (np.linalg.solve(W_sum, rhs) if prior is None
         else np.linalg.solve(W_sum + prior.precision, rhs + prior.precision @ prior.mean))
    e = y - k - np.einsum("tij,tj->ti", K, mean @ (scale * A).T + b)
    resid = float(np.mean(np.einsum("td,td->t", e, e)))
    rot = G[:2, :2] if G.shape[0] != 12 else G[:9, :9]
    sv = np.sqrt(np.maximum(np.linalg.eigvalsh(rot)[::-1], 0.0))
    share = float(np.trace(W_sum) / np.trace(P_f.sum(axis=0)))
    return ProcrustesResult(A, b, float(scale), resid, sv), share


#: Yaw grids of the planar search (angles, half-width [rad]): 24 over the circle, then two finer grids
#: around the best, each closed by the vertex of the parabola through its best and the neighbours.
YAW_LEVELS = ((24, math.pi), (7, math.pi / 24), (7, math.pi / 144))
#: About how many of the observed steps each level reads (every stride-th step).
LEVEL_STEPS = (35, 50, 70)


@dataclass(frozen=True)
class _YawData:
    """The observed steps of one planar frame's yaw search, component-first (:mod:`tpinfer.small_linalg`).

    ``y`` (3, m) the observed points; ``mean`` (3, m) the frame's local means; ``P_o`` (3, 3, m)
    and ``h_o`` (3, m) the other frames' world precision and information; ``loc`` the local
    precision's entries the rotation about ``axis`` mixes (:meth:`of`).
    """

    axis: int
    y: np.ndarray
    mean: np.ndarray
    P_o: np.ndarray
    h_o: np.ndarray
    loc: tuple[np.ndarray, ...]

    @classmethod
    def of(cls, y: np.ndarray, mean: np.ndarray, prec: np.ndarray, P_o: np.ndarray, h_o: np.ndarray,
           axis: int) -> _YawData:
        i, j = [k for k in range(3) if k != axis]
        pii, pjj = prec[:, i, i], prec[:, j, j]
        loc = (0.5 * (pii + pjj), 0.5 * (pii - pjj), prec[:, i, j], prec[:, i, axis], prec[:, j, axis],
               prec[:, axis, axis])
        return cls(axis, y.T, mean.T, P_o.transpose(1, 2, 0), h_o.T, loc)

    @property
    def steps(self) -> int:
        return self.y.shape[1]

    def every(self, stride: int) -> _YawData:
        """Every ``stride``-th step."""
        if stride == 1:
            return self
        sl = slice(None, None, stride)
        return _YawData(self.axis, self.y[:, sl], self.mean[:, sl], self.P_o[..., sl], self.h_o[:, sl],
                        tuple(v[sl] for v in self.loc))


def _turned(data: _YawData, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R P Rᵀ`` (3, 3, K, m) and ``R m`` (3, K, m) for the K rotations by ``thetas`` about the axis,
    element-wise (the double-angle form of the congruence), component-first."""
    axis = data.axis
    i, j = [k for k in range(3) if k != axis]
    c, s = np.cos(thetas)[:, None], np.sin(thetas)[:, None]
    c2, s2 = np.cos(2.0 * thetas)[:, None], np.sin(2.0 * thetas)[:, None]
    half_sum, half_diff, pij, pia, pja, paa = data.loc
    K, m = thetas.shape[0], data.steps
    P = np.empty((3, 3, K, m))
    P[i, i] = half_sum + half_diff * c2 - pij * s2
    P[j, j] = half_sum - half_diff * c2 + pij * s2
    P[i, j] = P[j, i] = half_diff * s2 + pij * c2
    P[i, axis] = P[axis, i] = c * pia - s * pja
    P[j, axis] = P[axis, j] = s * pia + c * pja
    P[axis, axis] = paa
    mi, mj = data.mean[i], data.mean[j]
    Rm = np.empty((3, K, m))
    Rm[i] = c * mi - s * mj
    Rm[j] = s * mi + c * mj
    Rm[axis] = data.mean[axis]
    return P, Rm


def _step_sum(X: np.ndarray) -> np.ndarray:
    """The sum over the last axis (the steps), one step after the other (as a reduction over a
    non-contiguous axis sums), so that the result does not depend on the stack's layout."""
    return X.cumsum(axis=-1)[..., -1]


def _yaw_terms(thetas: np.ndarray, data: _YawData, weight: float = 1.0
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sums over the steps of :func:`_yaw_costs` per yaw: ``W = Σ P_f P_t⁻¹ P_f`` (K, 3, 3), ``v = Σ P_f P_t⁻¹ g``
    (K, 3) and ``Σ gᵀ P_t⁻¹ g`` (K,), each times ``weight``, and ``tr Σ P_f`` (K,) (unweighted)."""
    P_f, Rm = _turned(data, thetas)
    P_t = P_f + data.P_o[:, :, None]
    g = matvec_cf(P_t, data.y[:, None]) - data.h_o[:, None] - matvec_cf(P_f, Rm)
    S = inv_sym_cf(P_t)
    FS = matmul_cf(P_f, S)  # P_f P_t⁻¹
    W = weight * _step_sum(matmul_cf(FS, P_f)).transpose(2, 0, 1)  # (K, 3, 3)
    v = weight * _step_sum(matvec_cf(FS, g)).T
    gsg = weight * np.ascontiguousarray((g * matvec_cf(S, g)).transpose(1, 2, 0)).sum(axis=(1, 2))
    return W, v, gsg, _step_sum(P_f[0, 0] + P_f[1, 1] + P_f[2, 2])


def _costs_of(W: np.ndarray, v: np.ndarray, gsg: np.ndarray, thetas: np.ndarray, prior: Prior | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(costs (K,), origins (K, D), the data part of the costs (K,)) from the sums of :func:`_yaw_terms`."""
    if prior is None:
        b = np.linalg.solve(W, v[..., None])[..., 0]
        cost = gsg - (b * v).sum(axis=1)
        return cost, b, cost
    b = np.linalg.solve(W + prior.precision, (v + prior.precision @ prior.mean)[..., None])[..., 0]
    d = b - prior.mean
    data = gsg - 2.0 * (b * v).sum(axis=1) + (b * matvec(W, b)).sum(axis=1)
    return data + (d * (d @ prior.precision)).sum(axis=1) + prior.yaw_cost(thetas), b, data


def _yaw_costs(thetas: np.ndarray, data: _YawData, prior: Prior | None = None, weight: float = 1.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """Mahalanobis cost ``min_b Σ_t (y_t - μ_t)ᵀ P_t (y_t - μ_t)`` and the minimising origin, per yaw.

    For a rotation ``R`` (about the axis) of the unknown frame, ``P_f = R P Rᵀ``, ``P_t = P_o + P_f``,
    ``g_t = P_t y_t - h_o - P_f R m_t``; the cost is ``Σ (g - P_f b)ᵀ P_t⁻¹ (g - P_f b)``, least at
    ``b = (Σ W)⁻¹ Σ P_f P_t⁻¹ g`` with ``W = P_f P_t⁻¹ P_f``. With a ``prior`` on the origin
    (:class:`Prior`) its term ``(b - μ_b)ᵀ Λ (b - μ_b)`` is added and ``b = (Σ W + Λ)⁻¹ (Σ P_f P_t⁻¹ g + Λ μ_b)``;
    ``weight`` scales the data terms (a level that reads every k-th step weighs them k times).
    Vectorised over the K angles and the steps of ``data`` (:func:`_yaw_terms`). Returns costs (K,) and
    origins (K, D).
    """
    W, v, gsg, _ = _yaw_terms(thetas, data, weight)
    return _costs_of(W, v, gsg, thetas, prior)[:2]


def _parabola_vertex(thetas: np.ndarray, costs: np.ndarray, k: int) -> float:
    """The vertex of the parabola through grid point k and its neighbours (k itself at an edge or a concave fit)."""
    if not 0 < k < thetas.shape[0] - 1:
        return float(thetas[k])
    c0, c1, c2 = (float(v) for v in costs[k - 1:k + 2])
    h, curv = float(thetas[1] - thetas[0]), c0 - 2.0 * c1 + c2
    return float(thetas[k] + 0.5 * h * (c0 - c2) / curv) if curv > 0 else float(thetas[k])


class YawSearch(NamedTuple):
    """The outcome of the planar yaw search of one frame (:func:`_yaw_search`).

    Attributes:
        theta: the yaw [rad]; origin: (3,) its best origin [m]; cost: the search's objective there
        (data and prior terms); data_cost: its data terms alone; W: (3, 3) ``Σ_t P_f P_t⁻¹ P_f`` at
        ``theta``; trace_f: ``tr Σ_t P_f`` (the frame's own world precision over the observed steps).
    """

    theta: float
    origin: np.ndarray
    cost: float
    data_cost: float
    W: np.ndarray
    trace_f: float


#: :data:`YAW_LEVELS` with :data:`LEVEL_STEPS`, as the compiled search reads them.
_LEVELS = tuple((n, half, steps) for (n, half), steps in zip(YAW_LEVELS, LEVEL_STEPS, strict=True))


def _yaw_search(y: np.ndarray, mean: np.ndarray, prec: np.ndarray, P_o: np.ndarray, h_o: np.ndarray,
                axis: int, theta0: float, prior: Prior | None = None) -> YawSearch:
    """The global minimum over yaw of :func:`_yaw_costs` by nested grids (:data:`YAW_LEVELS`).

    Each level reads every ``stride``-th observed step (at most :data:`LEVEL_STEPS` of them) and
    is centred on the previous level's parabola vertex; the result is evaluated on every step.
    Compiled when the kernels are (:mod:`tpinfer.kernels`; :func:`_yaw_search_python` the reference).
    """
    if kernels.compiled is None:
        return _yaw_search_python(y, mean, prec, P_o, h_o, axis, theta0, prior)
    theta, b, cost, data, W, tr = kernels.compiled.yaw_search(
        np.ascontiguousarray(y), np.ascontiguousarray(mean), np.ascontiguousarray(prec), np.ascontiguousarray(P_o),
        np.ascontiguousarray(h_o), int(axis), _prior_args(prior), float(theta0), _LEVELS)
    return YawSearch(theta, np.array(b), cost, data, np.array(W).reshape(3, 3), tr)


def _prior_args(prior: Prior | None) -> tuple | None:
    """A :class:`Prior` as the compiled kernels read it (precision and mean as floats, the yaw's mean and variance)."""
    if prior is None:
        return None
    return prior.precision.ravel().tolist(), prior.mean.tolist(), prior.yaw_mean, prior.yaw_var


def _yaw_search_python(y: np.ndarray, mean: np.ndarray, prec: np.ndarray, P_o: np.ndarray, h_o: np.ndarray,
                       axis: int, theta0: float, prior: Prior | None = None) -> YawSearch:
    """:func:`_yaw_search` in numpy (the reference of the compiled kernel)."""
    best = theta0
    m = y.shape[0]
    data = _YawData.of(y, mean, prec, P_o, h_o, axis)
    for (n, half), steps in zip(YAW_LEVELS, LEVEL_STEPS, strict=True):
        thetas = best + np.linspace(-half, half, n, endpoint=half < math.pi)
        stride = max(1, m // steps)
        costs, _ = _yaw_costs(thetas, data.every(stride), prior, m / len(range(0, m, stride)))
        k = int(np.argmin(costs))
        best = float(thetas[k]) if half >= math.pi else _parabola_vertex(thetas, costs, k)
    at = np.array([best])
    W, v, gsg, tr = _yaw_terms(at, data)
    cost, b, data_cost = _costs_of(W, v, gsg, at, prior)
    return YawSearch(best, b[0], float(cost[0]), float(data_cost[0]), W[0], float(tr[0]))


def _others(world: list, f: int, mean: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The summed world precision and information of every frame but f (zeros, of the shapes ``mean`` (m, D) implies,
    when there is none)."""
    others = [w for g, w in enumerate(world) if g != f]
    if not others:
        m, D = mean.shape
        return np.zeros((m, D, D)), np.zeros((m, D))
    return sum(P for P, _ in others), sum(h for _, h in others)


def _planar_update(y: np.ndarray, mean: np.ndarray, prec: np.ndarray, others: tuple[np.ndarray, np.ndarray],
                   axis: int, current: Frame, prior: Prior | None = None) -> tuple[ProcrustesResult, float, float]:
    """A frame's yaw and origin by the global search of :func:`_yaw_search`, the other frames held (``others``:
    their summed world precision and information, :func:`_others`): its fit, the weight share of the observed
    steps and the data cost at the result."""
    P_o, h_o = others
    i, j = [k for k in range(3) if k != axis]
    found = _yaw_search(y, mean, prec, P_o, h_o, axis, math.atan2(current.A[j, i], current.A[i, i]), prior)
    c, s = math.cos(found.theta), math.sin(found.theta)
    A = np.eye(3)
    A[i, i] = A[j, j] = c
    A[j, i], A[i, j] = s, -s
    W = found.W  # Σ_t P_f P_t⁻¹ P_f at the yaw found: the normal matrix; its in-plane block fixes the turn
    sv = plane_singular_values(W[i, i], W[i, j], W[j, i], W[j, j])  # its eigenvalues (symmetric, PSD) ...
    sv = np.sqrt(np.maximum(sv, 0.0))  # ... and their roots
    share = float((W[0, 0] + W[1, 1] + W[2, 2]) / found.trace_f)
    return ProcrustesResult(A, found.origin, 1.0, max(found.cost, 0.0) / y.shape[0], sv), share, found.data_cost


def infer_partial_frames(names: Sequence[str], means: np.ndarray, precisions: np.ndarray, y: np.ndarray,
                         frames: Mapping[str, Frame], unknown: Sequence[str], *, scaling: bool,
                         reflection: bool, axis: int | None, max_iter: int = 10, tol_m: float = 5e-4,
                         tol_rad: float = 1e-3, priors: Mapping[str, Prior] | None = None
                         ) -> tuple[dict[str, Frame], dict[str, ProcrustesResult], PartialTrace]:
    """The ``unknown`` frames that make the observed first steps most likely (module docstring).

    Args:
        names: the model's F frame names; means (F, T, D), precisions (F, T, D, D) local
            (a fitted :class:`tpinfer.TaskDrivenModel`'s ``means_`` / ``precisions_``).
        y: (m, D) the observed movement on the model's first m steps (m <= T), in [m].
        frames: a frame for every name: the known ones and the start of the unknown ones.
        unknown: the names to infer.
        scaling, reflection, axis: the Procrustes setting (:func:`tpinfer.procrustes.similarity_fit`).
        max_iter: the most sweeps; tol_m [m], tol_rad [rad]: a frame moving less counts as still.
        priors: ``{name: Prior}`` on the origins of unknown frames (:class:`Prior`), or None.
    Returns:
        (every frame, ``{unknown name: its last fit}`` (residual: mean squared distance of the
        observed points to the product mean [m²]; singular values: of the rotation block of
        the normal matrix, how well the observed steps determine the turn), :class:`PartialTrace`).
    """
    m = y.shape[0]
    cur = dict(frames)
    prior = dict(priors or {})
    idx = {n: i for i, n in enumerate(names)}
    mean, prec = means[:, :m], precisions[:, :m]
    planar = axis is not None and not scaling and not reflection
    if planar and len(unknown) == 1 and max_iter >= 1:  # one frame by the global yaw search, the others held
        f = idx[unknown[0]]
        rest = [i for i in range(len(names)) if i != f]
        others = (world_terms(mean[rest], prec[rest], [(cur[names[i]].A, cur[names[i]].b) for i in rest]) if rest
                  else _others([], 0, mean[f]))
        res, share_f, cost = _planar_update(y, mean[f], prec[f], others, axis, cur[unknown[0]], prior.get(unknown[0]))
        cur[unknown[0]] = Frame(res.A, res.b)
        return cur, {unknown[0]: res}, PartialTrace(1, True, {unknown[0]: share_f}, cost)
    world = [_world(cur[n].A, cur[n].b, mean[i], prec[i]) for i, n in enumerate(names)]
    fits: dict[str, ProcrustesResult] = {}
    share: dict[str, float] = {}
    it, converged, cost = 0, False, None  # cost: the data cost of the current frames, once known
    while it < max_iter and unknown:
        it += 1
        moved = False
        for name in unknown:
            f = idx[name]
            if planar:
                res, share[name], cost = _planar_update(y, mean[f], prec[f], _others(world, f, mean[f]), axis,
                                                        cur[name], prior.get(name))
                trial = _world(res.A, res.b, mean[f], prec[f]) if len(unknown) > 1 else None  # the others' next P_o
            else:
                res, share[name], trial, cost, new = _local_step(y, mean[f], prec[f], world, f, cur[name],
                                                                 (scaling, reflection, axis), prior.get(name), cost)
                if trial is None:
                    fits.setdefault(name, _held_fit(cur[name], res, y.shape[1]))
                    continue  # the re-linearised step would raise the cost: the frame stays where it is
            if planar:
                new = Frame(res.A, res.b)
            moved = moved or _moved(new, cur[name], tol_m, tol_rad)
            cur[name], fits[name] = new, res
            if trial is not None:
                world[f] = trial
        if not moved or (len(unknown) == 1 and planar):
            converged = True  # one frame by the global yaw search: the others held, nothing left to move
            break
    return cur, fits, PartialTrace(it, converged, share, _data_cost(y, world) if cost is None else cost)


def _local_step(y: np.ndarray, mean: np.ndarray, prec: np.ndarray, world: list, f: int, current: Frame,
                setting: tuple[bool, bool, int | None], prior: Prior | None, cost: float | None
                ) -> tuple[ProcrustesResult, float, tuple | None, float, Frame | None]:
    """One re-linearised step of frame f (:func:`_update`), taken only where it does not raise the objective
    (:func:`_descends`): (its fit, the weight share, its world terms or None where it is not taken, the data
    cost of the frames after it, the new frame or None). ``cost``: the data cost of the current frames, or None
    (computed here). Compiled for the in-plane design (D = 2, or a planar axis) when the kernels are."""
    scaling, reflection, axis = setting
    D = y.shape[1]
    if kernels.compiled is not None and ((D == 2 and axis is None) or (D == 3 and axis is not None)):
        P_o, h_o = _others(world, f, mean)
        P_new, h_new = np.empty_like(world[f][0]), np.empty_like(world[f][1])
        c = np.ascontiguousarray
        out = kernels.compiled.local_step(
            c(y), c(mean), c(prec), c(world[f][0]), c(world[f][1]), c(P_o), c(h_o), D,
            -1 if axis is None else int(axis), bool(scaling), _prior_args(prior), current.A.ravel().tolist(),
            current.b.tolist(), math.nan if cost is None else float(cost), P_new, h_new)
        if out is not None:  # else the normal matrix is singular: the least-squares solution below
            A, b, scale, resid, sv, share, taken, after, before = out
            res = ProcrustesResult(np.array(A).reshape(D, D), np.array(b), scale, resid, np.array(sv))
            new = Frame(scale * res.A, res.b)  # checked as the step below checks it (non-finite: a typed error)
            return (res, share, (P_new, h_new), after, new) if taken else (res, share, None, before, None)
    P_t = sum(P for P, _ in world)
    k = np.linalg.solve(P_t, sum(h for g, (_, h) in enumerate(world) if g != f)[..., None])[..., 0]
    res, share = _update(y, mean, P_t, world[f][0], k, axis, scaling, reflection, prior)
    trial = _world(res.scale * res.A, res.b, mean, prec)
    before = _data_cost(y, world) if cost is None else cost
    after = _data_cost(y, [trial if g == f else w for g, w in enumerate(world)])
    new = Frame(res.scale * res.A, res.b)
    if not _descends(before, after, current, new, prior, axis):
        return res, share, None, before, None
    return res, share, trial, after, new


def _data_cost(y: np.ndarray, world: list) -> float:
    """``Σ_t (y_t - μ_t)ᵀ P_t (y_t - μ_t)`` under the frames' world precisions and informations."""
    P_t = sum(P for P, _ in world)
    e = y - np.linalg.solve(P_t, sum(h for _, h in world)[..., None])[..., 0]
    return float(np.einsum("ti,tij,tj->", e, P_t, e))


def _prior_cost(frame: Frame, prior: Prior | None, axis: int | None) -> float:
    """The prior's terms at ``frame``: its origin's, and with a planar ``axis`` its angle's."""
    if prior is None:
        return 0.0
    d = frame.b - prior.mean
    cost = float(d @ prior.precision @ d)
    if axis is not None:
        i, j = [k for k in range(3) if k != axis]
        cost += float(prior.yaw_cost(np.array([math.atan2(frame.A[j, i], frame.A[i, i])]))[0])
    return cost


def _descends(before: float, after: float, old: Frame, new: Frame, prior: Prior | None, axis: int | None) -> bool:
    """Whether moving a frame from ``old`` to ``new`` (the data cost ``before`` and ``after``) does not raise the
    objective (the data cost plus the frame's prior terms; the re-linearised step of :func:`_update` holds the
    precisions fixed, so it can overshoot where they turn with the frame)."""
    return after + _prior_cost(new, prior, axis) <= before + _prior_cost(old, prior, axis)


def _held_fit(frame: Frame, step: ProcrustesResult, dim: int) -> ProcrustesResult:
    """A fit record of a frame the search kept where it was: its own rotation and scale, the step's
    residual and singular values (how well the observed steps determine the turn there)."""
    scale = abs(float(np.linalg.det(frame.A))) ** (1.0 / dim)
    return ProcrustesResult(frame.A / scale, frame.b, scale, step.residual, step.singular_values)


def yaw_cost_curve(names: Sequence[str], means: np.ndarray, precisions: np.ndarray, y: np.ndarray,
                   frames: Mapping[str, Frame], name: str, thetas: np.ndarray, axis: int,
                   prior: Prior | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The planar search's cost of frame ``name`` at each yaw of ``thetas`` [rad], the other frames held.

    The diagnostic of how much the observed steps ``y`` (m, D) say about one frame's yaw:
    ``min_b Σ_t (y_t - μ_t)ᵀ P_t (y_t - μ_t)`` (the data term of :func:`infer_partial_frames`,
    with a ``prior`` its terms added), arguments as there. Returns (costs (K,), origins (K, D)).
    """
    m = y.shape[0]
    f = list(names).index(name)
    others = [i for i in range(len(names)) if i != f]
    if others:
        P_o, h_o = world_terms(means[others, :m], precisions[others, :m],
                               [(frames[names[i]].A, frames[names[i]].b) for i in others])
    else:
        P_o, h_o = np.zeros((m, 3, 3)), np.zeros((m, 3))
    thetas = np.asarray(thetas, dtype=np.float64)
    if kernels.compiled is not None:
        costs, origins = np.empty(thetas.shape[0]), np.empty((thetas.shape[0], 3))
        kernels.compiled.yaw_costs(np.ascontiguousarray(y), np.ascontiguousarray(means[f, :m]),
                                   np.ascontiguousarray(precisions[f, :m]), np.ascontiguousarray(P_o),
                                   np.ascontiguousarray(h_o), int(axis), _prior_args(prior),
                                   np.ascontiguousarray(thetas), costs, origins)
        return costs, origins
    data = _YawData.of(y, means[f, :m], precisions[f, :m], P_o, h_o, axis)
    return _yaw_costs(thetas, data, prior)


def mean_frame(frames: Sequence[Frame], axis: int | None) -> Frame:
    """The average of demonstration frames: mean origin, rotation nearest the mean matrix.

    With a planar ``axis`` the rotation is the one about that axis at the circular mean angle
    (scaled or mirrored training frames: the mean matrix is kept as it is).
    """
    return mean_frame_of(np.array([fr.A for fr in frames]), np.array([fr.b for fr in frames]),
                         all(fr.is_rotation() for fr in frames), axis)


def mean_frame_of(A: np.ndarray, b: np.ndarray, rotations: bool, axis: int | None) -> Frame:
    """:func:`mean_frame` from the frames' matrices ``A`` (N, D, D) and origins ``b`` (N, D); ``rotations``: every
    ``A`` is a rotation."""
    A = np.mean(A, axis=0)
    b = np.mean(b, axis=0)
    if not rotations:
        return Frame(A, b)
    if axis is not None:
        i, j = [k for k in range(3) if k != axis]
        theta = math.atan2(A[j, i] - A[i, j], A[i, i] + A[j, j])
        R = np.eye(3)
        R[i, i] = R[j, j] = math.cos(theta)
        R[j, i], R[i, j] = math.sin(theta), -math.sin(theta)
        return Frame(R, b)
    U, _, Vt = np.linalg.svd(A)
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1.0
        R = U @ Vt
    return Frame(R, b)


__all__ = ["PRIOR_FLOOR_M", "PRIOR_FLOOR_RAD", "PartialTrace", "Prior", "YawSearch", "infer_partial_frames",
           "mean_frame", "mean_frame_of", "yaw_cost_curve"]
