"""Interaction ProMP (Maeda et al. 2014) with a mixture of K primitives (Ewerton et al. 2015).

Model (thesis §2.3.2, chapter 4). Each demonstration's human and robot
trajectories, stacked to 2D dimensions, are encoded per dimension as
``q_d(t) = ψ(t)ᵀ w_d`` on ``B`` normalised Gaussian basis functions over the
phase (eq 2.22, :mod:`tpinfer.basis`). The weights of one demonstration are
found by ridge least squares, ``W = (ΦᵀΦ + ρ I)⁻¹ Φᵀ Y``, and stacked to
``w̄ = [w_H; w_R]`` (2·D·B numbers; dimension-major: index ``d·B + b``, human
dimensions first). A Gaussian mixture over ``w̄`` (K components; K = 1 is
the plain interaction ProMP) is the model ``p(w̄)``.

Regularisation. With N demonstrations and 2·D·B weights (9 against 90 for
D = 3, B = 15) each component's sample covariance is rank deficient; we add
``cov_reg · I`` [m^2] to it (the weights are in metres since the basis is
normalised). This is the prior variance of weight directions the
demonstrations do not span and acts as a ridge on the human-to-robot
regression implied by conditioning.

Mixture fit. EM in 2·D·B dimensions on 9-20 points is meaningless, so the
clustering runs with scikit-learn's ``GaussianMixture`` (full covariances) on
the first ``n_pca`` principal components of the weight vectors; its
responsibilities ``γ_nk`` then define each component's mean and covariance
in the full weight space (responsibility-weighted moments plus
``cov_reg · I``) and the priors ``π_k``.

Conditioning (eq 4.2). Observing the human positions ``D = H w̄ + ε`` with
``ε ~ N(0, Σ_D)``, ``Σ_D = obs_noise · I`` [m^2], gives per component the
weight posterior. Eq 4.2 inverts ``Σ_D + H Σ_w Hᵀ``, a matrix the size of the
observation (T·D = 600). We use the algebraically equal information form

    Σ_w^new = (Σ_w⁻¹ + Hᵀ H / σ²)⁻¹,    μ_w^new = Σ_w^new (Σ_w⁻¹ μ_w + Hᵀ D / σ²),

which inverts a matrix the size of the weight vector (Woodbury identity);
``Hᵀ H`` is block diagonal with ``ΦᵀΦ`` on the human blocks. For a full
observation everything except ``Hᵀ D`` is precomputed in ``fit``. The
responsibilities of the components are ``π_k N(D | H μ_k, Σ_D + H Σ_k Hᵀ)``,
evaluated with the matrix determinant lemma and Woodbury in weight space.
The prediction is the responsibility-weighted mixture of the component
posteriors, moment-matched per step (mean and covariance).

Phase (§4.2.2). ``predict(human, phase=...)`` accepts the first part of a
movement: ``phase`` is the fraction of the full movement it covers (a number
in (0, 1]) or ``"auto"`` to estimate it by open-end DTW against the
components' human means (:meth:`InteractionProMP.estimate_phase`). The n observed samples are
placed at phases ``linspace(0, phase, n)`` and only they are conditioned on.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.linalg.lapack import dpotrf, dtrtri

from tpinfer._validate import (
    as_float_array,
    as_trajectory,
    check_basis_fits,
    integer,
    optional_mapping,
    positive_number,
    require_finite,
    require_finite_result,
)
from tpinfer.basis import check_basis_params, gaussian_basis, step_covariance, step_covariance_sqrt
from tpinfer.demonstration import Demonstration, Prediction, as_demo_list, check_demonstrations, gripper_schedule
from tpinfer.errors import (
    DegenerateInputError,
    InsufficientDataError,
    NonFiniteError,
    NotFittedError,
    ParameterError,
    ShapeError,
)
from tpinfer.params import Params
from tpinfer.phase import dtw_prefix_costs, dtw_prefix_costs_with_velocity
from tpinfer.weight_posterior import ExplicitPosterior, FactoredPosterior


def as_generator(random_state) -> np.random.Generator:
    """A ``numpy.random.Generator`` from a Generator, an int seed, or None (seed 0, deterministic)."""
    if isinstance(random_state, np.random.Generator):
        return random_state
    if random_state is None:
        return np.random.default_rng(0)
    if isinstance(random_state, int | np.integer) and not isinstance(random_state, bool) and random_state >= 0:
        return np.random.default_rng(int(random_state))
    raise ParameterError(
        f"random_state must be a numpy.random.Generator, a non-negative int seed or None, got {random_state!r}"
    )


def chol_inv_logdet(mat: np.ndarray, what: str) -> tuple[np.ndarray, float]:
    """Inverse and log-determinant of a symmetric positive definite matrix via Cholesky."""
    c, logdet = _chol_logdet(mat, what)
    inv = cho_solve(c, np.eye(mat.shape[0]))
    return 0.5 * (inv + inv.T), logdet


def _chol_logdet(mat: np.ndarray, what: str) -> tuple[tuple[np.ndarray, bool], float]:
    """Lower Cholesky factor (``scipy.linalg.cho_factor``'s form) and log-determinant of a symmetric
    positive definite matrix; a typed error that says what to change when it is not one."""
    try:
        c = cho_factor(mat, lower=True)
    except np.linalg.LinAlgError:
        raise _not_positive_definite(mat, what) from None
    except ValueError:  # inf or NaN entries: an overflow upstream
        raise _overflowed(what) from None
    return c, 2.0 * float(np.sum(np.log(np.diag(c[0]))))


def _cholesky_lower(mat: np.ndarray, what: str) -> np.ndarray:
    """:func:`_chol_logdet`'s factor as a plain lower-triangular array (zeros above the diagonal), by
    LAPACK's ``potrf`` called directly: the same factorisation without scipy's per-call wrapping."""
    if not np.isfinite(mat).all():
        raise _overflowed(what)
    L, info = dpotrf(mat, lower=1, clean=1)
    if info != 0:
        raise _not_positive_definite(mat, what)
    return L


def _not_positive_definite(mat: np.ndarray, what: str) -> DegenerateInputError:
    scale = float(np.max(np.abs(np.diag(mat))))
    return DegenerateInputError(
        f"{what} is not positive definite (largest diagonal entry {scale:.3g}); increase cov_reg or "
        "obs_noise, or rescale the data if they are far from metres"
    )


def _overflowed(what: str) -> NonFiniteError:
    return NonFiniteError(f"{what} overflowed to inf/NaN; rescale the data (positions in metres) or increase obs_noise")


def condition_weights(
    mean_w: np.ndarray, cov_w: np.ndarray, H: np.ndarray, obs: np.ndarray, obs_noise: float
) -> tuple[np.ndarray, np.ndarray]:
    """Weight posterior of eq 4.2 in the small (information) form, for a generic observation matrix.

    ``Σ^new = (Σ_w⁻¹ + Hᵀ H / σ²)⁻¹`` and ``μ^new = Σ^new (Σ_w⁻¹ μ_w + Hᵀ obs / σ²)``;
    it inverts only matrices of the weight vector's size. Algebraically equal
    to eq 4.2, ``μ_w + Σ_w Hᵀ (Σ_D + H Σ_w Hᵀ)⁻¹ (obs - H μ_w)``.

    Args:
        mean_w: (n,) prior weight mean; cov_w: (n, n) prior covariance (positive definite).
        H: (m, n) observation matrix; obs: (m,) observation, in [m];
        obs_noise: σ² > 0, observation noise variance in [m^2].
    Returns:
        (mean (n,), cov (n, n)) of the weights given the observation.
    """
    who = "condition_weights"
    sigma2 = positive_number(obs_noise, "obs_noise", who)
    mean_w, cov_w, H, obs = (as_float_array(a, f"{who}: {name}") for a, name in
                             ((mean_w, "mean_w"), (cov_w, "cov_w"), (H, "H"), (obs, "obs")))
    n = mean_w.shape[0] if mean_w.ndim == 1 else -1
    if n < 1 or cov_w.shape != (n, n) or H.ndim != 2 or H.shape[1] != n or obs.shape != (H.shape[0],):
        raise ShapeError(
            f"{who}: mean {mean_w.shape}, cov {cov_w.shape}, H {H.shape}, obs {obs.shape} do not match; "
            "pass mean (n,), cov (n, n), H (m, n) and obs (m,)"
        )
    for arr, name in ((mean_w, "mean_w"), (cov_w, "cov_w"), (H, "H"), (obs, "obs")):
        require_finite(arr, f"{who}: {name}")
    prec, _ = chol_inv_logdet(cov_w, "condition_weights: the prior weight covariance")
    post_cov, _ = chol_inv_logdet(prec + H.T @ H / sigma2, "condition_weights: the posterior precision")
    post_mean = post_cov @ (prec @ mean_w + H.T @ obs / sigma2)
    return post_mean, post_cov


def explicit_posterior(prec: np.ndarray, prior_info: np.ndarray, phi: np.ndarray, gram_b: np.ndarray,
                       sigma2: float, dim: int, what: str) -> ExplicitPosterior:
    """The weight posterior of eq 4.2 (information form) for a full observation of the human block, explicit.

    The weights are ``[w_h; w_r]`` (human block first, ``dim·B`` each, dimension-major). With the
    prior precision ``prec`` = Σ⁻¹ (n, n), the prior information ``prior_info`` = Σ⁻¹ μ (n,) and the
    observation's Gram matrix ``gram_b`` = Φ_oᵀ Φ_o (B, B), the posterior precision is
    ``Λ = Σ⁻¹ + Hᵀ H / σ²`` (``Hᵀ H`` block diagonal with ``gram_b`` on the human blocks) and the
    mean ``Λ⁻¹ (prior_info + Hᵀ D / σ²)``. ``phi`` (T, B) gives the robot's per-step covariance;
    ``what`` names the precision in the error of a matrix that is not positive definite.
    """
    nh = dim * gram_b.shape[0]
    g_h = np.kron(np.eye(dim), gram_b) / sigma2
    lam = prec.copy()
    lam[:nh, :nh] += g_h
    post_cov, prec_logdet = chol_inv_logdet(lam, what)
    return ExplicitPosterior(
        cov=post_cov, offset=post_cov @ prior_info, gain=np.ascontiguousarray(post_cov[:, :nh]), g_h=g_h,
        logdet=prec_logdet, robot_cov=step_covariance(phi, post_cov[nh:, nh:]))


def factored_posterior(prec: np.ndarray, prior_info: np.ndarray, phi: np.ndarray, gram_b: np.ndarray,
                       sigma2: float, dim: int, what: str) -> FactoredPosterior:
    """:func:`explicit_posterior`'s posterior by the Cholesky factor of ``Λ`` (a partial observation's,
    used once: it inverts no n x n matrix)."""
    B = gram_b.shape[0]
    nh = dim * B
    gram_s = gram_b / sigma2
    lam = prec.copy()
    for d in range(dim):  # + Hᵀ H / σ²: block diagonal in the human block
        lam[d * B:(d + 1) * B, d * B:(d + 1) * B] += gram_s
    L = _cholesky_lower(lam, what)
    inv_rr, _ = dtrtri(L[nh:, nh:], lower=1)  # L_rr⁻¹ (lower; L_rr is non-singular, L being a factor)
    return FactoredPosterior(
        chol=L, prior_info=prior_info, gram_s=gram_s, logdet=2.0 * float(np.sum(np.log(np.diagonal(L)))),
        robot_cov=step_covariance_sqrt(phi, inv_rr))


class InteractionProMP(Params):
    """Interaction ProMP with an optional mixture of K components (Maeda 2014, Ewerton 2015).

    Args:
        n_basis: basis functions per dimension B (10-20 for 200-step movements);
            must not exceed the demonstrations' number of steps.
        width: basis width (standard deviation in phase units); None for the
            default of :func:`tpinfer.basis.default_width`.
        ridge: ridge ρ of the per-demonstration least squares (dimensionless, > 0).
        obs_noise: observation noise variance σ² of the human positions, in
            [m^2] (default 1e-5, about 3 mm standard deviation); must be > 0.
        n_components: K, mixture components (1: plain interaction ProMP).
        cov_reg: variance added to the diagonal of each component's weight
            covariance, in [m^2] (> 0).
        n_pca: principal components of the weight vectors the mixture EM runs
            in (capped at N - 1); unused for K = 1.
        random_state: Generator, int seed or None (seed 0) for the mixture's EM
            initialisation; unused for K = 1.

    Fitted attributes: ``weights_`` (N, 2·D·B) per-demonstration weights,
    ``priors_`` (K,), ``weight_mean_`` (K, 2·D·B), ``weight_cov_``
    (K, 2·D·B, 2·D·B), ``gripper_`` (T,) training gripper schedule (per-step mean
    thresholded at 0.5, :func:`tpinfer.demonstration.gripper_schedule`),
    ``human_mean_`` (T, D) and ``robot_mean_`` (T, D) training means,
    ``responsibilities_`` (N, K) of the training demonstrations,
    ``n_components_`` (components left non-empty by EM), ``n_steps_``, ``dim_``,
    ``human_duration_`` (mean real duration of the training human movements [s], None when a
    demonstration has none).

    Partial observation: ``supports_partial = True`` (the convention of
    ``scenarios.methods.BoundMethod``): ``predict(prefix, phase="auto", sample_dt=dt)``.
    """

    #: It predicts from the first part of a human movement (``predict(..., phase=...)``).
    supports_partial = True

    def __init__(
        self,
        n_basis: int = 15,
        width: float | None = None,
        ridge: float = 1e-6,
        obs_noise: float = 1e-5,
        n_components: int = 1,
        cov_reg: float = 1e-4,
        n_pca: int = 5,
        random_state: np.random.Generator | int | None = None,
    ) -> None:
        self.n_basis = n_basis
        self.width = width
        self.ridge = ridge
        self.obs_noise = obs_noise
        self.n_components = n_components
        self.cov_reg = cov_reg
        self.n_pca = n_pca
        self.random_state = random_state
        self._check_params()

    # ------------------------------------------------------------------ setup
    def _check_params(self) -> None:
        who = "InteractionProMP"
        self._width = check_basis_params(self.n_basis, self.width, who)
        self._ridge = positive_number(self.ridge, "ridge", who)
        self._sigma2 = positive_number(self.obs_noise, "obs_noise (Σ_D, variance in m^2)", who)
        if not np.isfinite(1.0 / self._sigma2):
            raise NonFiniteError(f"{who}: obs_noise = {self._sigma2:g} is so small that 1 / obs_noise overflowed "
                                 "to inf; increase obs_noise (a variance in m^2, e.g. 1e-5)")
        self._cov_reg = positive_number(self.cov_reg, "cov_reg", who)
        for name in ("n_components", "n_pca"):
            integer(getattr(self, name), name, who, low=1)
        as_generator(self.random_state)  # validates

    def _parameters_changed(self) -> None:
        """``set_params`` checks the new values as the constructor does."""
        self._check_params()

    def basis(self, phase: np.ndarray) -> np.ndarray:
        """The model's basis matrix Φ (len(phase), B) at the given phases in [0, 1]."""
        return gaussian_basis(phase, int(self.n_basis), self._width)

    # -------------------------------------------------------------------- fit
    def fit(self, demos: Sequence[Demonstration]) -> InteractionProMP:
        """Fit the weight distribution to the demonstrations; returns self."""
        self._check_params()
        K = int(self.n_components)
        demos = as_demo_list(demos)
        T, D = check_demonstrations(demos, min_count=2)
        if len(demos) < K:  # a mixture component needs a demonstration of its own
            raise InsufficientDataError(f"InteractionProMP: n_components = {K} needs at least {K} training "
                                        f"demonstrations (one per component), got {len(demos)}; give "
                                        f"n_components={len(demos)} or fewer")
        B = int(self.n_basis)
        check_basis_fits(B, T, "InteractionProMP", " (10-20 for 200 steps)")
        phi = self.basis(np.linspace(0.0, 1.0, T))
        Y = np.stack([np.concatenate([d.human, d.robot], axis=1) for d in demos])  # (N, T, 2D)
        gram = phi.T @ phi
        W = np.linalg.solve(gram + self._ridge * np.eye(B), phi.T @ Y)  # (N, B, 2D)
        weights = np.swapaxes(W, 1, 2).reshape(len(demos), 2 * D * B)

        resp, priors = self._mixture_responsibilities(weights, K)
        nk = resp.sum(axis=0)
        keep = nk > 1e-6 * len(demos)
        resp, priors, nk = resp[:, keep], priors[keep] / priors[keep].sum(), nk[keep]
        means = (resp.T @ weights) / nk[:, None]
        diffs = weights[None, :, :] - means[:, None, :]  # (K, N, n)
        covs = np.einsum("nk,kni,knj->kij", resp, diffs, diffs) / nk[:, None, None]
        covs += self._cov_reg * np.eye(weights.shape[1])
        require_finite_result(covs, "InteractionProMP.fit: the weight covariance")

        self.n_steps_, self.dim_ = T, D
        self.weights_, self.responsibilities_ = weights, resp
        self.priors_, self.weight_mean_, self.weight_cov_ = priors, means, covs
        self.n_components_ = len(priors)  # components EM left non-empty (<= n_components)
        self.human_mean_ = np.mean([d.human for d in demos], axis=0)
        self.robot_mean_ = np.mean([d.robot for d in demos], axis=0)
        self.gripper_ = gripper_schedule(demos)
        durs = [d.duration for d in demos]
        self.human_duration_ = None if any(v is None for v in durs) else float(np.mean(durs))
        self._phi = phi
        self._phi_t_scaled = phi.T / self._sigma2  # Φᵀ / σ², for Hᵀ D / σ²
        self._prec, self._logdet = [], []
        for k in range(len(priors)):
            prec, logdet = chol_inv_logdet(covs[k], f"InteractionProMP: weight covariance of component {k}")
            self._prec.append(prec)
            self._logdet.append(logdet)
        self._full = self._precompute(phi, gram)
        nh = D * B
        self._human_refs = [np.ascontiguousarray(phi @ m[:nh].reshape(D, B).T) for m in means]
        return self

    def _mixture_responsibilities(self, weights: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
        """(N, K) responsibilities and (K,) priors of the mixture over weight vectors."""
        N = weights.shape[0]
        if K == 1:
            return np.ones((N, 1)), np.ones(1)
        from sklearn.mixture import GaussianMixture  # only needed for K > 1

        centred = weights - weights.mean(axis=0)
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        q = max(1, min(int(self.n_pca), N - 1, int(np.sum(s > 1e-12 * max(s[0], 1e-300)))))
        if s[0] <= 1e-12:
            raise DegenerateInputError(
                f"InteractionProMP: all {N} demonstrations have the same weights; a mixture of "
                f"K = {K} components needs distinct demonstrations (use n_components=1)"
            )
        scores = centred @ vt[:q].T
        reg = max(1e-3 * float(np.mean(scores.var(axis=0))), 1e-12)
        seed = int(as_generator(self.random_state).integers(2**31 - 1))
        gmm = GaussianMixture(
            n_components=K, covariance_type="full", reg_covar=reg, n_init=5, random_state=seed
        ).fit(scores)
        return gmm.predict_proba(scores), np.asarray(gmm.weights_, dtype=np.float64)

    def _precompute(self, phi: np.ndarray, gram_b: np.ndarray) -> list[ExplicitPosterior]:
        """Per component: the posterior of an observation with basis ``phi`` by its covariance
        (the full observation's, built once at fit and applied to every predict)."""
        return [explicit_posterior(self._prec[k], self._prec[k] @ self.weight_mean_[k], self._phi, gram_b,
                                   self._sigma2, self.dim_, f"InteractionProMP: posterior precision of component {k}")
                for k in range(len(self.priors_))]

    def _factorise(self, gram_b: np.ndarray) -> list[FactoredPosterior]:
        """Per component: the posterior of an observation with Gram matrix ``gram_b = Φ_oᵀ Φ_o``
        by its Cholesky factor (a partial observation's, used once; :mod:`tpinfer.weight_posterior`)."""
        return [factored_posterior(self._prec[k], self._prec[k] @ self.weight_mean_[k], self._phi, gram_b,
                                   self._sigma2, self.dim_, f"InteractionProMP: posterior precision of component {k}")
                for k in range(len(self.priors_))]

    # ---------------------------------------------------------------- predict
    def _observe(self, human, phase, who: str, sample_dt: float | None = None
                 ) -> tuple[np.ndarray, float, list[dict], np.ndarray]:
        """Checked observation (n, D), its phase fraction, the per-component cache and ``Hᵀ D / σ²``."""
        if not hasattr(self, "weight_mean_"):
            raise NotFittedError(f"InteractionProMP: call fit(demos) before {who}")
        T, D = self.n_steps_, self.dim_
        y = as_trajectory(human, f"InteractionProMP.{who}: human", dims=(D,))
        if phase is None:
            if y.shape[0] != T:
                raise ShapeError(
                    f"InteractionProMP.{who}: human has {y.shape[0]} steps but the model has {T}; resample "
                    "it (tpinfer.resample) or pass phase='auto' (or a fraction) for a partial movement"
                )
            frac, cache, phi_o = 1.0, self._full, self._phi
        else:
            frac = self._phase_value(phase, y, sample_dt)
            phi_o = self.basis(np.linspace(0.0, frac, y.shape[0]))
            cache = self._factorise(phi_o.T @ phi_o)
        u = (phi_o.T @ y).T.reshape(-1) / self._sigma2  # Hᵀ D / σ², human block (D·B,)
        require_finite_result(u, f"InteractionProMP.{who}: Hᵀ D / obs_noise")
        return y, frac, cache, u

    def predict(self, human, known_frames: Mapping | None = None, *, phase: float | str | None = None,
                sample_dt: float | None = None) -> Prediction:
        """Predict the robot's trajectory from the human's (eq 4.2, mixture-weighted).

        Args:
            human: (T, D) full human trajectory on the model's T steps, or with
                ``phase`` given, (n, D) its first part (n >= 2 samples), in [m].
            known_frames: ignored (the ProMP infers no frames); accepted for
                the common method API.
            phase: None for a full observation; a number in (0, 1] saying which
                fraction of the movement ``human`` covers; ``"auto"`` to estimate
                that fraction by DTW (§4.2.2).
            sample_dt: the period of ``human``'s samples in [s] (a partial
                observation sampled uniformly in time): with it ``"auto"`` compares
                velocities too, reliable late in the movement (:meth:`estimate_phase`).
        Returns:
            :class:`Prediction` with the full-length robot mean (T, D), its
            per-step covariance (T, D, D) [m^2], ``frames = {}``, the training
            gripper schedule (thresholded mean), and ``info`` holding ``responsibilities``
            (K,), ``phase``, ``n_observed`` and, for a partial observation, the
            predicted full human trajectory ``human``.
        """
        if not hasattr(self, "weight_mean_"):
            raise NotFittedError("InteractionProMP: call fit(demos) before predict")
        optional_mapping(known_frames, "known_frames", "InteractionProMP.predict")
        y, frac, cache, u = self._observe(human, phase, "predict", sample_dt)
        D, B = self.dim_, int(self.n_basis)
        nh = D * B
        post_means = [c.mean(u) for c in cache]
        K = len(cache)
        if K == 1:
            resp = np.ones(1)
        else:
            logp = np.log(self.priors_) + self._log_likelihoods(cache, u, float(np.sum(y * y)), y.size)
            p = np.exp(logp - logp.max())
            resp = p / p.sum()
        robot_w = [m[nh:].reshape(D, B).T for m in post_means]
        means = np.stack([self._phi @ w for w in robot_w])  # (K, T, D)
        if K == 1:
            mean, cov = means[0], cache[0].robot_cov.copy()
        else:
            mean = np.einsum("k,ktd->td", resp, means)
            second = np.einsum("k,ktde->tde", resp, np.stack([c.robot_cov for c in cache]))
            second += np.einsum("k,ktd,kte->tde", resp, means, means)
            cov = second - mean[:, :, None] * mean[:, None, :]
            cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
        require_finite_result(mean, "InteractionProMP.predict: the robot mean")
        info = {"responsibilities": resp, "phase": frac, "n_observed": y.shape[0]}
        if phase is not None:
            hum = np.stack([self._phi @ m[:nh].reshape(D, B).T for m in post_means])
            info["human"] = np.einsum("k,ktd->td", resp, hum)
        return Prediction(mean, cov, {}, self.gripper_.copy(), info)

    def log_likelihood(self, human, *, phase: float | str | None = None) -> np.ndarray:
        """Log-density of the observed human positions under each component, (K,) [nats].

        ``log N(D | H μ_k, Σ_D + H Σ_k Hᵀ)`` with the observation matrix ``H`` of
        the observed steps (all T, or the first part with ``phase`` as in
        :meth:`predict`), ``Σ_D = obs_noise · I``. The mixture's marginal
        log-likelihood is ``logsumexp(log priors_ + log_likelihood(human))`` and
        the responsibilities of :meth:`predict` are its softmax.
        """
        y, _, cache, u = self._observe(human, phase, "log_likelihood")
        return self._log_likelihoods(cache, u, float(np.sum(y * y)), y.size)

    def _phase_value(self, phase, y: np.ndarray, sample_dt: float | None = None) -> float:
        if isinstance(phase, str):
            if phase != "auto":
                raise ParameterError(f"InteractionProMP.predict: phase must be None, 'auto' or a number in (0, 1], "
                                     f"got {phase!r}")
            return self.estimate_phase(y, sample_dt=sample_dt)
        frac = positive_number(phase, "phase", "InteractionProMP.predict")
        if frac > 1.0:
            raise ParameterError(f"InteractionProMP.predict: phase must lie in (0, 1], got {phase!r}")
        return frac

    def estimate_phase(self, human_partial, *, sample_dt: float | None = None) -> float:
        """Fraction of the movement covered by ``human_partial``, by open-end DTW (§4.2.2).

        The references are the human mean trajectories of the mixture
        components (``Φ μ_k`` of the human weights; for K = 1 the ProMP mean,
        which equals the training mean up to the basis fit); the component
        whose mean the observation matches at the lowest DTW cost gives the
        phase. With ``sample_dt`` (the observation's sample period, in [s]) and
        known training durations the DTW compares positions and velocities
        (:func:`tpinfer.phase.dtw_prefix_costs_with_velocity`; the references'
        sample period is ``human_duration_ / (T - 1)``).
        """
        if not hasattr(self, "human_mean_"):
            raise NotFittedError("InteractionProMP: call fit(demos) before estimate_phase")
        y = as_trajectory(human_partial, "InteractionProMP.estimate_phase: human", dims=(self.dim_,))
        best, frac = np.inf, 1.0
        if sample_dt is not None:
            sample_dt = positive_number(sample_dt, "sample_dt", "InteractionProMP.estimate_phase")
        ref_dt = None if self.human_duration_ is None else self.human_duration_ / (self.n_steps_ - 1)
        for ref in self._human_refs:
            costs = (dtw_prefix_costs(y, ref) if sample_dt is None or ref_dt is None
                     else dtw_prefix_costs_with_velocity(y, ref, sample_dt, ref_dt))
            j = int(np.argmin(costs))
            if costs[j] < best:
                best, frac = float(costs[j]), max(j, 1) / (costs.shape[0] - 1)
        return frac

    def _log_likelihoods(self, cache, u, yy, m_obs) -> np.ndarray:
        """``log N(D | H μ_k, Σ_D + H Σ_k Hᵀ)`` per component, in weight space (Woodbury, det lemma).

        Mahalanobis term: ``|D - Hμ|²/σ² - rᵀ Λ⁻¹ r`` with ``r = Hᵀ (D - Hμ) / σ²`` and the
        posterior precision ``Λ = Σ_k⁻¹ + Hᵀ H / σ²``; log-determinant (matrix
        determinant lemma): ``log det(σ² I + H Σ_k Hᵀ) = m log σ² + log det Σ_k + log det Λ``.
        """
        nh = self.dim_ * int(self.n_basis)
        out = np.empty(len(cache))
        for k, c in enumerate(cache):
            mu_h = self.weight_mean_[k][:nh]
            g_mu = c.human_gram(mu_h)
            hr = u - g_mu  # Hᵀ (D - H μ) / σ², human block
            rr = yy - 2.0 * self._sigma2 * (u @ mu_h) + self._sigma2 * (mu_h @ g_mu)  # |D - Hμ|²
            maha = rr / self._sigma2 - c.human_quad(hr)
            logdet = m_obs * np.log(self._sigma2) + self._logdet[k] + c.logdet  # c.logdet: log det Λ
            out[k] = -0.5 * (maha + logdet + m_obs * np.log(2.0 * np.pi))
        return out


__all__ = ["InteractionProMP", "as_generator", "condition_weights", "explicit_posterior", "factored_posterior"]
