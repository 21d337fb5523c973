"""One ProMP component's weight posterior given a human observation (eq 4.2 in the small form).

With the prior ``N(μ, Σ)`` of the stacked weights ``[w_h; w_r]`` (human block first, D·B each)
and an observation ``D = H w_h + ε`` of the human part (``ε ~ N(0, σ² I)``), the posterior
precision is ``Λ = Σ⁻¹ + Hᵀ H / σ²`` (non-zero in the human block only) and the posterior mean
``Λ⁻¹ (Σ⁻¹ μ + Hᵀ D / σ²)``. :class:`tpinfer.promp.InteractionProMP` reads four things of it:
the mean for ``u = Hᵀ D / σ²``, the robot block's per-step covariance, ``log det Λ`` and the
quadratic ``rᵀ (Λ⁻¹)_hh r`` of its likelihood (Woodbury). Two forms give the same numbers up to
rounding (tests/test_promp.py):

- :class:`ExplicitPosterior` holds ``Λ⁻¹`` and its gains: built once for the full observation
  at fit time, each predict is then one matrix-vector product;
- :class:`FactoredPosterior` holds the Cholesky factor ``L`` of ``Λ`` only: built for one
  partial observation and used once, it inverts no n x n matrix. The robot block of ``Λ⁻¹`` is
  ``L_rr⁻ᵀ L_rr⁻¹`` (``L`` lower, human block first), so its per-step covariance comes from the
  triangular inverse ``L_rr⁻¹`` (:func:`tpinfer.basis.step_covariance_sqrt`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve


@dataclass(frozen=True)
class ExplicitPosterior:
    """The posterior by its covariance ``Λ⁻¹`` (n, n), n = 2 D B.

    Attributes:
        cov: ``Λ⁻¹``; offset: ``Λ⁻¹ Σ⁻¹ μ`` (n,); gain: ``Λ⁻¹[:, :nh]`` (n, nh), nh = D B.
        g_h: ``Hᵀ H / σ²`` of the human block (nh, nh).
        logdet: ``log det Λ``; robot_cov: (T, D, D) per-step robot covariance [m²].
    """

    cov: np.ndarray
    offset: np.ndarray
    gain: np.ndarray
    g_h: np.ndarray
    logdet: float
    robot_cov: np.ndarray

    def mean(self, u: np.ndarray) -> np.ndarray:
        """Posterior weight mean (n,) for ``u = Hᵀ D / σ²`` (nh,)."""
        return self.offset + self.gain @ u

    def human_gram(self, mu_h: np.ndarray) -> np.ndarray:
        """``Hᵀ H / σ² μ_h`` (nh,)."""
        return self.g_h @ mu_h

    def human_quad(self, r: np.ndarray) -> float:
        """``rᵀ (Λ⁻¹)_hh r`` for a human-block vector ``r`` (nh,)."""
        nh = r.shape[0]
        return float(r @ self.cov[:nh, :nh] @ r)


@dataclass(frozen=True)
class FactoredPosterior:
    """The posterior by the lower Cholesky factor ``L`` of ``Λ`` (n, n).

    Attributes:
        chol: ``L`` (zeros above the diagonal); prior_info: ``Σ⁻¹ μ`` (n,).
        gram_s: ``Φ_oᵀ Φ_o / σ²`` (B, B), the one block of the block-diagonal ``Hᵀ H / σ²``.
        logdet: ``log det Λ``; robot_cov: (T, D, D) per-step robot covariance [m²].
    """

    chol: np.ndarray
    prior_info: np.ndarray
    gram_s: np.ndarray
    logdet: float
    robot_cov: np.ndarray

    def mean(self, u: np.ndarray) -> np.ndarray:
        """Posterior weight mean (n,) for ``u = Hᵀ D / σ²`` (nh,): one solve with the factor."""
        rhs = self.prior_info.copy()
        rhs[:u.shape[0]] += u
        return cho_solve((self.chol, True), rhs, check_finite=False)

    def human_gram(self, mu_h: np.ndarray) -> np.ndarray:
        """``Hᵀ H / σ² μ_h`` (nh,), the block diagonal applied per dimension."""
        B = self.gram_s.shape[0]
        return (mu_h.reshape(-1, B) @ self.gram_s).reshape(-1)

    def human_quad(self, r: np.ndarray) -> float:
        """``rᵀ (Λ⁻¹)_hh r`` for a human-block vector ``r`` (nh,): one solve with the factor."""
        padded = np.zeros(self.prior_info.shape[0])
        padded[:r.shape[0]] = r
        return float(r @ cho_solve((self.chol, True), padded, check_finite=False)[:r.shape[0]])


__all__ = ["ExplicitPosterior", "FactoredPosterior"]
