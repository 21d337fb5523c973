"""Weighted Procrustes (thesis §2.2, eq 2.2-2.12)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tpinfer import DegenerateInputError, NonFiniteError, ParameterError, ShapeError, TPInferError, procrustes


def random_rotation(rng, D):
    if D == 3:
        return Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    a = rng.uniform(-np.pi, np.pi)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def objective(res, X, Y, w):
    w = w / w.sum()
    r = Y - (res.scale * X @ res.A.T + res.b)
    return float(w @ np.sum(r**2, axis=1))


@pytest.mark.parametrize("D", [2, 3])
@pytest.mark.parametrize("seed", range(5))
def test_exact_recovery_with_scale(D, seed):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(30, D))
    R, b, s = random_rotation(rng, D), rng.normal(size=D) * 2, rng.uniform(0.2, 5.0)
    Y = s * X @ R.T + b
    res = procrustes(X, Y, rng.uniform(0.1, 1.0, size=30), scaling=True)
    np.testing.assert_allclose(res.A, R, atol=1e-10)
    np.testing.assert_allclose(res.b, b, atol=1e-10)
    assert res.scale == pytest.approx(s, rel=1e-10)
    assert res.residual < 1e-20
    np.testing.assert_allclose(res.apply(X), Y, atol=1e-10)


@pytest.mark.parametrize("D", [2, 3])
def test_rigid_recovery_keeps_unit_scale(D):
    rng = np.random.default_rng(1)
    X = rng.normal(size=(20, D))
    R, b = random_rotation(rng, D), rng.normal(size=D)
    res = procrustes(X, 1.5 * X @ R.T + b)  # scaled data, rigid fit: rotation still right, scale 1
    assert res.scale == 1.0
    np.testing.assert_allclose(res.A, R, atol=1e-10)
    assert res.residual > 1e-3


@pytest.mark.parametrize("D", [2, 3])
def test_reflection_only_when_allowed(D):
    rng = np.random.default_rng(2)
    X = rng.normal(size=(25, D))
    M = random_rotation(rng, D) @ np.diag([1.0] * (D - 1) + [-1.0])  # mirrored, det -1
    Y = X @ M.T + 0.3
    proper = procrustes(X, Y)
    assert np.linalg.det(proper.A) == pytest.approx(1.0)
    assert proper.residual > 1e-3
    mirrored = procrustes(X, Y, reflection=True)
    np.testing.assert_allclose(mirrored.A, M, atol=1e-10)
    assert mirrored.residual < 1e-20


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), D=st.sampled_from([2, 3]), n=st.integers(4, 40),
       scaling=st.booleans())
def test_property_proper_rotation_and_optimal(seed, D, n, scaling):
    """Random pairs: det +1, orthonormal A, and no worse than scipy's weighted Kabsch or the identity."""
    rng = np.random.default_rng(seed)
    X, Y = rng.normal(size=(n, D)), rng.normal(size=(n, D))
    w = rng.uniform(0.05, 1.0, size=n)
    res = procrustes(X, Y, w, scaling=scaling)
    np.testing.assert_allclose(res.A.T @ res.A, np.eye(D), atol=1e-10)
    assert np.linalg.det(res.A) == pytest.approx(1.0, abs=1e-10)
    assert res.scale > 0
    assert res.residual == pytest.approx(objective(res, X, Y, w), rel=1e-9, abs=1e-15)
    wn = w / w.sum()
    Xc, Yc = X - wn @ X, Y - wn @ Y
    if D == 3 and not scaling:
        rot, _ = Rotation.align_vectors(Yc, Xc, weights=w)
        ref = rot.as_matrix()
        ref_obj = float(wn @ np.sum((Yc - Xc @ ref.T) ** 2, axis=1))
        assert res.residual <= ref_obj + 1e-9
    ident = float(wn @ np.sum((Yc - Xc) ** 2, axis=1))
    assert res.residual <= ident + 1e-9


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), D=st.sampled_from([2, 3]))
def test_property_noisy_recovery(seed, D):
    """Small noise gives a small error in the recovered transform."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(50, D))
    R, b = random_rotation(rng, D), rng.normal(size=D)
    Y = X @ R.T + b + rng.normal(scale=1e-4, size=X.shape)
    res = procrustes(X, Y)
    assert np.abs(res.A - R).max() < 1e-2
    assert np.abs(res.b - b).max() < 1e-2


@pytest.mark.parametrize("D", [2, 3])
def test_zero_weight_point_does_not_move_the_answer(D):
    rng = np.random.default_rng(3)
    X = rng.normal(size=(15, D))
    Y = X @ random_rotation(rng, D).T + 1.0 + rng.normal(scale=0.05, size=X.shape)
    w = rng.uniform(0.2, 1.0, size=15)
    base = procrustes(X, Y, w, scaling=True)
    X2 = np.vstack([X, [[50.0] * D]])
    Y2 = np.vstack([Y, [[-80.0] * D]])
    res = procrustes(X2, Y2, np.append(w, 0.0), scaling=True)
    np.testing.assert_allclose(res.A, base.A, atol=1e-12)
    np.testing.assert_allclose(res.b, base.b, atol=1e-12)
    assert res.scale == pytest.approx(base.scale, rel=1e-12)
    # the same outlier with a positive weight does move it
    moved = procrustes(X2, Y2, np.append(w, 0.5), scaling=True)
    assert np.abs(moved.b - base.b).max() > 1e-2


def test_weights_are_normalised():
    rng = np.random.default_rng(4)
    X, Y = rng.normal(size=(12, 3)), rng.normal(size=(12, 3))
    w = rng.uniform(0.1, 1, size=12)
    a, b = procrustes(X, Y, w), procrustes(X, Y, 1000.0 * w)
    np.testing.assert_allclose(a.A, b.A, atol=1e-12)
    assert a.residual == pytest.approx(b.residual, rel=1e-12)


@pytest.mark.parametrize("axis, k", [("z", 2), ("x", 0), (1, 1)])
def test_planar_axis_keeps_the_axis(axis, k):
    rng = np.random.default_rng(5)
    X = rng.normal(size=(20, 3))
    tilt = random_rotation(rng, 3)  # a general rotation: the planar fit must still keep the axis
    res = procrustes(X, X @ tilt.T + 0.5, planar_axis=axis)
    e = np.eye(3)[k]
    np.testing.assert_allclose(res.A @ e, e, atol=1e-12)
    np.testing.assert_allclose(e @ res.A, e, atol=1e-12)
    assert np.linalg.det(res.A) == pytest.approx(1.0)
    # a rotation about that axis is recovered exactly
    a = rng.uniform(-np.pi, np.pi)
    i, j = [m for m in range(3) if m != k]
    R = np.eye(3)
    R[i, i] = R[j, j] = np.cos(a)
    R[i, j], R[j, i] = -np.sin(a), np.sin(a)
    res = procrustes(X, X @ R.T + [0.1, -0.2, 0.3], planar_axis=axis)
    np.testing.assert_allclose(res.A, R, atol=1e-12)
    np.testing.assert_allclose(res.b, [0.1, -0.2, 0.3], atol=1e-12)


def test_planar_axis_with_scale():
    rng = np.random.default_rng(6)
    X = rng.normal(size=(20, 3))
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    res = procrustes(X, 2.0 * X @ R.T, planar_axis="z", scaling=True)
    np.testing.assert_allclose(res.A, R, atol=1e-12)
    assert res.scale == pytest.approx(2.0)


def test_collinear_points_raise_in_3d_but_planar_fallback_is_determined():
    t = np.linspace(0.0, 1.0, 10)
    X = np.stack([t, 0.5 * t, np.zeros_like(t)], axis=1)  # a line in the table plane
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    Y = X @ R.T + [0.2, 0.1, 0.0]
    with pytest.raises(DegenerateInputError, match="undetermined"):
        procrustes(X, Y)
    res = procrustes(X, Y, planar_axis="z")
    np.testing.assert_allclose(res.A, R, atol=1e-12)
    # in 2-D a line fixes the rotation (det +1 chooses between the two candidates)
    res2 = procrustes(X[:, :2], Y[:, :2])
    np.testing.assert_allclose(res2.A, R[:2, :2], atol=1e-12)
    with pytest.raises(DegenerateInputError):
        procrustes(X[:, :2], Y[:, :2], reflection=True)


def test_planar_points_in_3d_are_determined_with_det_correction():
    rng = np.random.default_rng(7)
    X = np.column_stack([rng.normal(size=(10, 2)), np.zeros(10)])  # coplanar
    R = random_rotation(rng, 3)
    res = procrustes(X, X @ R.T)
    np.testing.assert_allclose(res.A, R, atol=1e-10)
    with pytest.raises(DegenerateInputError):
        procrustes(X, X @ R.T, reflection=True)  # mirror through the plane is as good


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda X: (np.ones_like(X), X, None), "equal"),
        (lambda X: (X, np.ones_like(X), None), "equal"),
        (lambda X: (X, X, np.zeros(len(X))), "sum to zero"),
        (lambda X: (X, X, -np.ones(len(X))), ">= 0"),
        (lambda X: (X, X, np.r_[np.ones(len(X) - 1), -0.1]), ">= 0"),
    ],
)
def test_degenerate_inputs(make, match):
    X = np.random.default_rng(8).normal(size=(6, 3))
    src, tgt, w = make(X)
    with pytest.raises(DegenerateInputError, match=match):
        procrustes(src, tgt, w)


def test_planar_points_along_the_axis_raise():
    t = np.linspace(0, 1, 8)
    X = np.stack([np.zeros_like(t), np.zeros_like(t), t], axis=1)
    with pytest.raises(DegenerateInputError, match="about axis 'z'"):
        procrustes(X, X + 1.0, planar_axis="z")


def test_bad_input_is_typed():
    X = np.zeros((5, 3))
    X[:, 0] = np.arange(5)
    X[:, 1] = np.arange(5) ** 2
    for args, kw, err in [
        ((X, X[:4]), {}, ShapeError),
        ((X[:, :1], X[:, :1]), {}, ShapeError),
        ((X.ravel(), X.ravel()), {}, ShapeError),
        ((X, X, np.ones(4)), {}, ShapeError),
        ((np.where(X == 1, np.nan, X), X), {}, NonFiniteError),
        ((X, X, np.r_[np.inf, np.ones(4)]), {}, NonFiniteError),
        ((X, X), {"planar_axis": "w"}, ParameterError),
        ((X, X), {"planar_axis": 3}, ParameterError),
        ((X[:, :2], X[:, :2]), {"planar_axis": "z"}, ParameterError),
        ((X, X), {"planar_axis": "z", "reflection": True}, ParameterError),
    ]:
        with pytest.raises(err) as info:
            procrustes(*args, **kw)
        assert isinstance(info.value, TPInferError)
        assert "procrustes" in str(info.value)
