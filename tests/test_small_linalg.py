"""Closed-form batched inverses (tpinfer.small_linalg) against numpy."""

import numpy as np
import pytest

from tpinfer.small_linalg import inv_sym, inv_sym_cf, matmul, matmul_cf, matvec, matvec_cf


@pytest.mark.parametrize("D", [2, 3, 4])
def test_inv_sym_matches_numpy_on_spd_stacks_up_to_high_condition(D):
    rng = np.random.default_rng(D)
    Q = np.linalg.qr(rng.normal(size=(500, D, D)))[0]
    eig = 10.0 ** rng.uniform(-4, 2, size=(500, D))  # condition numbers up to 1e6 (λ-regularised precisions: ~1e4)
    P = Q @ (eig[..., None] * np.swapaxes(Q, -1, -2))
    P = 0.5 * (P + np.swapaxes(P, -1, -2))
    ref = np.linalg.inv(P)
    got = inv_sym(P)
    rel = np.linalg.norm(got - ref, axis=(-2, -1)) / np.linalg.norm(ref, axis=(-2, -1))
    assert rel.max() < 1e-8
    assert np.allclose(got @ P, np.eye(D), atol=1e-6)


def test_matvec_broadcasts_like_matmul():
    rng = np.random.default_rng(0)
    M, v = rng.normal(size=(4, 7, 3, 3)), rng.normal(size=(7, 3))
    assert np.allclose(matvec(M, v), (M @ v[..., None])[..., 0])


def test_matmul_broadcasts_like_matmul():
    rng = np.random.default_rng(1)
    A, B = rng.normal(size=(4, 7, 3, 3)), rng.normal(size=(7, 3, 3))
    assert np.allclose(matmul(A, B), A @ B)
    A2, B2 = rng.normal(size=(5, 2, 2)), rng.normal(size=(5, 2, 2))
    assert np.allclose(matmul(A2, B2), A2 @ B2) and np.allclose(matvec(A2, B2[:, 0]), (A2 @ B2[:, 0, :, None])[..., 0])


def test_component_first_forms_give_the_same_numbers_bit_for_bit():
    rng = np.random.default_rng(2)
    A, B, v = rng.normal(size=(6, 11, 3, 3)), rng.normal(size=(6, 11, 3, 3)), rng.normal(size=(6, 11, 3))
    S = A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(3)

    def cf(X):  # (..., 3, 3) -> (3, 3, ...)
        return np.moveaxis(X, (-2, -1), (0, 1))

    assert np.array_equal(cf(matmul(A, B)), matmul_cf(cf(A), cf(B)))
    assert np.array_equal(np.moveaxis(matvec(A, v), -1, 0), matvec_cf(cf(A), np.moveaxis(v, -1, 0)))
    assert np.array_equal(cf(inv_sym(S)), inv_sym_cf(cf(S)))
