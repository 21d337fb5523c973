"""Dynamic movement primitives (eq 2.13-2.18) and DMP interaction primitives (Amor et al. 2014).

DMP. Per dimension, on normalised time t in [0, 1] (τ = 1, so velocities are
in [m per movement duration]):

    ż = α_y (β_y (g - y) - z) + f(x),   ẏ = z                      (eq 2.14)
    f(x) = Σ_i ψ_i(x) w_i / Σ_j ψ_j(x) · x                          (eq 2.15)
    ψ_i(x) = exp(-(x - c_i)^2 / (2 σ_i^2)),  x(t) = exp(-α_x t)     (eq 2.16)

The centres ``c_i = x(t_i)`` follow evenly spaced times ``t_i`` and each width
``σ_i`` is ``width_factor`` times the gap to the next centre. The weights
solve the least-squares problem ``Φ w = F`` (eq 2.18, with a tiny ridge) for
the forcing targets ``F = ÿ - α_y (β_y (g - y) - ẏ)`` (eq 2.17 with τ = 1;
derivatives by second-order finite differences), with ``g`` the last sample.

Departure from eq 2.15: the amplitude factor ``(g - y_0)`` is left out (as in
Amor et al. 2014's interaction primitives). With it the weights are
``F / (g - y_0)``, unbounded for a dimension that barely moves, and no longer
linear in the trajectory, which breaks the Gaussian over parameters.

Because the amplitude factor is left out, the roll-out is *affine* in the
parameters (w, g) for a fixed start state: ``y = M_w w + m_g g + m_0 y_0 + m_v v_0``.
The map is computed once by integrating the linear system for unit inputs
(semi-implicit Euler, ``substeps`` per sample), so a roll-out is a matrix
product, and covariances propagate through it exactly.

DMP interaction primitive (Amor 2014). Each demonstration gives the human's
and the robot's DMP parameters, ``p = [w_1, g_1, ..., w_D, g_D]`` per agent;
a joint Gaussian over ``[p_H; p_R]`` (sample mean and covariance,
regularised) is conditioned on the parameters of the observed human movement
(eq 2.20, 2.21, :func:`tpinfer.gaussians.condition_gaussian`) with an
observation noise ``Σ_D = σ² L Lᵀ``, where ``L`` is the (linear) map from a
trajectory to its DMP parameters (eq 2.17-2.18): white position noise of
variance σ² seen through the finite differences and the 1/x of the forcing
term. Without it the late weights (x small) and the acceleration terms, which
carry mostly noise and speed variation, dominate the regression from only N
demonstrations; with it the DMP-IP's held-out error on the task
demonstrations fell by a factor 2-5 (the ``studies/promp_check/promp_accuracy.py``
figures). The robot's
DMP is rolled out from the training mean start. Its per-step covariance is
the exact linear propagation ``M Σ_R|H Mᵀ`` of the parameter posterior.

Regularisation. The weights (accelerations, tens of m per unit time²) and the
goals (m) have very different scales, so the covariance is loaded relative to
each parameter's variance: ``Σ + cov_reg · diag(max(diag Σ, floor))`` (default ``cov_reg`` 1e-4), with
``floor = 1e-9 · max(diag Σ)``. This is a ridge on the human-to-robot
regression, invariant to the units of each parameter.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from tpinfer._validate import (
    as_float_array,
    as_trajectory,
    check_basis_fits,
    integer,
    observation,
    optional_mapping,
    positive_number,
    require_finite,
    require_finite_result,
)
from tpinfer.basis import step_covariance
from tpinfer.demonstration import (
    Demonstration,
    Prediction,
    as_demo_list,
    check_demonstrations,
    gripper_schedule,
    resample,
)
from tpinfer.errors import NotFittedError, ParameterError, ShapeError
from tpinfer.gaussians import condition_gaussian
from tpinfer.params import Params
from tpinfer.phase import partial_observation, prefix_steps

#: Fewest samples a DMP can be fitted to: eq 2.17 takes second-order finite differences.
MIN_STEPS = 3


@functools.lru_cache(maxsize=16)
def _rollout_map(ay: float, by: float, ax: float, wf: float, B: int, S: int, T: int) -> np.ndarray:
    """Responses (T, B + 3) of eq 2.14 to each unit weight, the goal, y_0 and v_0 (see :meth:`DMP.rollout_map`).

    Semi-implicit Euler with substep h, ``z' = z + h (α_y (β_y (g - y) - z) + f)``,
    ``y' = y + h z'``, is the linear recursion ``s' = A s + c u`` on ``s = (y, z)``
    with ``c = (h², h)`` and input ``u = f + α_y β_y g``. Over one sample (S
    substeps) ``s_{i+1} = A^S s_i + Σ_m A^(S-1-m) c u_{i,m}``: the input sums of all
    samples are one matrix product, and the recursion runs once per sample, not
    per substep (O(T) time and memory).
    """
    n = (T - 1) * S
    h = 1.0 / n
    # A = I + E; the powers are kept as A^k - I (no cancellation against the identity)
    E = np.array([[-h * h * ay * by, h * (1.0 - h * ay)], [-h * ay * by, -h * ay]])
    powers = [np.zeros((2, 2))]
    for _ in range(S):
        powers.append(powers[-1] + (E @ powers[-1] + E))
    c = np.array([h * h, h])
    kernel = np.stack([c + powers[S - 1 - m] @ c for m in range(S)])  # (S, 2): A^(S-1-m) c
    cols = B + 3
    u = np.zeros((n, cols))
    u[:, :B] = _forcing_rows(ax, wf, B, np.arange(n) * h)  # unit weights: the forcing term per substep
    u[:, B] = ay * by  # unit goal: the constant input α_y β_y g
    inputs = np.einsum("ms,imc->isc", kernel, u.reshape(T - 1, S, cols))  # (T - 1, 2, cols)
    step = powers[S]  # A^S - I
    state = np.zeros((2, cols))
    state[0, B + 1] = 1.0  # y_0 column
    state[1, B + 2] = 1.0  # v_0 column
    out = np.empty((T, cols))
    out[0] = state[0]
    for i in range(T - 1):
        state = state + (step @ state + inputs[i])
        out[i + 1] = state[0]
    out.setflags(write=False)
    return out


def clear_rollout_cache() -> None:
    """Forget the cached roll-out maps (:meth:`DMP.rollout_map`), e.g. to time a cold fit."""
    _rollout_map.cache_clear()


def derivative_matrix(steps: int) -> sp.csr_matrix:
    """``np.gradient(y, 1 / (steps - 1), edge_order=2)`` as a sparse (steps, steps) matrix.

    Central differences inside, one-sided second-order differences at the two
    ends; 3 entries per row, so applying it (or its transpose) is O(steps).
    """
    T = int(steps)
    dt = 1.0 / (T - 1)
    rows = np.repeat(np.arange(T), 3)
    cols = np.concatenate([[0, 1, 2], np.stack([np.arange(T - 2)] * 3, axis=1).ravel() + np.tile([0, 1, 2], T - 2),
                           [T - 3, T - 2, T - 1]])
    inner = np.tile([-0.5 / dt, 0.0, 0.5 / dt], T - 2)
    vals = np.concatenate([[-1.5 / dt, 2.0 / dt, -0.5 / dt], inner, [0.5 / dt, -2.0 / dt, 1.5 / dt]])
    return sp.csr_matrix((vals, (rows, cols)), shape=(T, T))


def _forcing_rows(ax: float, wf: float, B: int, t: np.ndarray) -> np.ndarray:
    """Rows ``ψ(x(t)) / Σψ · x(t)`` (len(t), B) of the forcing term, eq 2.15-2.16."""
    c = np.exp(-ax * np.linspace(0.0, 1.0, B))
    gaps = np.abs(np.diff(c))
    sig = wf * np.append(gaps, gaps[-1])
    x = np.exp(-ax * np.asarray(t, dtype=np.float64).reshape(-1))
    expo = -0.5 * ((x[:, None] - c[None, :]) / sig[None, :]) ** 2
    expo -= expo.max(axis=1, keepdims=True)
    psi = np.exp(expo)
    return psi / psi.sum(axis=1, keepdims=True) * x[:, None]


class _DMPSettings(Params):
    """The parameters of the per-dimension DMP, shared by :class:`DMP` and :class:`DMPInteractionPrimitive`."""

    def __init__(self, n_basis, alpha_y, beta_y, alpha_x, width_factor, ridge, substeps) -> None:
        self.n_basis = n_basis
        self.alpha_y = alpha_y
        self.beta_y = beta_y
        self.alpha_x = alpha_x
        self.width_factor = width_factor
        self.ridge = ridge
        self.substeps = substeps

    def _dmp_settings(self) -> tuple:
        return (self.n_basis, self.alpha_y, self.beta_y, self.alpha_x, self.width_factor, self.ridge, self.substeps)


class DMP(_DMPSettings):
    """A discrete DMP per dimension on normalised time (eq 2.13-2.18).

    Args:
        n_basis: Gaussian basis functions B of the forcing term (>= 2).
        alpha_y: spring gain α_y (> 0), in [1 / movement duration].
        beta_y: damper ratio β_y (> 0); None for α_y / 4 (critical damping).
        alpha_x: decay α_x of the canonical system x(t) = exp(-α_x t) (> 0).
        width_factor: basis width σ_i as a multiple of the gap between centres.
        ridge: ridge of the weight least squares (dimensionless, >= 0).
        substeps: integration substeps per sample of the roll-out (>= 1).

    Fitted attributes (after :meth:`fit`): ``weights_`` (D, B), ``goal_`` (D,),
    ``start_`` (D,), ``start_velocity_`` (D,), ``n_steps_``.
    """

    def __init__(
        self,
        n_basis: int = 30,
        alpha_y: float = 25.0,
        beta_y: float | None = None,
        alpha_x: float = 4.0,
        width_factor: float = 1.0,
        ridge: float = 1e-8,
        substeps: int = 10,
    ) -> None:
        super().__init__(n_basis, alpha_y, beta_y, alpha_x, width_factor, ridge, substeps)
        self._check_params()

    def _check_params(self, who: str = "DMP") -> None:
        integer(self.n_basis, "n_basis", who, low=2)
        integer(self.substeps, "substeps", who, low=1)
        self._ay = positive_number(self.alpha_y, "alpha_y", who)
        self._by = self._ay / 4.0 if self.beta_y is None else positive_number(self.beta_y, "beta_y", who)
        self._ax = positive_number(self.alpha_x, "alpha_x", who)
        self._wf = positive_number(self.width_factor, "width_factor", who)
        self._ridge = positive_number(self.ridge, "ridge", who, allow_zero=True)
        self._lstsq_cache: dict[int, np.ndarray] = {}  # T -> (B, T) least-squares operator

    def _parameters_changed(self) -> None:
        """``set_params`` checks the new values and refreshes the gains and the cache."""
        self._check_params()

    # -------------------------------------------------------------- helpers
    def forcing_basis(self, t: np.ndarray) -> np.ndarray:
        """Rows ``ψ(x(t)) / Σψ · x(t)`` of the forcing term at normalised times ``t`` (len(t), B)."""
        return _forcing_rows(self._ax, self._wf, int(self.n_basis), t)

    def _check_steps(self, T: int, who: str) -> None:
        if T < MIN_STEPS:
            raise ShapeError(
                f"{who}: a movement of {T} steps is too short; eq 2.17 needs at least {MIN_STEPS} samples "
                "(resample it, tpinfer.resample)"
            )
        if int(self.n_basis) > T:
            raise ParameterError(
                f"{who}: n_basis = {self.n_basis} exceeds the {T} steps of the movement; use n_basis <= {T}"
            )

    def parameters(self, traj: np.ndarray) -> np.ndarray:
        """DMP parameters of trajectories: (..., T, D) -> (..., D, B + 1), ``[w, g]`` per dimension.

        Weights from eq 2.17-2.18 with ``g`` the last sample; ``traj`` in [m].
        """
        traj = as_float_array(traj, "DMP.parameters: traj", "a (..., T, D) array")
        if traj.ndim < 2:
            raise ShapeError(f"DMP.parameters: traj must be a (..., T, D) array, got shape {traj.shape}")
        require_finite(traj, "DMP.parameters: traj")
        T = traj.shape[-2]
        self._check_steps(T, "DMP")
        dt = 1.0 / (T - 1)
        vel = np.gradient(traj, dt, axis=-2, edge_order=2)
        acc = np.gradient(vel, dt, axis=-2, edge_order=2)
        goal = traj[..., -1:, :]
        F = acc - self._ay * (self._by * (goal - traj) - vel)  # eq 2.17 with τ = 1
        solve = self._lstsq_operator(T)  # (B, T)
        w = np.einsum("bt,...td->...db", solve, F)
        return np.concatenate([w, np.swapaxes(goal, -1, -2)], axis=-1)

    def parameter_map(self, steps: int) -> np.ndarray:
        """The linear map L (B + 1, T) from one dimension's samples to its ``[w, g]`` (eq 2.17-2.18).

        ``parameters(y)[d] = L @ y[:, d]``. Built from the sparse finite-difference
        matrix G (:func:`derivative_matrix`): the forcing targets are
        ``F = (G² + α_y G + α_y β_y I) y - α_y β_y y_T``, so ``L_w = S (G² + α_y G + α_y β_y I)``
        with the rank-one goal term on its last column, where ``S`` is the (B, T)
        least-squares operator; O(B·T) time and memory.
        """
        T = int(steps)
        self._check_steps(T, "DMP")
        solve = self._lstsq_operator(T)
        G = derivative_matrix(T)
        ab = self._ay * self._by
        lin = G @ G + self._ay * G + ab * sp.identity(T, format="csr")
        L = np.zeros((solve.shape[0] + 1, T))
        L[:-1] = (lin.T @ solve.T).T
        L[:-1, -1] -= ab * solve.sum(axis=1)
        L[-1, -1] = 1.0
        return L

    def _lstsq_operator(self, T: int) -> np.ndarray:
        if T not in self._lstsq_cache:
            phi = self.forcing_basis(np.linspace(0.0, 1.0, T))
            B = phi.shape[1]
            self._lstsq_cache[T] = np.linalg.solve(phi.T @ phi + self._ridge * np.eye(B), phi.T)
        return self._lstsq_cache[T]

    def rollout_map(self, T: int) -> np.ndarray:
        """Affine roll-out map (T, B + 3): ``y = R @ [w, g, y_0, v_0]`` per dimension, in [m].

        Integrates eq 2.14 (τ = 1) for unit inputs with semi-implicit Euler at
        ``substeps`` substeps per sample (cached per parameter set; read-only;
        :func:`clear_rollout_cache` empties the cache).
        """
        return _rollout_map(self._ay, self._by, self._ax, self._wf, int(self.n_basis), int(self.substeps), int(T))

    # ------------------------------------------------------------------ API
    def fit(self, traj) -> DMP:
        """Fit one trajectory (T, D) in [m], T >= 3; returns self."""
        self._check_params()
        y = as_trajectory(traj, "DMP.fit: trajectory", dims=(1, 2, 3))
        T = y.shape[0]
        self._check_steps(T, "DMP")
        p = self.parameters(y)
        self.weights_, self.goal_ = p[:, :-1], p[:, -1]
        self.start_ = y[0].copy()
        self.start_velocity_ = np.gradient(y, 1.0 / (T - 1), axis=0, edge_order=2)[0]
        self.n_steps_ = T
        return self

    def _point(self, value, default: np.ndarray, name: str) -> np.ndarray:
        if value is None:
            return default
        D = default.shape[0]
        arr = as_float_array(value, f"DMP.rollout: {name}", f"a ({D},) point")
        if arr.size != D:
            raise ShapeError(f"DMP.rollout: {name} must have {D} coordinates (the fitted D), got shape {arr.shape}")
        arr = arr.reshape(D)
        require_finite(arr, f"DMP.rollout: {name}")
        return arr

    def rollout(self, steps: int | None = None, start=None, goal=None) -> np.ndarray:
        """Roll out the fitted DMP over ``steps`` samples of [0, 1]; optional new start/goal in [m]."""
        if not hasattr(self, "weights_"):
            raise NotFittedError("DMP: call fit(trajectory) before rollout")
        T = self.n_steps_ if steps is None else integer(steps, "steps", "DMP.rollout", low=2)
        y0 = self._point(start, self.start_, "start")
        g = self._point(goal, self.goal_, "goal")
        v0 = self.start_velocity_ * (1.0 if start is None else 0.0)
        params = np.concatenate([self.weights_, g[:, None], y0[:, None], v0[:, None]], axis=1)  # (D, B + 3)
        return self.rollout_map(T) @ params.T


class DMPInteractionPrimitive(_DMPSettings):
    """DMP interaction primitive (Amor et al. 2014) with the common fit / predict API.

    Args:
        n_basis, alpha_y, beta_y, alpha_x, width_factor, ridge, substeps: of the
            per-dimension :class:`DMP` (shared by human and robot).
        obs_noise: variance σ² of white noise on the observed human positions,
            in [m^2] (> 0), propagated to the human's DMP parameters (see
            the module notes; default 1e-4, a 1 cm standard deviation).
        cov_reg: relative diagonal loading of the parameter covariance (> 0).

    Fitted attributes: ``params_`` (N, 2·D·(B+1)) per-demonstration parameters
    (human then robot, ``[w, g]`` per dimension), ``mean_`` and ``cov_`` of the
    joint Gaussian, ``robot_start_`` (D,), ``robot_start_velocity_`` (D,),
    ``gripper_`` (T,), ``robot_mean_`` (T, D) training mean, ``param_noise_``
    (Σ_D of the human parameters).
    """

    def __init__(self, n_basis: int = 30, alpha_y: float = 25.0, beta_y: float | None = None, alpha_x: float = 4.0,
                 width_factor: float = 1.0, ridge: float = 1e-8, substeps: int = 10, obs_noise: float = 1e-4,
                 cov_reg: float = 1e-4) -> None:
        super().__init__(n_basis, alpha_y, beta_y, alpha_x, width_factor, ridge, substeps)
        self.obs_noise = obs_noise
        self.cov_reg = cov_reg
        self._make_dmp()

    def _make_dmp(self) -> DMP:
        who = "DMPInteractionPrimitive"
        self._cov_reg = positive_number(self.cov_reg, "cov_reg", who)
        self._sigma2 = positive_number(self.obs_noise, "obs_noise (variance in m^2)", who)
        try:
            return DMP(*self._dmp_settings())
        except ParameterError as exc:
            raise ParameterError(str(exc).replace("DMP:", f"{who}:", 1)) from None

    def _parameters_changed(self) -> None:
        """``set_params`` checks the new values as the constructor does."""
        self._make_dmp()

    def fit(self, demos: Sequence[Demonstration]) -> DMPInteractionPrimitive:
        """Fit the joint Gaussian over human and robot DMP parameters; returns self."""
        self._dmp = dmp = self._make_dmp()
        demos = as_demo_list(demos)
        T, D = check_demonstrations(demos, min_count=2)
        if T < MIN_STEPS:
            raise ShapeError(
                f"DMPInteractionPrimitive: the demonstrations have {T} steps; eq 2.17 needs at least "
                f"{MIN_STEPS} (resample them, Demonstration.resampled)"
            )
        check_basis_fits(self.n_basis, T, "DMPInteractionPrimitive")
        H = np.stack([d.human for d in demos])
        R = np.stack([d.robot for d in demos])
        ph = dmp.parameters(H).reshape(len(demos), -1)
        pr = dmp.parameters(R).reshape(len(demos), -1)
        params = np.concatenate([ph, pr], axis=1)
        mean = params.mean(axis=0)
        diff = params - mean
        cov = diff.T @ diff / (len(demos) - 1)
        var = np.diag(cov)
        floor = 1e-9 * max(float(var.max()), 1e-300)
        cov = cov + self._cov_reg * np.diag(np.maximum(var, floor))
        require_finite_result(cov, "DMPInteractionPrimitive.fit: the parameter covariance")
        n_h = ph.shape[1]
        # Σ_D of the human's parameters: white position noise through the linear map y -> p
        L = dmp.parameter_map(T)  # (B + 1, T)
        noise = np.kron(np.eye(D), self._sigma2 * (L @ L.T))
        # eq 2.20-2.21 gain and posterior covariance, independent of the observation
        mu0, post_cov = condition_gaussian(mean, cov, np.arange(n_h), mean[:n_h], noise)
        gain = np.linalg.solve(cov[:n_h, :n_h] + noise, cov[n_h:, :n_h].T).T
        B1 = int(self.n_basis) + 1
        vel = np.gradient(R, 1.0 / (T - 1), axis=1, edge_order=2)
        self.robot_start_ = R[:, 0].mean(axis=0)
        self.robot_start_velocity_ = vel[:, 0].mean(axis=0)
        rmap = dmp.rollout_map(T)  # (T, B + 3)
        self._rmap_wg = rmap[:, :B1]
        self._start_traj = rmap[:, B1:] @ np.stack([self.robot_start_, self.robot_start_velocity_])  # (T, D)
        self._robot_cov = step_covariance(self._rmap_wg, post_cov)
        self._gain, self._mu0, self._n_h, self.param_noise_ = gain, mu0, n_h, noise
        self.params_, self.mean_, self.cov_ = params, mean, cov
        self.n_steps_, self.dim_ = T, D
        self.gripper_ = gripper_schedule(demos)
        self.robot_mean_ = R.mean(axis=0)
        # partial observation: the phase reference, the human roll-out and the human-to-robot regression
        self.human_mean_ = H.mean(axis=0)
        durs = [d.duration for d in demos]
        self.human_duration_ = None if any(v is None for v in durs) else float(np.mean(durs))
        self.human_start_velocity_ = np.gradient(H, 1.0 / (T - 1), axis=1, edge_order=2)[:, 0].mean(axis=0)
        self._rmap_start = rmap[:, B1:]
        self._prec_hh = np.linalg.inv(cov[:n_h, :n_h])
        self._reg_rh = cov[n_h:, :n_h] @ self._prec_hh  # E[p_R | p_H] = μ_R + Σ_RH Σ_HH⁻¹ (p_H - μ_H)
        return self

    def robot_parameters(self, human) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean (D, B + 1) and covariance of the robot's DMP parameters given ``human``."""
        y = self._check_human(human)
        ph = self._dmp.parameters(y).reshape(-1)
        mu, cov = condition_gaussian(self.mean_, self.cov_, np.arange(self._n_h), ph, self.param_noise_)
        return mu.reshape(self.dim_, -1), cov

    def _check_human(self, human) -> np.ndarray:
        if not hasattr(self, "mean_"):
            raise NotFittedError("DMPInteractionPrimitive: call fit(demos) before predict")
        return observation(human, "DMPInteractionPrimitive.predict: human", self.n_steps_, self.dim_)

    #: It predicts from the first part of a human movement (``predict(..., phase=...)``).
    supports_partial = True

    def predict(self, human, known_frames: Mapping | None = None, *, phase: float | str | None = None,
                sample_dt: float | None = None) -> Prediction:
        """Predict the robot's trajectory from the full human trajectory (T, D) in [m].

        ``known_frames`` is ignored (the method infers no frames). Returns a
        :class:`Prediction`: robot roll-out of the conditioned robot DMP
        (T, D), its exact per-step covariance (T, D, D) [m^2], ``frames = {}``,
        the training gripper schedule and ``info["robot_parameters"]``.

        With ``phase`` (a fraction in (0, 1] or ``"auto"``, estimated by open-end DTW
        against the training mean human movement, with velocities when ``sample_dt`` [s]
        is given) ``human`` is the first part (n, D) of a movement: :meth:`predict_partial`.
        """
        optional_mapping(known_frames, "known_frames", "DMPInteractionPrimitive.predict")
        if phase is not None:
            return self.predict_partial(human, phase, sample_dt)
        y = self._check_human(human)
        ph = self._dmp.parameters(y).reshape(-1)
        pr = self._mu0 + self._gain @ (ph - self.mean_[: self._n_h])  # eq 2.20
        pr = pr.reshape(self.dim_, -1)
        robot = self._rmap_wg @ pr.T + self._start_traj
        return Prediction(robot, self._robot_cov.copy(), {}, self.gripper_.copy(), {"robot_parameters": pr})


    def predict_partial(self, human, phase: float | str = "auto", sample_dt: float | None = None) -> Prediction:
        """The robot's trajectory from the first part (n, D) of a human movement (thesis §7.1).

        The prefix is resampled onto the first ``m = phase · (T - 1) + 1`` steps. The human's
        roll-out is affine in its parameters, ``y_{1..m} = M_m p_H + c`` (``M_m`` the first m rows
        of the roll-out map, ``c`` the start terms from the observed first sample and the
        training start velocity), so the observed steps condition the joint Gaussian directly
        (eq 2.20-2.21 on positions, noise σ² = ``obs_noise``), in information form:
        ``Λ = Σ_HH⁻¹ + M_mᵀ M_m / σ²``, ``p_H|y = Λ⁻¹ (Σ_HH⁻¹ μ_H + M_mᵀ (y - c) / σ²)``, and the
        robot's ``p_R|y = μ_R + Σ_RH Σ_HH⁻¹ (p_H|y - μ_H)`` with covariance
        ``Σ_RR - Σ_RH Σ_HH⁻¹ Σ_HR + Σ_RH Σ_HH⁻¹ Λ⁻¹ Σ_HH⁻¹ Σ_HR``. ``info`` carries ``phase``,
        ``phase_estimated``, ``n_observed`` and ``human`` (T, D), the whole human roll-out.
        """
        if not hasattr(self, "mean_"):
            raise NotFittedError("DMPInteractionPrimitive: call fit(demos) before predict")
        y, _, frac, estimated = partial_observation(human, phase, sample_dt, self.human_mean_, self.human_duration_,
                                                    "DMPInteractionPrimitive.predict")
        m = prefix_steps(frac, self.n_steps_)
        obs = resample(y, m)
        D, B1, n_h = self.dim_, self._rmap_wg.shape[1], self._n_h
        Mm = self._rmap_wg[:m]
        c = self._rmap_start[:m] @ np.stack([obs[0], self.human_start_velocity_])  # (m, D)
        lam = self._prec_hh + np.kron(np.eye(D), Mm.T @ Mm) / self._sigma2
        rhs = self._prec_hh @ self.mean_[:n_h] + ((obs - c).T @ Mm).reshape(-1) / self._sigma2
        lam_inv = np.linalg.inv(lam)
        p_h = lam_inv @ rhs
        p_r = self.mean_[n_h:] + self._reg_rh @ (p_h - self.mean_[:n_h])
        cov_r = self.cov_[n_h:, n_h:] - self._reg_rh @ self.cov_[:n_h, n_h:] + self._reg_rh @ lam_inv @ self._reg_rh.T
        robot = self._rmap_wg @ p_r.reshape(D, B1).T + self._start_traj
        start_h = self._rmap_start @ np.stack([obs[0], self.human_start_velocity_])
        info = {"robot_parameters": p_r.reshape(D, B1), "phase": frac, "phase_estimated": estimated,
                "n_observed": int(y.shape[0]), "human": self._rmap_wg @ p_h.reshape(D, B1).T + start_h}
        return Prediction(robot, step_covariance(self._rmap_wg, 0.5 * (cov_r + cov_r.T)), {}, self.gripper_.copy(),
                          info)


__all__ = ["DMP", "DMPInteractionPrimitive", "MIN_STEPS", "clear_rollout_cache", "derivative_matrix"]
