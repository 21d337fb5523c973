"""Normalised Gaussian basis functions over the phase [0, 1] (the ProMP basis ψ(t), eq 2.22).

``ψ_i(z) = exp(-(z - c_i)^2 / (2 h^2)) / Σ_j exp(-(z - c_j)^2 / (2 h^2))`` with the
centres ``c_i`` evenly spaced on [0, 1] and the width (standard deviation) ``h``
in units of phase. The default width follows the convention of the published
``movement_primitives`` ProMP (overlap 0.7 between neighbours):
``h^2 = -1 / (8 B^2 ln 0.7)``.
"""

from __future__ import annotations

import numpy as np

from tpinfer._validate import as_float_array, require_finite
from tpinfer.errors import ParameterError

#: Overlap of neighbouring basis functions used for the default width.
DEFAULT_OVERLAP = 0.7


def default_width(n_basis: int) -> float:
    """Default basis width (standard deviation in phase units) for ``n_basis`` centres."""
    return float(np.sqrt(-1.0 / (8.0 * n_basis**2 * np.log(DEFAULT_OVERLAP))))


def check_basis_params(n_basis: int, width: float | None, who: str) -> float:
    """Validate ``n_basis`` (int >= 2) and ``width`` (> 0 or None); return the width used."""
    if isinstance(n_basis, bool) or not isinstance(n_basis, int | np.integer) or n_basis < 2:
        raise ParameterError(f"{who}: n_basis must be an integer >= 2, got {n_basis!r}")
    if width is None:
        return default_width(int(n_basis))
    try:
        w = float(width)
    except (TypeError, ValueError):
        w = float("nan")
    if not np.isfinite(w) or w <= 0:
        raise ParameterError(f"{who}: width must be a positive number (phase units, e.g. 0.05) or None, got {width!r}")
    return w


def gaussian_basis(phase: np.ndarray, n_basis: int, width: float | None = None) -> np.ndarray:
    """Normalised Gaussian basis matrix Φ of shape (len(phase), n_basis); each row sums to 1.

    Args:
        phase: (T,) phase values, normally in [0, 1].
        n_basis: number of basis functions B (>= 2).
        width: standard deviation h of each Gaussian in phase units; None for
            :func:`default_width`.
    """
    h = check_basis_params(n_basis, width, "gaussian_basis")
    z = as_float_array(phase, "gaussian_basis: phase", "(T,) phases").reshape(-1)
    require_finite(z, "gaussian_basis: phase")
    centres = np.linspace(0.0, 1.0, int(n_basis))
    # Subtract the row maximum of the exponent before exp so that phases far
    # outside [0, 1] do not underflow to an all-zero row.
    expo = -0.5 * ((z[:, None] - centres[None, :]) / h) ** 2
    expo -= expo.max(axis=1, keepdims=True)
    act = np.exp(expo)
    return act / act.sum(axis=1, keepdims=True)


def step_covariance(phi: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Per-step covariance of ``q_d(t) = φ_tᵀ w_d`` for weights with covariance ``cov``.

    Args:
        phi: (T, B) basis (or any linear map from B per-dimension parameters to a sample).
        cov: (D·B, D·B) covariance of the dimension-major stacked parameters.
    Returns:
        (T, D, D) with entry ``[t, d, e] = φ_tᵀ cov[d-block, e-block] φ_t``, symmetrised.
    """
    T, B = phi.shape
    D = cov.shape[0] // B
    blocks = cov.reshape(D, B, D, B).transpose(0, 2, 1, 3)  # (D, D, B, B)
    out = np.sum((phi @ blocks) * phi, axis=-1).transpose(2, 0, 1)  # (T, D, D)
    return 0.5 * (out + np.swapaxes(out, 1, 2))


def step_covariance_sqrt(phi: np.ndarray, root: np.ndarray) -> np.ndarray:
    """:func:`step_covariance` for ``cov = rootᵀ root`` given by its factor ``root`` (n, D·B).

    ``[t, d, e] = Σ_k (root[k, d-block] φ_t)(root[k, e-block] φ_t)``: one product with the basis and
    D (D + 1) / 2 dot products per step instead of the D² (B, B) blocks of ``cov`` (half the time at
    B = 15); symmetric and positive semi-definite by construction.
    """
    T, B = phi.shape
    n = root.shape[0]
    D = root.shape[1] // B
    z = np.ascontiguousarray((phi @ root.reshape(n * D, B).T).reshape(T, n, D).transpose(2, 0, 1))  # [d, t, k]
    out = np.empty((T, D, D))
    for d in range(D):
        for e in range(d, D):
            out[:, d, e] = out[:, e, d] = np.einsum("tk,tk->t", z[d], z[e])
    return out


__all__ = ["DEFAULT_OVERLAP", "default_width", "check_basis_params", "gaussian_basis", "step_covariance",
           "step_covariance_sqrt"]
