"""Task frames (task parameters): ``x_world = A @ x_local + b``."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from tpinfer._validate import MAX_MAGNITUDE, as_float_array, require_finite, require_moderate
from tpinfer.errors import NotARotationError, ParameterError, ShapeError, SingularFrameError

#: Condition number above which ``A`` is treated as singular.
MAX_CONDITION = 1e10
#: Tolerance of the rotation check on ``A.T @ A - I`` and ``det(A) - 1``.
ROTATION_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class Frame:
    """A task frame mapping local to world coordinates, ``x_world = A @ x_local + b``.

    Args:
        A: (D, D) invertible matrix; a rotation in the tasks, any invertible
            matrix for recorded data (scaled or mirrored frames).
        b: (D,) origin of the frame in world coordinates, in [m].

    D is 2 or 3. Arrays are copied, converted to float64 and made read-only.
    """

    A: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        A = np.array(as_float_array(self.A, "Frame: A", "a (D, D) matrix"))
        b = np.array(as_float_array(self.b, "Frame: b", "a (D,) vector"))
        b = b.reshape(-1) if b.ndim else None
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] not in (2, 3):
            raise ShapeError(f"Frame: A must be a square (D, D) matrix with D = 2 or 3, got shape {A.shape}")
        if b is None or b.shape != (A.shape[0],):
            raise ShapeError(
                f"Frame: b must have shape ({A.shape[0]},) to match A {A.shape}, "
                f"got shape {np.shape(self.b)}"
            )
        rows = A.tolist()  # the checks of a 2 x 2 or 3 x 3 matrix on Python floats: numpy calls cost more here
        if not all(abs(v) <= MAX_MAGNITUDE for v in (*itertools.chain.from_iterable(rows), *b.tolist())):
            require_finite(A, "Frame.A")  # NaN, inf or a huge value: say which (NaN fails the test above too)
            require_finite(b, "Frame.b")
            require_moderate(A, "Frame.A")
            require_moderate(b, "Frame.b")
        if not _scaled_orthogonal(rows):  # a rotation, mirror or scaled one has condition number 1: no SVD needed
            cond = np.linalg.cond(A)
            if not np.isfinite(cond) or cond > MAX_CONDITION:
                raise SingularFrameError(
                    f"Frame: A is singular or near-singular (condition number {cond:.3g}); "
                    "pass an invertible matrix"
                )
        A.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)

    @property
    def dim(self) -> int:
        """Dimension D of the frame."""
        return self.A.shape[0]

    @classmethod
    def identity(cls, dim: int = 3) -> Frame:
        """The world frame itself."""
        return cls(np.eye(_dim(dim, "Frame.identity")), np.zeros(_dim(dim, "Frame.identity")))

    @classmethod
    def from_yaw(cls, yaw: float, b, dim: int = 3) -> Frame:
        """A frame rotated by ``yaw`` [rad] about z (or the plane normal for D = 2) at ``b``."""
        try:
            yaw = float(yaw)
        except (TypeError, ValueError):
            raise ParameterError(f"Frame.from_yaw: yaw must be an angle in radians, got {yaw!r}") from None
        c, s = np.cos(yaw), np.sin(yaw)
        A = np.eye(_dim(dim, "Frame.from_yaw"))
        A[:2, :2] = [[c, -s], [s, c]]
        return cls(A, b)

    def is_rotation(self, tol: float = ROTATION_TOL) -> bool:
        """True when ``A`` is orthonormal with determinant +1 (within ``tol``; at the default, computed once)."""
        if tol == ROTATION_TOL and "_rotation" in self.__dict__:
            return self.__dict__["_rotation"]
        eye = np.eye(self.dim)
        out = bool(np.abs(self.A.T @ self.A - eye).max() <= tol and abs(np.linalg.det(self.A) - 1.0) <= tol)
        if tol == ROTATION_TOL:
            object.__setattr__(self, "_rotation", out)  # A is read-only: the answer cannot change
        return out

    def require_rotation(self, name: str = "frame", tol: float = ROTATION_TOL) -> Frame:
        """Return ``self`` if ``A`` is a rotation, else raise :class:`NotARotationError`."""
        if not self.is_rotation(tol):
            det = np.linalg.det(self.A)
            ortho = np.abs(self.A.T @ self.A - np.eye(self.dim)).max()
            raise NotARotationError(
                f"{name}: A is not a rotation (det {det:.4g}, max |A^T A - I| {ortho:.3g}); "
                "this method needs orthonormal frames with det +1: re-orthonormalise the "
                "recorded frame or use a method that accepts general frames"
            )
        return self

    def _points(self, x, who: str, core: int = 1) -> np.ndarray:
        x = as_float_array(x, f"Frame.{who}", f"(..., {self.dim}) points")
        if x.ndim < core or x.shape[x.ndim - core:] != (self.dim,) * core:
            want = ", ".join(["..."] + [str(self.dim)] * core)
            raise ShapeError(f"Frame.{who}: expected an array of shape ({want}) for this D = {self.dim} frame, "
                             f"got shape {x.shape}")
        return x

    def apply(self, x) -> np.ndarray:
        """Map local points (..., D) to world: ``A @ x + b``."""
        x = self._points(x, "apply")
        return x @ self.A.T + self.b

    def apply_inverse(self, x) -> np.ndarray:
        """Map world points (..., D) to local: ``A^-1 (x - b)``."""
        x = self._points(x, "apply_inverse")
        return (x - self.b) @ np.linalg.inv(self.A).T

    def apply_cov(self, cov) -> np.ndarray:
        """Map local covariances (..., D, D) to world: ``A Σ A^T`` (eq 3.4, corrected)."""
        cov = self._points(cov, "apply_cov", core=2)
        return self.A @ cov @ self.A.T

    def inverse(self) -> Frame:
        """The frame mapping world to local: ``x_local = A^-1 x_world - A^-1 b``."""
        Ainv = np.linalg.inv(self.A)
        return Frame(Ainv, -Ainv @ self.b)

    def compose(self, other: Frame) -> Frame:
        """``self ∘ other``: first ``other`` then ``self`` (``x -> A1 (A2 x + b2) + b1``)."""
        _require_frame(other, "Frame.compose")
        if other.dim != self.dim:
            raise ShapeError(f"Frame.compose: dimensions differ ({self.dim} vs {other.dim})")
        return Frame(self.A @ other.A, self.A @ other.b + self.b)

    def yaw(self) -> float:
        """Rotation angle about z [rad] of the first two axes (meaningful for planar rotations)."""
        return float(np.arctan2(self.A[1, 0], self.A[0, 0]))

    def allclose(self, other: Frame, atol: float = 1e-9) -> bool:
        """True when both ``A`` and ``b`` agree within ``atol``."""
        _require_frame(other, "Frame.allclose")
        return bool(np.allclose(self.A, other.A, atol=atol) and np.allclose(self.b, other.b, atol=atol))

    def __repr__(self) -> str:
        return f"Frame(A={np.array2string(self.A, precision=4)}, b={np.array2string(self.b, precision=4)})"


def gram(rows: list[list[float]]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The diagonal and the upper off-diagonal entries of ``MᵀM`` of a 2 x 2 or 3 x 3 matrix M given by its ``rows``,
    written out on Python floats (no numpy call: a frame's checks run on every frame built)."""
    if len(rows) == 3:
        (a, b, c), (d, e, f), (g, h, i) = rows
        return ((a * a + d * d + g * g, b * b + e * e + h * h, c * c + f * f + i * i),
                (a * b + d * e + g * h, a * c + d * f + g * i, b * c + e * f + h * i))
    (a, b), (c, d) = rows
    return (a * a + c * c, b * b + d * d), (a * b + c * d,)


def _scaled_orthogonal(rows: list[list[float]]) -> bool:
    """Whether the 2 x 2 or 3 x 3 matrix of ``rows`` is a scaled orthogonal one, ``AᵀA = s² I`` to a relative 1e-12
    (then its condition number is 1), written out on Python floats."""
    diag, off = gram(rows)
    s2 = sum(diag) / len(diag)
    tol = 1e-12 * s2
    return s2 > 0.0 and all(abs(v - s2) <= tol for v in diag) and all(abs(v) <= tol for v in off)


def _dim(dim, who: str) -> int:
    if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim not in (2, 3):
        raise ShapeError(f"{who}: dim must be 2 or 3, got {dim!r}")
    return int(dim)


def _require_frame(other, who: str) -> None:
    if not isinstance(other, Frame):
        raise ShapeError(f"{who}: expected a tpinfer.Frame, got {type(other).__name__}")
