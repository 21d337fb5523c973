"""Batched inverses and products of many small symmetric matrices (D = 2, 3) in closed form.

``numpy.linalg.inv`` on a (..., 3, 3) stack costs about 0.6 µs per matrix
(LAPACK call per matrix); the adjugate formula over the whole stack, one
element-wise operation per cofactor, costs a few ns per matrix. The retrieval
(eq 3.5-3.6) and the partial-observation search invert thousands of 3 x 3
precisions per prediction. The matrices here are symmetric positive definite
(regularised covariances and precisions, eq 3.1, condition numbers around 1e4):
up to a condition number of 1e6 the adjugate agrees with ``numpy.linalg.inv``
to a relative 1e-8 (tests/test_small_linalg.py); D > 3 goes to numpy. The
retrieval (:func:`tpinfer.retrieval.fuse`) and the partial-observation search use it.

**Component-first stacks** (``*_cf``): a stack of 3 x 3 matrices stored as
(3, 3, ...) and of vectors as (3, ...), the stack's own axes last. Each
element-wise operation then runs over one long contiguous inner loop instead
of a loop of length 3: a product of two stacks of 24 x 35 matrices takes 25 µs
instead of 176 µs (measured on this project's CPU), the whole yaw-cost evaluation
of the partial-observation search 350 µs instead of 530 µs. They do the same
operations in the same order as :func:`inv_sym`, :func:`matmul` and
:func:`matvec`, so they give the same numbers bit for bit
(tests/test_small_linalg.py); the partial-observation search uses them, the
(..., D, D) forms stay the general ones (any D).
"""

from __future__ import annotations

import numpy as np


def inv_sym(P: np.ndarray) -> np.ndarray:
    """Inverse of every symmetric (..., D, D) matrix of a stack (the adjugate over the determinant, D <= 3)."""
    D = P.shape[-1]
    if D == 3:
        a, b, c = P[..., 0, 0], P[..., 0, 1], P[..., 0, 2]
        d, e, f = P[..., 1, 1], P[..., 1, 2], P[..., 2, 2]
        A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
        Dd, E, F = a * f - c * c, b * c - a * e, a * d - b * b
        det = a * A + b * B + c * C
        out = np.empty(P.shape)
        r = 1.0 / det
        out[..., 0, 0], out[..., 1, 1], out[..., 2, 2] = A * r, Dd * r, F * r
        out[..., 0, 1] = out[..., 1, 0] = B * r
        out[..., 0, 2] = out[..., 2, 0] = C * r
        out[..., 1, 2] = out[..., 2, 1] = E * r
        return out
    if D == 2:
        a, b, d = P[..., 0, 0], P[..., 0, 1], P[..., 1, 1]
        r = 1.0 / (a * d - b * b)
        out = np.empty(P.shape)
        out[..., 0, 0], out[..., 1, 1] = d * r, a * r
        out[..., 0, 1] = out[..., 1, 0] = -b * r
        return out
    return np.linalg.inv(P)


def matvec(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``M @ v`` for stacks (..., D, D) and (..., D), broadcast, by element-wise products."""
    if M.shape[-1] > 3:
        return np.einsum("...ij,...j->...i", M, v)
    out = M[..., :, 0] * v[..., None, 0]
    for k in range(1, M.shape[-1]):
        out += M[..., :, k] * v[..., None, k]
    return out


def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` for stacks of (..., D, D) matrices (D <= 3), broadcast, by element-wise products."""
    if A.shape[-1] > 3:
        return A @ B
    out = A[..., :, 0, None] * B[..., None, 0, :]
    for k in range(1, A.shape[-1]):
        out += A[..., :, k, None] * B[..., None, k, :]
    return out


def inv_sym_cf(P: np.ndarray) -> np.ndarray:
    """:func:`inv_sym` of a component-first stack (3, 3, ...) of symmetric matrices (upper triangle read)."""
    a, b, c = P[0, 0], P[0, 1], P[0, 2]
    d, e, f = P[1, 1], P[1, 2], P[2, 2]
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
    Dd, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * A + b * B + c * C
    out = np.empty(P.shape)
    r = 1.0 / det
    out[0, 0], out[1, 1], out[2, 2] = A * r, Dd * r, F * r
    out[0, 1] = out[1, 0] = B * r
    out[0, 2] = out[2, 0] = C * r
    out[1, 2] = out[2, 1] = E * r
    return out


def matvec_cf(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`matvec` of component-first stacks: ``M`` (3, 3, ...) times ``v`` (3, ...), broadcast."""
    out = M[:, 0] * v[0]
    out += M[:, 1] * v[1]
    out += M[:, 2] * v[2]
    return out


def matmul_cf(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """:func:`matmul` of component-first stacks (3, 3, ...), broadcast."""
    out = A[:, 0, None] * B[None, 0]
    out += A[:, 1, None] * B[None, 1]
    out += A[:, 2, None] * B[None, 2]
    return out


__all__ = ["inv_sym", "inv_sym_cf", "matmul", "matmul_cf", "matvec", "matvec_cf"]
