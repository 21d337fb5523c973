"""Small validation helpers shared by the core (private)."""

from __future__ import annotations

import numpy as np

from tpinfer.errors import NonFiniteError, ShapeError


def as_trajectory(x, name: str, *, dims: tuple[int, ...] = (2, 3), min_steps: int = 2) -> np.ndarray:
    """Return ``x`` as a float64 (T, D) array, or raise a typed error naming ``name``."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: cannot convert to a float array ({exc}); pass a (T, D) array") from exc
    if arr.ndim != 2:
        raise ShapeError(f"{name}: expected a (T, D) array, got shape {arr.shape}")
    if arr.shape[1] not in dims:
        raise ShapeError(f"{name}: expected D in {dims} columns, got shape {arr.shape}")
    if arr.shape[0] < min_steps:
        raise ShapeError(f"{name}: needs at least {min_steps} time steps, got {arr.shape[0]}")
    require_finite(arr, name)
    return arr


def require_finite(arr: np.ndarray, name: str) -> None:
    """Raise :class:`NonFiniteError` if ``arr`` holds NaN or inf, saying where."""
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise NonFiniteError(
            f"{name}: holds {int(bad.sum())} non-finite value(s) (first at index {idx}); "
            "remove or interpolate the NaN/inf samples"
        )
