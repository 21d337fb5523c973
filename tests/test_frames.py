"""Task frames: x_world = A x_local + b."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tpinfer import Frame, NonFiniteError, NotARotationError, ShapeError, SingularFrameError, TPInferError


@pytest.mark.parametrize("D", [2, 3])
def test_apply_inverse_compose_roundtrip(D):
    rng = np.random.default_rng(D)
    f = Frame(rng.normal(size=(D, D)) + 3 * np.eye(D), rng.normal(size=D))
    g = Frame(rng.normal(size=(D, D)) + 3 * np.eye(D), rng.normal(size=D))
    x = rng.normal(size=(7, D))
    np.testing.assert_allclose(f.apply(x), x @ f.A.T + f.b)
    np.testing.assert_allclose(f.apply_inverse(f.apply(x)), x, atol=1e-12)
    np.testing.assert_allclose(f.inverse().apply(f.apply(x)), x, atol=1e-12)
    np.testing.assert_allclose(f.compose(g).apply(x), f.apply(g.apply(x)), atol=1e-12)
    cov = np.eye(D) * 0.1
    np.testing.assert_allclose(f.apply_cov(cov), f.A @ cov @ f.A.T)
    assert f.compose(f.inverse()).allclose(Frame.identity(D), atol=1e-12)
    assert not f.allclose(g)


def test_rotation_checks():
    R = Rotation.from_euler("zyx", [0.3, -0.2, 1.0]).as_matrix()
    assert Frame(R, np.zeros(3)).require_rotation().is_rotation()
    for A in (2 * R, R @ np.diag([1, 1, -1]), R + 1e-3):
        with pytest.raises(NotARotationError, match="not a rotation"):
            Frame(A, np.zeros(3)).require_rotation("object")
    f = Frame.from_yaw(0.7, [1.0, 2.0, 3.0])
    assert f.is_rotation() and f.yaw() == pytest.approx(0.7)
    np.testing.assert_allclose(f.A[2], [0, 0, 1])
    assert Frame.from_yaw(-2.0, [0.0, 0.0], dim=2).yaw() == pytest.approx(-2.0)


def test_frames_are_read_only_copies():
    A = np.eye(3)
    f = Frame(A, [0.0, 0.0, 0.0])
    A[0, 0] = 5.0
    assert f.A[0, 0] == 1.0
    with pytest.raises(ValueError):
        f.A[0, 0] = 2.0


@pytest.mark.parametrize(
    "A, b, err",
    [
        (np.eye(4), np.zeros(4), ShapeError),
        (np.ones((2, 3)), np.zeros(2), ShapeError),
        (np.eye(3), np.zeros(2), ShapeError),
        (np.eye(3), 0.0, ShapeError),
        (np.zeros((3, 3)), np.zeros(3), SingularFrameError),
        (np.diag([1.0, 1.0, 1e-12]), np.zeros(3), SingularFrameError),
        (np.full((3, 3), np.nan), np.zeros(3), NonFiniteError),
        (np.eye(3), [0.0, np.inf, 0.0], NonFiniteError),
    ],
)
def test_bad_frames(A, b, err):
    with pytest.raises(err) as info:
        Frame(A, b)
    assert isinstance(info.value, TPInferError)
    assert "Frame" in str(info.value)


def test_compose_dimension_mismatch():
    with pytest.raises(ShapeError):
        Frame.identity(3).compose(Frame.identity(2))
