"""A fair interaction ProMP: the movements in a known frame, and the other known frames as conditioned context.

:class:`tpinfer.InteractionProMP` (Maeda 2014) models the human's and the robot's
movements in world coordinates. On a table layout it never saw it sends the
robot where the robot stood in training, not where it stands now. A real robot
plans in its own base frame and knows, at prediction time, a few frames of the
scene (where the human sits, where its own cup stands). This model uses both:

**Frame.** Every movement is expressed in the known frame ``frame`` (default
``"robot"``, the robot's seat): ``x_local = A⁻¹ (x - b)``
(:meth:`tpinfer.Frame.apply_inverse`) with that demonstration's frame in
``fit``, the test's in ``predict``; the prediction is mapped back to world with
the test's frame (``A x + b``, covariances ``A Σ Aᵀ``).

**Context variables.** Each frame named in ``context_frames`` (known at
prediction time) contributes its pose expressed in ``frame``:

* its origin, ``A_f⁻¹ (b_c - b_f)``: D numbers [m];
* with ``context_yaw=True``, its planar yaw relative to ``frame`` as
  ``(cos ψ, sin ψ)``: the direction of the first column of ``A_f⁻¹ A_c`` in the
  x-y plane of ``frame`` (normalised; in 2-D the angle of the relative matrix,
  in 3-D the heading about z). Cosine and sine rather than the angle: a human
  seated across the table faces the robot, a relative yaw of about ±180°,
  exactly where an angle wraps; (cos, sin) is continuous there, and a rotation
  of a fixed offset (a point a seat's hand reaches for) is linear in it.

In the order of ``context_frames``, origin then (cos, sin): ``context_names_``
labels them (``"human.x"``, ..., ``"human.cos"``, ``"human.sin"``).

**Model.** Each demonstration gives the basis weights of its human and robot
movements (in ``frame``; the ridge least squares of :class:`InteractionProMP`,
which this model fits on the frame-local movements and keeps as ``promp_``)
and its context ``c``: one vector ``z = [w_h; w_r; c]`` (2·D·B + C numbers). The
model is one joint Gaussian ``N(μ, Σ)`` over ``z``: the sample mean and
covariance (divided by N), plus ``cov_reg`` [m²] on the weights' diagonal,
``context_reg`` [m²] on the origins' and ``yaw_reg`` [dimensionless] on the
(cos, sin) variances. These diagonal terms are the prior variance of the
directions the demonstrations do not span and a ridge on the regressions that
conditioning implies (a context variable no training layout varied, such as the
table's height, is then ignored rather than divided by zero).

**Conditioning** (thesis eq 4.2 form, the Gaussian conditional). Given the
known context ``c*`` exactly and the observed human positions ``D = H w_h + ε``,
``ε ~ N(0, σ² I)`` (``σ² = obs_noise`` [m²], expressed in ``frame``):

1. ``w | c*`` is the Gaussian conditional of the joint,
   ``μ_w + Σ_wc Σ_cc⁻¹ (c* - μ_c)``, ``Σ_ww - Σ_wc Σ_cc⁻¹ Σ_cw`` (eq 4.2 with
   ``H = [0 I]`` selecting the context and ``Σ_D = 0``). In the information form
   its precision is the weight block ``P_ww`` of the joint precision ``P = Σ⁻¹``
   and its information vector ``P_ww μ_w - P_wc (c* - μ_c)``.
2. ``w | c*, D`` is eq 4.2 for the human observation in the small (information)
   form of :func:`tpinfer.promp.explicit_posterior` /
   :func:`tpinfer.promp.factored_posterior`: ``Λ = P_ww + Hᵀ H / σ²``,
   ``μ^new = Λ⁻¹ (P_ww μ_w - P_wc (c* - μ_c) + Hᵀ D / σ²)``, ``Σ^new = Λ⁻¹``.

Together this is the Gaussian conditional of ``[w_h; w_r]`` on ``(D, c*)``
under the joint of ``(w, c, D)`` (tests/test_promp_context.py checks it against
the brute-force formula). ``Λ`` does not depend on ``c*``, so a full
observation's posterior is built once in ``fit``.

**Partial observation** (§4.2.2, as :class:`InteractionProMP`): with ``phase``
(a fraction in (0, 1] or ``"auto"``) the n observed samples are placed at phases
``linspace(0, phase, n)``; ``"auto"`` estimates the fraction by open-end DTW
(:func:`tpinfer.phase.partial_observation`) against the human mean *given the
context*, ``Φ μ_{h|c*}`` (where this layout's human is expected to move), with
velocities when ``sample_dt`` and the training durations are known.

The gripper schedule is the training mean (thresholded at 0.5), as
:class:`InteractionProMP`'s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from tpinfer._validate import (
    as_trajectory,
    check_basis_fits,
    optional_mapping,
    positive_number,
    require_finite_result,
)
from tpinfer.basis import check_basis_params, gaussian_basis
from tpinfer.demonstration import Demonstration, Prediction, as_demo_list, check_demonstrations
from tpinfer.errors import (
    DegenerateInputError,
    NonFiniteError,
    NotFittedError,
    ParameterError,
    ShapeError,
    UnknownFrameError,
)
from tpinfer.frames import Frame
from tpinfer.params import Params
from tpinfer.phase import partial_observation
from tpinfer.promp import InteractionProMP, chol_inv_logdet, explicit_posterior, factored_posterior

_WHO = "ContextInteractionProMP"


def context_vector(frame: Frame, others: Sequence[Frame], yaw: bool = True) -> np.ndarray:
    """The context variables of ``others`` expressed in ``frame`` (module docstring), (C,).

    Per frame in ``others``: its origin ``A_f⁻¹ (b_c - b_f)`` (D numbers, [m]) and, with ``yaw``,
    ``(cos ψ, sin ψ)`` of its planar yaw ψ relative to ``frame`` (the direction of the first
    column of ``A_f⁻¹ A_c`` in the x-y plane).

    Raises:
        DegenerateInputError: a frame's x axis is (nearly) normal to ``frame``'s x-y plane, so it has no yaw.
    """
    inv = np.linalg.inv(frame.A)
    out: list[np.ndarray] = []
    for k, other in enumerate(others):
        out.append(inv @ (other.b - frame.b))
        if yaw:
            col = (inv @ other.A)[:2, 0]
            norm = float(np.hypot(col[0], col[1]))
            if norm < 1e-9 * max(1.0, float(np.abs(other.A).max())):
                raise DegenerateInputError(
                    f"context_vector: context frame {k}'s x axis is normal to the reference frame's x-y plane, "
                    "so its yaw is undefined; pass context_yaw=False or frames turned about z")
            out.append(col / norm)
    return np.concatenate(out) if out else np.zeros(0)


class ContextInteractionProMP(Params):
    """Interaction ProMP in a known frame, conditioned on the other known frames (module docstring).

    Args:
        frame: name of the known frame both movements are expressed in (default ``"robot"``, the
            robot's base); ``predict``'s ``known_frames`` must hold it.
        context_frames: names of the other frames known at prediction time whose pose in ``frame``
            is conditioned on (a tuple of names; ``()``: none, the ProMP in ``frame`` alone).
        context_yaw: include each context frame's yaw relative to ``frame`` as (cos, sin); False:
            the origins only.
        n_basis: basis functions per dimension B (10-20 for 200-step movements).
        width: basis width (standard deviation in phase units); None for
            :func:`tpinfer.basis.default_width`.
        ridge: ridge ρ of the per-demonstration least squares (dimensionless, > 0).
        obs_noise: observation noise variance σ² of the human positions [m²] (> 0).
        cov_reg: variance added to the weights' diagonal of the joint covariance [m²] (> 0).
        context_reg: variance added to the context origins' diagonal [m²] (> 0). The default, 1e-6
            (1 mm), is the precision a known frame is given to: it keeps ``Σ_cc`` invertible and
            shrinks the regression on a context variable only where the training layouts vary it by
            less than a few millimetres (set a priori, not tuned on any episode).
        yaw_reg: variance added to the (cos, sin) diagonal [dimensionless] (> 0; the default 1e-4 is
            0.01, about 0.6°, by the same reasoning).

    Fitted attributes: ``promp_`` (the :class:`InteractionProMP` fitted on the movements in
    ``frame``: its ``weights_`` are the weight part of ``z``), ``context_`` (N, C) the training
    context, ``context_names_`` (C,) their labels, ``mean_`` (2·D·B + C,) and ``cov_``
    (2·D·B + C, 2·D·B + C) the joint Gaussian (regularised), ``gripper_`` (T,) the training
    gripper schedule, ``human_duration_`` (mean training human duration [s], or None),
    ``n_steps_``, ``dim_``.

    Partial observation: ``supports_partial = True``; ``predict(prefix, known_frames,
    phase="auto", sample_dt=dt)`` (the convention of ``scenarios.methods.BoundMethod``).
    """

    #: It predicts from the first part of a human movement (``predict(..., phase=...)``).
    supports_partial = True

    def __init__(
        self,
        frame: str = "robot",
        context_frames: Sequence[str] = (),
        context_yaw: bool = True,
        n_basis: int = 15,
        width: float | None = None,
        ridge: float = 1e-6,
        obs_noise: float = 1e-5,
        cov_reg: float = 1e-4,
        context_reg: float = 1e-6,
        yaw_reg: float = 1e-4,
    ) -> None:
        self.frame = frame
        self.context_frames = context_frames
        self.context_yaw = context_yaw
        self.n_basis = n_basis
        self.width = width
        self.ridge = ridge
        self.obs_noise = obs_noise
        self.cov_reg = cov_reg
        self.context_reg = context_reg
        self.yaw_reg = yaw_reg
        self._check_params()

    # ------------------------------------------------------------------ setup
    def _check_params(self) -> None:
        if not isinstance(self.frame, str) or not self.frame:
            raise ParameterError(f"{_WHO}: frame must be a frame name (a non-empty string such as 'robot'), "
                                 f"got {self.frame!r}")
        ctx = self.context_frames
        if isinstance(ctx, str) or not isinstance(ctx, Sequence):
            raise ParameterError(f"{_WHO}: context_frames must be a tuple of frame names, e.g. ('human',), "
                                 f"got {ctx!r}")
        bad = [c for c in ctx if not isinstance(c, str) or not c]
        if bad:
            raise ParameterError(f"{_WHO}: context_frames must hold frame names (non-empty strings), got {bad!r}")
        if len(set(ctx)) != len(ctx):
            raise ParameterError(f"{_WHO}: context_frames names a frame twice ({list(ctx)}); name each once")
        if self.frame in ctx:
            raise ParameterError(f"{_WHO}: context_frames holds frame {self.frame!r}, the frame the movements are "
                                 "expressed in (its pose in itself is no context); drop it from context_frames")
        if not isinstance(self.context_yaw, bool | np.bool_):
            raise ParameterError(f"{_WHO}: context_yaw must be True or False, got {self.context_yaw!r}")
        self._width = check_basis_params(self.n_basis, self.width, _WHO)
        positive_number(self.ridge, "ridge", _WHO)
        sigma2 = positive_number(self.obs_noise, "obs_noise (σ², variance in m^2)", _WHO)
        if not np.isfinite(1.0 / sigma2):
            raise NonFiniteError(f"{_WHO}: obs_noise = {sigma2:g} is so small that 1 / obs_noise overflowed to inf; "
                                 "increase obs_noise (a variance in m^2, e.g. 1e-5)")
        self._sigma2 = sigma2
        for name in ("cov_reg", "context_reg", "yaw_reg"):
            positive_number(getattr(self, name), name, _WHO)

    def _parameters_changed(self) -> None:
        """``set_params`` checks the new values as the constructor does."""
        self._check_params()

    def basis(self, phase: np.ndarray) -> np.ndarray:
        """The model's basis matrix Φ (len(phase), B) at the given phases in [0, 1]."""
        return gaussian_basis(phase, int(self.n_basis), self._width)

    def _context_labels(self, dim: int) -> tuple[str, ...]:
        axes = "xyz"[:dim]
        yaw = ("cos", "sin") if self.context_yaw else ()
        return tuple(f"{name}.{a}" for name in self.context_frames for a in (*axes, *yaw))

    def _context_reg(self, dim: int) -> np.ndarray:
        per = [float(self.context_reg)] * dim + ([float(self.yaw_reg)] * 2 if self.context_yaw else [])
        return np.tile(per, len(self.context_frames))

    # -------------------------------------------------------------------- fit
    def fit(self, demos: Sequence[Demonstration]) -> ContextInteractionProMP:
        """Fit the joint Gaussian over the weights (in ``frame``) and the context; returns self.

        Raises:
            InsufficientDataError: fewer than 2 demonstrations.
            UnknownFrameError: a demonstration lacks ``frame`` or a frame of ``context_frames``.
            ShapeError: demonstrations of different T or D; ParameterError: n_basis > T.
        """
        self._check_params()
        demos = as_demo_list(demos)
        names = (self.frame, *self.context_frames)
        T, D = check_demonstrations(demos, min_count=2, frames=names)
        check_basis_fits(int(self.n_basis), T, _WHO, " (10-20 for 200 steps)")
        local, context = [], []
        for d in demos:
            ref = d.frames[self.frame]
            local.append(Demonstration(ref.apply_inverse(d.human), ref.apply_inverse(d.robot),
                                       {self.frame: Frame.identity(D)}, d.gripper, d.duration))
            context.append(context_vector(ref, [d.frames[c] for c in self.context_frames], bool(self.context_yaw)))
        promp = InteractionProMP(n_basis=self.n_basis, width=self.width, ridge=self.ridge, obs_noise=self.obs_noise,
                                 n_components=1, cov_reg=self.cov_reg).fit(local)
        ctx = np.array(context, dtype=np.float64).reshape(len(demos), -1)
        Z = np.concatenate([promp.weights_, ctx], axis=1)
        n, C = promp.weights_.shape[1], ctx.shape[1]
        mean = Z.mean(axis=0)
        diff = Z - mean
        cov = diff.T @ diff / len(demos)
        cov[np.diag_indices(n + C)] += np.concatenate([np.full(n, float(self.cov_reg)), self._context_reg(D)])
        require_finite_result(cov, f"{_WHO}.fit: the joint covariance")
        prec, _ = chol_inv_logdet(cov, f"{_WHO}: the joint covariance of weights and context")

        self.promp_, self.context_, self.context_names_ = promp, ctx, self._context_labels(D)
        self.mean_, self.cov_ = mean, cov
        self.n_steps_, self.dim_ = T, D
        self.gripper_, self.human_duration_ = promp.gripper_, promp.human_duration_
        self._p_ww = np.ascontiguousarray(prec[:n, :n])  # precision of w | c (Schur complement)
        self._p_wc = np.ascontiguousarray(prec[:n, n:])
        self._info0 = self._p_ww @ mean[:n]  # P_ww μ_w: the information vector at c* = μ_c
        self._phi = self.basis(np.linspace(0.0, 1.0, T))
        self._full = explicit_posterior(self._p_ww, self._info0, self._phi, self._phi.T @ self._phi, self._sigma2, D,
                                        f"{_WHO}: the posterior precision")
        self._ctx_gain = -(self._full.cov @ self._p_wc)  # (n, C): ∂μ^new / ∂c*
        if C:  # Σ_wc Σ_cc⁻¹: the regression of the weights on the context (the human reference for DTW)
            self._regress = cho_solve(cho_factor(cov[n:, n:], lower=True), cov[n:, :n]).T
        else:
            self._regress = np.zeros((n, 0))
        return self

    # ---------------------------------------------------------------- predict
    def _known(self, known_frames, who: str) -> tuple[Frame, np.ndarray]:
        """The test's ``frame`` and its context deviation ``c* - μ_c`` from ``known_frames``."""
        optional_mapping(known_frames, "known_frames", f"{_WHO}.{who}")
        known = dict(known_frames or {})
        needed = (self.frame, *self.context_frames)
        missing = [n for n in needed if n not in known]
        if missing:
            raise UnknownFrameError(
                f"{_WHO}.{who}: known_frames lacks {', '.join(map(repr, missing))} (it has {sorted(known)}); "
                f"pass known_frames={{name: Frame}} with {', '.join(map(repr, needed))} (frame and context_frames)")
        for name in needed:
            fr = known[name]
            if not isinstance(fr, Frame):
                raise ShapeError(f"{_WHO}.{who}: known_frames[{name!r}] must be a tpinfer.Frame, "
                                 f"got {type(fr).__name__}")
            if fr.dim != self.dim_:
                raise ShapeError(f"{_WHO}.{who}: known_frames[{name!r}] is a D = {fr.dim} frame but the model was "
                                 f"fitted on D = {self.dim_}; pass the test's D = {self.dim_} frames")
        ref = known[self.frame]
        c = context_vector(ref, [known[n] for n in self.context_frames], bool(self.context_yaw))
        return ref, c - self.mean_[2 * self.dim_ * int(self.n_basis):]

    def context(self, known_frames: Mapping[str, Frame]) -> np.ndarray:
        """The context variables ``c*`` (C,) of ``known_frames`` (labels: ``context_names_``)."""
        if not hasattr(self, "mean_"):
            raise NotFittedError(f"{_WHO}: call fit(demos) before context")
        _, delta = self._known(known_frames, "context")
        return delta + self.mean_[2 * self.dim_ * int(self.n_basis):]

    def _weights_given_context(self, delta_c: np.ndarray) -> np.ndarray:
        """``μ_{w|c*}`` (2·D·B,), the weight mean given the context alone."""
        n = 2 * self.dim_ * int(self.n_basis)
        return self.mean_[:n] + self._regress @ delta_c

    def predict(self, human, known_frames: Mapping[str, Frame] | None = None, *,
                phase: float | str | None = None, sample_dt: float | None = None) -> Prediction:
        """Predict the robot's trajectory from the human's and the known frames (module docstring).

        Args:
            human: (T, D) the human trajectory in world coordinates on the model's T steps, or with
                ``phase`` given its first part (n, D), n >= 2 samples, in [m].
            known_frames: ``{name: Frame}`` of the test, holding ``frame`` and every name of
                ``context_frames`` (more are ignored).
            phase: None for a full observation; a fraction in (0, 1] of the movement ``human``
                covers; ``"auto"`` to estimate it by DTW against the human mean given the context.
            sample_dt: the period of ``human``'s samples [s] (a partial observation sampled uniformly
                in time): ``"auto"`` then compares velocities too.
        Returns:
            :class:`Prediction`: the whole robot mean (T, D) and its per-step covariance (T, D, D)
            in world coordinates, ``frames = {}``, the training gripper schedule and ``info``:
            ``phase``, ``n_observed``, ``context`` (C,) the conditioned context variables and
            ``human`` (T, D) the whole human movement expected (posterior mean, world).
        Raises:
            NotFittedError, UnknownFrameError (a frame of ``frame`` / ``context_frames`` not in
            ``known_frames``), ShapeError (a wrong D or T, a known frame that is not a D-dim Frame),
            NonFiniteError, ParameterError (a bad ``phase`` or ``sample_dt``).
        """
        if not hasattr(self, "mean_"):
            raise NotFittedError(f"{_WHO}: call fit(demos) before predict")
        T, D, B = self.n_steps_, self.dim_, int(self.n_basis)
        nh = D * B
        ref, delta_c = self._known(known_frames, "predict")
        y = ref.apply_inverse(as_trajectory(human, f"{_WHO}.predict: human", dims=(D,)))
        if phase is None:
            if y.shape[0] != T:
                raise ShapeError(f"{_WHO}.predict: human has {y.shape[0]} steps but the model has {T}; resample it "
                                 "(tpinfer.resample) or pass phase='auto' (or a fraction) for a partial movement")
            frac = 1.0
            u = (self._phi.T @ y).T.reshape(-1) / self._sigma2  # Hᵀ D / σ², human block (D·B,)
            require_finite_result(u, f"{_WHO}.predict: Hᵀ D / obs_noise")
            w = self._full.mean(u) + self._ctx_gain @ delta_c
            robot_cov = self._full.robot_cov
        else:
            prior_h = self._weights_given_context(delta_c)[:nh].reshape(D, B).T
            y, _, frac, _ = partial_observation(y, phase, sample_dt, self._phi @ prior_h, self.human_duration_,
                                                f"{_WHO}.predict")
            phi_o = self.basis(np.linspace(0.0, frac, y.shape[0]))
            u = (phi_o.T @ y).T.reshape(-1) / self._sigma2
            require_finite_result(u, f"{_WHO}.predict: Hᵀ D / obs_noise")
            post = factored_posterior(self._p_ww, self._info0 - self._p_wc @ delta_c, self._phi, phi_o.T @ phi_o,
                                      self._sigma2, D, f"{_WHO}: the posterior precision")
            w = post.mean(u)
            robot_cov = post.robot_cov
        robot = ref.apply(self._phi @ w[nh:].reshape(D, B).T)
        require_finite_result(robot, f"{_WHO}.predict: the robot mean")
        info = {"phase": frac, "n_observed": y.shape[0], "context": delta_c + self.mean_[2 * nh:],
                "human": ref.apply(self._phi @ w[:nh].reshape(D, B).T)}
        return Prediction(robot, ref.apply_cov(robot_cov), {}, self.gripper_.copy(), info)


__all__ = ["ContextInteractionProMP", "context_vector"]
