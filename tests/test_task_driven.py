"""The task-driven model (thesis §3.2): local Gaussians per frame and step, eq 3.1, eq 3.2."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from tpinfer import Frame, InsufficientDataError, NotFittedError, ParameterError, ShapeError, UnknownFrameError
from tpinfer.task_driven import THESIS_REG, TaskDrivenModel

N, T, D = 5, 30, 3


def data(seed=0, dim=D):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)
    base = np.stack([np.sin(3 * t), np.cos(2 * t), t], axis=1)[:, :dim]
    X = base + rng.normal(scale=0.05, size=(N, T, dim))
    frames = []
    for _ in range(N):
        A = np.linalg.qr(rng.normal(size=(dim, dim)))[0]
        A *= np.sign(np.linalg.det(A))
        frames.append({"a": Frame(A, rng.normal(size=dim)), "b": Frame(2.0 * np.eye(dim), np.ones(dim))})
    return X, frames


def test_local_points_means_and_covariances():
    X, frames = data()
    m = TaskDrivenModel(("a", "b")).fit(X, frames)
    assert m.reg == THESIS_REG == 1e-3
    assert m.frame_names_ == ("a", "b")
    for n in range(N):
        A, b = frames[n]["a"].A, frames[n]["a"].b
        np.testing.assert_allclose(m.local_[0, n], np.linalg.solve(A, (X[n] - b).T).T, atol=1e-12)
        np.testing.assert_allclose(m.local_[1, n], (X[n] - 1.0) / 2.0, atol=1e-12)
    t = 7
    np.testing.assert_allclose(m.means_[0, t], m.local_[0, :, t].mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(m.covs_[0, t], np.cov(m.local_[0, :, t].T) + 1e-3 * np.eye(D), atol=1e-12)
    np.testing.assert_allclose(m.precisions_[1, t] @ m.covs_[1, t], np.eye(D), atol=1e-9)


def test_eq_3_1_n_keep():
    X, frames = data(1)
    m = TaskDrivenModel(("a",), n_keep=1, reg=1e-4).fit(X, frames[:])
    ev = np.linalg.eigvalsh(m.covs_[0])  # (T, D) ascending
    np.testing.assert_allclose(ev[:, :2], 1e-4, atol=1e-12)  # all but the largest dropped, + λ
    raw = np.linalg.eigvalsh(np.cov(m.local_[0, :, 3].T))
    assert ev[3, 2] == pytest.approx(raw[-1] + 1e-4)


def test_eq_3_2_weights():
    X, frames = data(2)
    m = TaskDrivenModel(("a", "b")).fit(X, frames)
    assert m.weights_.shape == (2, N, T)
    np.testing.assert_allclose(m.weights_.reshape(2, -1).sum(axis=1), 1.0, atol=1e-12)
    f, t = 1, 11
    dens = np.array([[multivariate_normal(m.means_[f, s], m.covs_[f, s]).pdf(m.local_[f, n, s]) for s in range(T)]
                     for n in range(N)])
    np.testing.assert_allclose(m.weights_[f], dens / dens.sum(), rtol=1e-9)
    np.testing.assert_allclose(m.step_weights_[f], m.weights_[f].sum(axis=0))
    expect = (m.weights_[f, :, t, None] * m.local_[f, :, t]).sum(axis=0) / m.step_weights_[f, t]
    np.testing.assert_allclose(m.weighted_means_[f, t], expect, atol=1e-12)


def test_weights_are_high_where_the_frame_sees_little_variance():
    """Half the steps are exact in frame 'b' (zero variance): those get nearly all of b's weight."""
    X, frames = data(3)
    local = np.linspace(0, 1, T)[:, None] * np.ones(D)
    for n in range(N):
        X[n, T // 2:] = frames[n]["b"].apply(local[T // 2:])
    m = TaskDrivenModel(("b",), reg=1e-6).fit(X, frames)
    assert m.step_weights_[0, T // 2:].sum() > 0.999


def test_log_space_weights_do_not_overflow():
    """λ = 1e-250 and zero variance: each density is ~1e375 (inf in float64); log space copes."""
    _, frames = data(4)
    X = np.stack([np.broadcast_to(fr["a"].b, (T, D)) for fr in frames])  # every point at the origin
    m = TaskDrivenModel(("a",), reg=1e-250).fit(X, frames)
    with np.errstate(over="ignore"):
        assert not np.isfinite(np.exp(-0.5 * D * np.log(2 * np.pi * 1e-250)))  # the naive density overflows
    assert np.all(np.isfinite(m.weights_))
    np.testing.assert_allclose(m.weights_, 1.0 / (N * T), rtol=1e-12)


def test_world_gaussians_eq_3_3_3_4():
    X, frames = data(5)
    m = TaskDrivenModel(("a", "b")).fit(X, frames)
    fr = {"a": Frame(np.diag([1.0, 2.0, 3.0]), [1.0, 0.0, 0.0]), "b": Frame.identity(3)}
    mus, covs = m.world_gaussians(fr)
    np.testing.assert_allclose(mus[0], m.means_[0] * [1, 2, 3] + [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(covs[0, 4], np.diag([1, 2, 3]) @ m.covs_[0, 4] @ np.diag([1, 2, 3]), atol=1e-12)


def test_two_dimensional_data():
    X, frames = data(6, dim=2)
    m = TaskDrivenModel(("a", "b")).fit(X, frames)
    assert m.covs_.shape == (2, T, 2, 2)


def test_bad_input():
    X, frames = data(7)
    with pytest.raises(InsufficientDataError):
        TaskDrivenModel(("a",)).fit(X[:0], frames[:0])
    one = TaskDrivenModel(("a",), reg=1e-3).fit(X[:1], frames[:1])  # a leave-one-out fold of two: λ I (eq 3.1)
    np.testing.assert_array_equal(one.covs_, np.broadcast_to(1e-3 * np.eye(3), one.covs_.shape))
    with pytest.raises(ShapeError):
        TaskDrivenModel(("a",)).fit(X[0], frames)
    with pytest.raises(ShapeError):
        TaskDrivenModel(("a",)).fit(X, frames[:2])
    with pytest.raises(UnknownFrameError, match="demonstration 0: missing frame 'c'"):
        TaskDrivenModel(("a", "c")).fit(X, frames)
    for kw in ({"reg": 0.0}, {"reg": -1.0}, {"reg": np.inf}, {"n_keep": 0}, {"n_keep": 4}):
        with pytest.raises(ParameterError):
            TaskDrivenModel(("a",), **kw).fit(X, frames)
    with pytest.raises(ParameterError):
        TaskDrivenModel(("a", "a")).fit(X, frames)
    with pytest.raises(NotFittedError):
        TaskDrivenModel(("a",)).index("a")
    m = TaskDrivenModel(("a",)).fit(X, frames)
    with pytest.raises(UnknownFrameError, match="has \\['a'\\]"):
        m.index("zz")
