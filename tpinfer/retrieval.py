"""Movement retrieval by the product of Gaussians (thesis §3.4, eq 3.3-3.6) on plain arrays.

:func:`tpinfer.tp_inference.retrieve` applies it to a fitted
:class:`tpinfer.task_driven.TaskDrivenModel`; the leave-one-out choice of λ
(:mod:`tpinfer.reg_rule`) applies it to fold statistics without building models.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tpinfer import kernels
from tpinfer.frames import Frame
from tpinfer.small_linalg import inv_sym


def retrieve_arrays(frame_names: Sequence[str], means: np.ndarray, precisions: np.ndarray,
                    frames: Mapping[str, Frame]) -> tuple[np.ndarray, np.ndarray]:
    """Eq 3.3-3.6 from local per-step means and precisions, vectorised over all T steps.

    Every frame's per-step Gaussian is mapped to world, ``μ̂ = A μ + b`` (eq 3.3)
    and ``Σ̂ = A Σ Aᵀ`` (eq 3.4, corrected), and the frames are fused per step by
    the product of Gaussians, ``Σ = (Σ_j Σ̂_j⁻¹)⁻¹`` (eq 3.6) and
    ``μ = Σ Σ_j Σ̂_j⁻¹ μ̂_j`` (eq 3.5). The precisions are mapped directly,
    ``Σ̂⁻¹ = A⁻ᵀ Σ⁻¹ A⁻¹``.

    Blending by λ (eq 3.1): no frame is ever fully trusted. With rotation frames,
    at a step where frame r saw zero variance (its Gaussian is N(μ̂_r, λI)) and
    frame o saw raw variances c_i, the result is
    ``μ = μ̂_r + K (μ̂_o - μ̂_r)`` with K's eigenvalues ``λ / (c_i + 2λ)``: between
    ``λ/(c_max + 2λ)`` and ``λ/(c_min + 2λ) <= 1/2`` of the gap, towards frame o.
    As λ → 0 the retrieval reproduces the exact frame; with the thesis' λ = 1e-3 m²
    and c of a few cm² it moves a noticeable fraction of the gap.

    The fused precision is inverted in closed form (:func:`tpinfer.small_linalg.inv_sym`, the
    adjugate, D <= 3; LAPACK for larger D): a per-matrix LAPACK call was half of the retrieval's
    time. The two agree to rounding at the condition numbers of eq 3.1's regularised precisions:
    measured on the fitted robot models of the four tasks (tp-planar, tp-em, tp-auto; Test 2,
    seed 0), condition numbers up to 7.6e3 and a relative difference up to 1.2e-13
    (tests/test_small_linalg.py checks 1e-8 up to 1e6).

    Args:
        frame_names: the F frame names, in the order of ``means``.
        means: (F, T, D) local means; precisions: (F, T, D, D) local precisions.
        frames: a :class:`Frame` for every name (not validated here).
    Returns:
        mean (T, D), covariance (T, D, D), in the data's units (squared).
    """
    return fuse(frame_names, means, precisions, {name: (frames[name].A, frames[name].b) for name in frame_names})


def fuse(frame_names: Sequence[str], means: np.ndarray, precisions: np.ndarray,
         frames: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`retrieve_arrays` with every frame given as its ``(A, b)`` pair (no :class:`Frame` built).

    With the compiled kernels (:mod:`tpinfer.kernels`; D = 2, 3) the world terms and their product are
    computed in C (``A⁻¹`` by its adjugate): :func:`fuse_python`'s arithmetic, to rounding.
    """
    return product_gaussian(*world_terms(means, precisions, [frames[name] for name in frame_names]))


def fuse_python(frame_names: Sequence[str], means: np.ndarray, precisions: np.ndarray,
                frames: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`fuse` in numpy (the reference of the compiled kernels)."""
    return product_gaussian_python(*world_terms_python(means, precisions, [frames[name] for name in frame_names]))


def world_terms(means: np.ndarray, precisions: np.ndarray, frames: Sequence[tuple[np.ndarray, np.ndarray]]
                ) -> tuple[np.ndarray, np.ndarray]:
    """The summed world precisions ``Σ_f A_f⁻ᵀ P_f A_f⁻¹`` (T, D, D) and informations ``Σ_f P_w,f (A_f m_f + b_f)``
    (T, D) of F frames' per-step Gaussians (eq 3.3-3.4): ``means`` (F, T, D), ``precisions`` (F, T, D, D), one
    ``(A, b)`` per frame; compiled when the kernels are (D = 2, 3), else :func:`world_terms_python`."""
    F, T, D = means.shape
    if kernels.compiled is None or D not in (2, 3):
        return world_terms_python(means, precisions, frames)
    A = np.empty((F, D, D))
    b = np.empty((F, D))
    for f, (A_f, b_f) in enumerate(frames):
        A[f], b[f] = A_f, b_f
    P, h = np.empty((T, D, D)), np.empty((T, D))
    kernels.compiled.world(np.ascontiguousarray(means), np.ascontiguousarray(precisions), A, b, D, False, False, P, h)
    return P, h


def world_terms_python(means: np.ndarray, precisions: np.ndarray, frames: Sequence[tuple[np.ndarray, np.ndarray]]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`world_terms` in numpy (the reference of the compiled kernel)."""
    prec_sum = None
    info = None
    for f, (A, b) in enumerate(frames):
        a_inv = np.linalg.inv(A)
        prec = a_inv.T @ precisions[f] @ a_inv  # (T, D, D)
        mu = means[f] @ A.T + b  # (T, D)
        contrib = np.einsum("tij,tj->ti", prec, mu)
        prec_sum = prec if prec_sum is None else prec_sum + prec
        info = contrib if info is None else info + contrib
    return prec_sum, info


def product_gaussian(prec_sum: np.ndarray, info: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq 3.5-3.6 from the summed world precisions (T, D, D) and informations ``Σ_j P_j μ_j`` (T, D):
    the mean (T, D) and the covariance (T, D, D); compiled when the kernels are (D = 2, 3)."""
    T, D = info.shape
    if kernels.compiled is None or D not in (2, 3):
        return product_gaussian_python(prec_sum, info)
    mean, cov = np.empty((T, D)), np.empty((T, D, D))
    kernels.compiled.product(np.ascontiguousarray(prec_sum), np.ascontiguousarray(info), D, mean, cov)
    return mean, cov


def product_gaussian_python(prec_sum: np.ndarray, info: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`product_gaussian` in numpy (the reference of the compiled kernel)."""
    cov = inv_sym(prec_sum)  # D <= 3: symmetric by construction (the upper triangle's cofactors)
    if cov.shape[-1] > 3:
        cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    return np.einsum("tij,tj->ti", cov, info), cov


__all__ = ["fuse", "fuse_python", "product_gaussian", "product_gaussian_python", "retrieve_arrays", "world_terms",
           "world_terms_python"]
