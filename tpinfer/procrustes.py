"""Weighted Procrustes analysis (thesis §2.2, eq 2.2-2.12).

Finds the similarity transform that best maps a source point set onto a
target point set (Schönemann 1966; Sorkine 2009; Dryden & Mardia ch. 5):

    minimise  Σ_n w_n || y_n - (s A x_n + b) ||²

over a rotation ``A`` (det +1; an orthogonal matrix when ``reflection=True``;
a rotation about one coordinate axis when ``planar_axis`` is given), a
translation ``b`` and, with ``scaling=True``, a scale ``s > 0`` (full Procrustes
superimposition, eq 2.8-2.12; otherwise ``s = 1``, partial superimposition,
eq 2.4-2.7). The weights are normalised to sum 1 (thesis, after eq 2.7).

Row-vector convention of the thesis (``Y ≈ X A``) versus ours: we map column
vectors, ``y ≈ A x``, so our ``A`` is the transpose of the thesis' ``A``; with
the weighted cross-covariance ``M = Σ_n w_n ỹ_n x̃_nᵀ = U S Vᵀ`` the optimum is
``A = U diag(1, .., 1, d) Vᵀ`` with ``d = sign det(U Vᵀ)`` (eq 2.3) and
``s = tr(Aᵀ M) / Σ_n w_n ||x̃_n||²`` (eq 2.12), ``b = μ_y - s A μ_x`` (eq 2.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tpinfer import kernels
from tpinfer._validate import as_float_array, require_finite
from tpinfer.errors import DegenerateInputError, NonFiniteError, ParameterError, ShapeError

#: A singular value of the cross-covariance below ``RANK_RTOL * sqrt(var_x var_y)``
#: counts as zero when deciding whether the rotation is determined.
RANK_RTOL = 1e-8
#: A match whose deciding singular-value ratio is below this is flagged ambiguous
#: (:func:`frame_quality`): real 2-D data showed sigma_2 = 0.3 % of sigma_1, a mirror decided by noise.
AMBIGUOUS_SV_RATIO = 0.02
#: A point set whose weighted variance is below ``SPREAD_RTOL² * (1 + mean ||x||²)``
#: counts as "all points equal".
SPREAD_RTOL = 1e-10

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class ProcrustesResult:
    """Result of :func:`procrustes`: ``target ≈ scale * A @ source + b``.

    Attributes:
        A: (D, D) rotation (orthogonal with det -1 allowed only with ``reflection=True``).
        b: (D,) translation, in the units of the target ([m]).
        scale: uniform scale s > 0 (1.0 unless ``scaling=True``).
        residual: weighted mean squared error ``Σ_n w_n ||y_n - (s A x_n + b)||²``
            with the normalised weights (Σ w_n = 1), in target units squared ([m²]).
        singular_values: descending singular values of the weighted cross-covariance
            ``M = Σ_n w_n ỹ_n x̃_nᵀ`` (eq 2.7/2.11), (D,); with ``planar_axis`` those of
            its 2 x 2 block in the plane, (2,). None when not computed.
    """

    A: np.ndarray
    b: np.ndarray
    scale: float
    residual: float
    singular_values: np.ndarray | None = None

    @property
    def sv_ratio(self) -> float:
        """``σ_min / σ_max`` of :attr:`singular_values` (0 for a collinear match; NaN when unknown)."""
        S = self.singular_values
        if S is None or not S[0] > 0:
            return float("nan")
        return float(S[-1] / S[0])

    @property
    def matrix(self) -> np.ndarray:
        """``scale * A``, the linear part of the fitted map (a frame's ``A``)."""
        return self.scale * self.A

    def apply(self, x) -> np.ndarray:
        """Map source points (..., D) with the fitted transform."""
        return self.scale * np.asarray(x, dtype=np.float64) @ self.A.T + self.b


def planar_axis_index(planar_axis, dim: int) -> int | None:
    """The coordinate index (0-2) of ``planar_axis`` ("x"/"y"/"z" or 0-2), None for None.

    Raises :class:`ParameterError` for another value or for ``dim != 3``.
    """
    if planar_axis is None:
        return None
    if dim != 3:
        raise ParameterError(f"procrustes: planar_axis needs D = 3 points, got D = {dim}; pass planar_axis=None")
    if isinstance(planar_axis, str):
        key = planar_axis.lower()
        if key not in _AXES:
            raise ParameterError(f"procrustes: planar_axis must be 'x', 'y', 'z' or 0-2, got {planar_axis!r}")
        return _AXES[key]
    if isinstance(planar_axis, bool) or not isinstance(planar_axis, int | np.integer) or not 0 <= planar_axis <= 2:
        raise ParameterError(f"procrustes: planar_axis must be 'x', 'y', 'z' or 0-2, got {planar_axis!r}")
    return int(planar_axis)


def _validate(source, target, weights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    X = as_float_array(source, "procrustes: source", "(N, D) points")
    Y = as_float_array(target, "procrustes: target", "(N, D) points")
    if X.ndim != 2 or X.shape[1] not in (2, 3):
        raise ShapeError(f"procrustes: source must be an (N, D) array with D = 2 or 3, got shape {X.shape}")
    if Y.shape != X.shape:
        raise ShapeError(f"procrustes: target shape {Y.shape} must equal source shape {X.shape} (paired points)")
    require_finite(X, "procrustes source")
    require_finite(Y, "procrustes target")
    if weights is None:
        w = np.ones(X.shape[0])
    else:
        w = as_float_array(weights, "procrustes: weights", "(N,) weights").reshape(-1)
        if w.shape != (X.shape[0],):
            raise ShapeError(f"procrustes: weights must have shape ({X.shape[0]},), got {np.shape(weights)}")
        require_finite(w, "procrustes weights")
        if (w < 0).any():
            raise DegenerateInputError(
                f"procrustes: weights must be >= 0, got {int((w < 0).sum())} negative value(s) "
                f"(min {w.min():.3g}); pass non-negative weights"
            )
    return X, Y, w


def procrustes(
    source,
    target,
    weights=None,
    *,
    scaling: bool = False,
    reflection: bool = False,
    planar_axis: str | int | None = None,
) -> ProcrustesResult:
    """Weighted Procrustes superimposition of ``source`` onto ``target`` (eq 2.2-2.12).

    Minimises ``Σ_n w_n || target_n - (scale * A @ source_n + b) ||²``.

    Args:
        source: (N, D) points X (the thesis' local-frame data), D = 2 or 3.
        target: (N, D) points Y paired row by row with ``source`` (world data).
        weights: (N,) non-negative weights, normalised here to sum 1; uniform when None.
        scaling: fit a uniform scale (full Procrustes superimposition, eq 2.8-2.12).
        reflection: allow an orthogonal ``A`` with det -1 (no determinant correction,
            eq 2.3); by default ``A`` is a proper rotation.
        planar_axis: "x", "y", "z" or 0-2 (D = 3 only): restrict ``A`` to rotations
            about that coordinate axis (e.g. "z" for objects standing on a table).

    Returns:
        :class:`ProcrustesResult` with ``A``, ``b``, ``scale`` and ``residual``.

    Raises:
        ShapeError, NonFiniteError: bad arrays.
        DegenerateInputError: negative or all-zero weights, all (positively weighted)
            source or target points equal, or points that leave the rotation
            undetermined: fewer than D-1 (D with ``reflection``) non-zero singular
            values of the weighted cross-covariance, e.g. collinear points in 3-D.
            With ``planar_axis`` collinear points are fine (a rotation about a fixed
            axis is determined by one direction) unless they are all parallel to
            the axis (or the projections onto the plane are all equal).
        ParameterError: ``planar_axis`` invalid or combined with ``reflection``.
    """
    X, Y, w = _validate(source, target, weights)
    axis = planar_axis_index(planar_axis, X.shape[1])
    if axis is not None and reflection:
        raise ParameterError("procrustes: planar_axis and reflection=True cannot be combined; choose one")
    total = w.sum()
    if not total > 0:
        raise DegenerateInputError("procrustes: the weights sum to zero; give at least some points a positive weight")
    return procrustes_normalized(X, Y, w / total, scaling=scaling, reflection=reflection, axis=axis)


def procrustes_normalized(
    X: np.ndarray, Y: np.ndarray, w: np.ndarray, *, scaling: bool, reflection: bool, axis: int | None
) -> ProcrustesResult:
    """:func:`procrustes` on checked input: the fast path for repeated calls (eq 2.2-2.12).

    Args:
        X, Y: finite float64 (N, D) source and target points, D = 2 or 3.
        w: (N,) non-negative weights that already sum to 1.
        scaling, reflection: as in :func:`procrustes`.
        axis: coordinate index from :func:`planar_axis_index` (None: any rotation);
            not combined with ``reflection``.
    Shapes, finiteness and the weights are not checked again; degenerate point
    sets and values so large that the moments overflow still raise typed errors.

    A rotation in a plane (about ``axis``, or in 2-D, no mirror) is computed by the compiled kernel when
    the kernels are (:mod:`tpinfer.kernels`; the same arithmetic to rounding), which leaves every case
    this function refuses to the code below (it raises).
    """
    D = X.shape[1]
    if kernels.compiled is not None and not reflection and (axis is not None or D == 2):
        out = kernels.compiled.procrustes(np.ascontiguousarray(X), np.ascontiguousarray(Y), np.ascontiguousarray(w), D,
                                          -1 if axis is None else int(axis), bool(scaling), SPREAD_RTOL, RANK_RTOL)
        if out is not None:
            A, b, scale, residual, sv = out
            return ProcrustesResult(A=np.array(A).reshape(D, D), b=np.array(b), scale=scale, residual=residual,
                                    singular_values=np.array(sv))
    return _procrustes_python(X, Y, w, scaling=scaling, reflection=reflection, axis=axis)


def _procrustes_python(X: np.ndarray, Y: np.ndarray, w: np.ndarray, *, scaling: bool, reflection: bool,
                       axis: int | None) -> ProcrustesResult:
    """:func:`procrustes_normalized` in numpy (the reference of the compiled kernel)."""
    D = X.shape[1]
    mu_x = w @ X
    mu_y = w @ Y
    Xc = X - mu_x
    Yc = Y - mu_y
    var_x = float(w @ np.einsum("nd,nd->n", Xc, Xc))
    var_y = float(w @ np.einsum("nd,nd->n", Yc, Yc))
    if not np.isfinite(var_x * var_y):
        big = max(float(np.max(np.abs(X))), float(np.max(np.abs(Y))))
        raise NonFiniteError(
            f"procrustes: the points are too large (values up to {big:.3g}): their weighted variances "
            f"({var_x:.3g}, {var_y:.3g}) overflow float64; rescale the points (e.g. positions in metres)"
        )
    for var, mu, which in ((var_x, mu_x, "source"), (var_y, mu_y, "target")):
        msq = var + float(mu @ mu)  # Σ w ||x||² (Σ w = 1)
        if var <= SPREAD_RTOL**2 * (1.0 + msq):
            raise DegenerateInputError(
                f"procrustes: all positively weighted {which} points are (nearly) equal "
                f"(weighted variance {var:.3g}, against a mean squared norm of {msq:.3g}); the rotation is "
                "undetermined: give points that span a shape"
            )
    M = (Yc * w[:, None]).T @ Xc  # Σ w_n ỹ_n x̃_nᵀ, (D, D)
    tol = RANK_RTOL * np.sqrt(var_x * var_y)
    if axis is None:
        plane = D == 2 and not reflection  # a 2-D rotation in closed form (the SVD's answer, no LAPACK call)
        if plane:
            m = M.tolist()
            S = plane_singular_values(m[0][0], m[0][1], m[1][0], m[1][1])
        else:
            U, S, Vt = np.linalg.svd(M)
        needed = D if reflection else D - 1
        rank = int((S > tol).sum())
        if rank < needed:
            raise DegenerateInputError(
                f"procrustes: the points leave the rotation undetermined (cross-covariance rank {rank} < "
                f"{needed}; singular values {np.array2string(S, precision=3)}), e.g. collinear points in 3-D; "
                "give points that span a plane (or a volume with reflection=True), or restrict the rotation "
                "with planar_axis"
            )
        if plane:  # the rotation maximising tr(Aᵀ M): angle atan2(M10 - M01, M00 + M11)
            theta = math.atan2(m[1][0] - m[0][1], m[0][0] + m[1][1])
            A = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
        else:
            A = U @ Vt
        if not plane and not reflection and np.linalg.det(A) < 0:
            corr = np.ones(D)
            corr[-1] = -1.0  # eq 2.3: flip the axis of the smallest singular value
            A = (U * corr) @ Vt
    else:
        i, j = [k for k in range(3) if k != axis]
        m = M.tolist()
        c = m[i][i] + m[j][j]
        s_ = m[j][i] - m[i][j]
        if math.hypot(c, s_) <= tol:
            raise DegenerateInputError(
                f"procrustes: the points leave the rotation about axis {'xyz'[axis]!r} undetermined "
                "(their projections onto the plane are all equal, or the source or target does not "
                "move across that plane); give points that spread across the plane"
            )
        S = plane_singular_values(m[i][i], m[i][j], m[j][i], m[j][j])
        theta = math.atan2(s_, c)
        A = np.eye(3)
        A[i, i] = A[j, j] = math.cos(theta)
        A[j, i] = math.sin(theta)
        A[i, j] = -math.sin(theta)
    if scaling:
        scale = float(np.sum(A * M)) / var_x  # eq 2.12: tr(Aᵀ M) / Σ w ||x̃||²
        if not scale > 0:
            raise DegenerateInputError(
                f"procrustes: the best scale is {scale:.3g} <= 0 (source and target are not similar shapes "
                "under this rotation constraint); fit without scaling"
            )
    else:
        scale = 1.0
    b = mu_y - scale * (A @ mu_x)
    r = Y - (scale * X @ A.T + b)
    residual = float(w @ np.einsum("nd,nd->n", r, r))
    return ProcrustesResult(A=A, b=b, scale=scale, residual=residual, singular_values=S)


def plane_singular_values(a: float, b: float, c: float, d: float) -> np.ndarray:
    """Descending singular values of ``[[a, b], [c, d]]`` in closed form (no SVD call)."""
    p = math.hypot(a + d, c - b)
    q = math.hypot(a - d, b + c)
    return np.array([0.5 * (p + q), 0.5 * abs(p - q)])


def mirror_matrix(dim: int, axis: int | None) -> np.ndarray:
    """The fixed mirror ``F`` used for mirrored fits: flips the last coordinate, or with a
    planar ``axis`` the second in-plane coordinate (so ``F`` keeps the axis), (D, D)."""
    F = np.eye(dim)
    k = dim - 1 if axis is None else [m for m in range(3) if m != axis][1]
    F[k, k] = -1.0
    return F


def similarity_fit(X: np.ndarray, Y: np.ndarray, w: np.ndarray, *, scaling: bool, reflection: bool,
                   axis: int | None) -> ProcrustesResult:
    """:func:`procrustes_normalized` that also allows a mirror with a planar ``axis`` (eq 2.2-2.12).

    Without ``axis`` this is :func:`procrustes_normalized` (eq 2.3 decides the mirror).
    With ``axis`` and ``reflection`` the rotation about the axis is fitted to ``X`` and to
    the mirrored source ``X Fᵀ`` (:func:`mirror_matrix`; a mirror through a vertical
    plane), and the one with the smaller weighted residual wins; its ``A`` is then
    ``R F`` (det -1). Same arguments, result and errors as :func:`procrustes_normalized`.
    """
    if axis is None or not reflection:
        return procrustes_normalized(X, Y, w, scaling=scaling, reflection=reflection, axis=axis)
    rot = procrustes_normalized(X, Y, w, scaling=scaling, reflection=False, axis=axis)
    F = mirror_matrix(3, axis)
    mir = procrustes_normalized(X @ F, Y, w, scaling=scaling, reflection=False, axis=axis)
    if mir.residual < rot.residual:
        return ProcrustesResult(mir.A @ F, mir.b, mir.scale, mir.residual, mir.singular_values)
    return rot


def frame_quality(res: ProcrustesResult, *, reflection: bool) -> dict[str, float | bool]:
    """How well the matched points determine a frame: ``{"sv_ratio", "residual_m", "ambiguous"}``.

    ``sv_ratio``: ``σ_min / σ_max`` of the weighted cross-covariance ``M`` (eq 2.7; D x D,
    or its in-plane 2 x 2 block for a planar fit). ``residual_m``: the root of the weighted
    mean squared residual, in target units ([m]). ``ambiguous``: the singular value that
    decides the transform is below :data:`AMBIGUOUS_SV_RATIO` of the largest. With a
    mirror possible (``reflection``, True or a candidate) that is the smallest, σ_min: a
    nearly collinear match (nearly coplanar in 3-D) leaves the mirror to noise. For a
    rotation only it is σ_{k-1} of the k singular values: a 3-D rotation needs the points
    to span a plane (collinear points leave the turn about their line open); a 2-D or
    planar rotation is fixed by one direction (never ambiguous unless degenerate).
    """
    S = res.singular_values
    if S is None or not S[0] > 0:
        decisive, ratio = 0.0, float("nan")
    else:
        ratio = float(S[-1] / S[0])
        decisive = float(S[-1 if reflection else max(len(S) - 2, 0)] / S[0])
    return {"sv_ratio": ratio, "residual_m": float(np.sqrt(max(res.residual, 0.0))),
            "ambiguous": bool(not decisive >= AMBIGUOUS_SV_RATIO)}


__all__ = ["AMBIGUOUS_SV_RATIO", "ProcrustesResult", "frame_quality", "mirror_matrix", "planar_axis_index",
           "plane_singular_values", "procrustes", "procrustes_normalized", "similarity_fit"]
