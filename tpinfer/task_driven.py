"""The task-driven task-parameterized model (thesis §3.2, eq 3.1-3.2).

The demonstrations (one trajectory each, in world coordinates) are observed
from several local frames. For every frame ``f`` and time step ``t`` the model
stores the local points ``x_local = A_f⁻¹ (x - b_f)`` of all demonstrations,
their mean and their regularised covariance (eq 3.1), and the weight matrix of
eq 3.2: the likelihood of every local point under its step's Gaussian,
normalised over all N·T points of the frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tpinfer._validate import as_float_array, require_finite
from tpinfer.errors import InsufficientDataError, NotFittedError, ParameterError, ShapeError, UnknownFrameError
from tpinfer.frames import Frame
from tpinfer.params import Params

#: Thesis value of λ in eq 3.1, in [m²] for positions in metres: a floor of
#: sqrt(1e-3) ≈ 3.2 cm on the standard deviation of every direction.
THESIS_REG = 1e-3


def local_points(frame_names: Sequence[str], X: np.ndarray, frames: Sequence[Mapping[str, Frame]]) -> np.ndarray:
    """The trajectories seen from every frame, ``x_local = A_f⁻¹ (x - b_f)`` (§3.2), (F, N, T, D).

    Args:
        frame_names: the F frame names.
        X: (N, T, D) world trajectories.
        frames: N mappings ``{name: Frame}`` holding every name.
    """
    N, T, D = X.shape
    local = np.empty((len(frame_names), N, T, D))
    for f, name in enumerate(frame_names):
        for n in range(N):
            if name not in frames[n]:
                raise UnknownFrameError(
                    f"demonstration {n}: missing frame {name!r} of the model (it has {sorted(frames[n])})"
                )
            fr = frames[n][name]
            if not isinstance(fr, Frame):
                raise ShapeError(f"demonstration {n}: frame {name!r} must be a tpinfer.Frame, got "
                                 f"{type(fr).__name__}")
            if fr.dim != D:
                raise ShapeError(f"demonstration {n}: frame {name!r} has D = {fr.dim}, trajectories D = {D}")
            local[f, n] = fr.apply_inverse(X[n])
    return local


class LocalMoments:
    """Per-frame, per-step mean and eigen-decomposed covariance of local points: what eq 3.1 regularises.

    Computed once, they give the regularised covariance, its inverse and the eq 3.2 log-density at any λ
    (:meth:`covariances`, :meth:`precisions`, :meth:`log_density`), so a leave-one-out search fits one fold at
    several λ without decomposing again.

    Attributes:
        means: (F, T, D) per-step means, in [m].
        evals: (F, T, D) the eigenvalues of the unbiased (N - 1) covariance, ascending, clipped at 0, the
            ``D - n_keep`` smallest set to 0 (eq 3.1 keeps the ``n_keep`` largest), in [m²]; zero for N = 1.
        evecs: (F, T, D, D) their eigenvectors (columns).
        kept: (F, T, D, D) ``V D Vᵀ`` of eq 3.1, in [m²].
    """

    def __init__(self, means: np.ndarray, evals: np.ndarray, evecs: np.ndarray, deviations: np.ndarray) -> None:
        self.means, self.evals, self.evecs = means, evals, evecs
        self.kept = (evecs * evals[..., None, :]) @ np.swapaxes(evecs, -1, -2)
        self._deviations = deviations
        self._squares: np.ndarray | None = None

    @classmethod
    def of(cls, local: np.ndarray, n_keep: int | None = None) -> LocalMoments:
        """The moments of ``local`` (F, N, T, D), keeping ``n_keep`` eigen-components (None: all); eq 3.1's
        decomposition as :func:`tpinfer.gaussians.regularize_covariance` does it."""
        N, D = local.shape[1], local.shape[3]
        means = local.mean(axis=1)  # (F, T, D)
        diff = local - means[:, None]
        raw = np.einsum("fntd,fnte->ftde", diff, diff) / max(N - 1, 1)  # N = 1: zero, eq 3.1 gives λI
        require_finite(raw, "TaskDrivenModel: the local covariances")
        evals, evecs = np.linalg.eigh(0.5 * (raw + np.swapaxes(raw, -1, -2)))  # ascending
        evals = np.clip(evals, 0.0, None)
        if n_keep is not None and n_keep < D:
            evals[..., : D - n_keep] = 0.0
        return cls(means, evals, evecs, diff)

    def covariances(self, reg: float) -> np.ndarray:
        """Eq 3.1, ``V D Vᵀ + λ I`` with λ = ``reg`` [m²]: (F, T, D, D)."""
        return self.kept + reg * np.eye(self.kept.shape[-1])

    def precisions(self, reg: float) -> np.ndarray:
        """The inverses of :meth:`covariances`, ``V (D + λ I)⁻¹ Vᵀ`` (symmetrised), (F, T, D, D) in [1/m²]."""
        P = (self.evecs / (self.evals + reg)[..., None, :]) @ np.swapaxes(self.evecs, -1, -2)
        return 0.5 * (P + np.swapaxes(P, -1, -2))

    def log_density(self, reg: float) -> np.ndarray:
        """``log N(x_{f,n,t} | μ_{f,t}, Σ_{f,t})`` of the local points the moments are of, under :meth:`covariances`
        at λ = ``reg`` (eq 3.2's log-density in the eigenbasis: ``Σ_d (v_dᵀ (x - μ))² / (e_d + λ)`` plus the
        log-determinant ``Σ_d log(e_d + λ)``), (F, N, T)."""
        if self._squares is None:  # the points' deviations in the eigenbasis, squared (computed once)
            proj = np.einsum("ftde,fntd->fnte", self.evecs, self._deviations)
            self._squares = proj * proj
        ev = self.evals + reg  # (F, T, D)
        maha = np.einsum("fntd,ftd->fnt", self._squares, 1.0 / ev)
        D = ev.shape[-1]
        return -0.5 * (maha + np.sum(np.log(ev), axis=-1)[:, None] + D * np.log(2.0 * np.pi))


def step_logpdf(local: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """``log N(x_{f,n,t} | μ_{f,t}, Σ_{f,t})`` of local points (F, N, T, D) under per-step Gaussians, (F, N, T).

    The log-density of eq 3.2 (:func:`tpinfer.gaussians.gaussian_logpdf`) with each step's Cholesky factor
    inverted once for all N demonstrations instead of a solve per point.
    """
    D = local.shape[-1]
    chol = np.linalg.cholesky(covs)  # (F, T, D, D)
    inv = np.linalg.inv(chol)
    sol = np.einsum("ftij,fntj->fnti", inv, local - means[:, None])
    logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)  # (F, T)
    return -0.5 * (np.sum(sol**2, axis=-1) + logdet[:, None] + D * np.log(2.0 * np.pi))


class TaskDrivenModel(Params):
    """Per-frame, per-step Gaussians of demonstrations seen from local frames (§3.2).

    Args:
        frame_names: the local frames of the model (e.g. ``("human", "object")``).
        reg: λ of eq 3.1 added to every covariance, in [m²] (thesis: 1e-3 with data
            in metres, i.e. a 3.2 cm standard-deviation floor). Must be > 0 so that
            every covariance is positive definite.
        n_keep: number of largest eigen-components kept by eq 3.1 (1..D), None for
            all D. The thesis keeps "the highest" without giving a number; keeping
            all of them (eq 3.1 then reads Σ + λI) is the default.
        reg_weights: λ of eq 3.1 in the covariances from which the eq 3.2 weights
            are computed, in [m²]; None (the thesis, and the default): ``reg``. The
            stored ``covs_`` / ``precisions_`` (the Gaussians fused by eq 3.5-3.6)
            always use ``reg``. Setting the two apart lets an ablation change the
            weights of the frame inference and the retrieval one at a time.

    Learned attributes (after :meth:`fit`), F frames, N demonstrations, T steps:
        frame_names_: tuple of the F frame names, in model order.
        local_: (F, N, T, D) the demonstrations in every local frame.
        means_: (F, T, D) per-step mean of the local points, in [m].
        covs_: (F, T, D, D) per-step covariance (unbiased, N-1), regularised by eq 3.1 with ``reg``, [m²];
            with one demonstration (N = 1, a leave-one-out fold of two) the raw covariance is zero and
            ``covs_`` is ``λ I``.
        reg_weights_: the λ [m²] of the covariances behind ``weights_`` (``reg`` unless ``reg_weights``).
        precisions_: (F, T, D, D) inverses of ``covs_``.
        log_weights_: (F, N, T) log of the eq 3.2 weights.
        weights_: (F, N, T) eq 3.2 weights; each frame's N·T weights sum to 1.
        step_weights_: (F, T) ``weights_`` summed over the demonstrations.
        weighted_means_: (F, T, D) per-step local means weighted by ``weights_``
            (the points matched by the task-parameter inference, see
            :class:`tpinfer.TPInference`).
    """

    def __init__(self, frame_names: Sequence[str], *, reg: float = THESIS_REG, n_keep: int | None = None,
                 reg_weights: float | None = None) -> None:
        self.frame_names = frame_names
        self.reg = reg
        self.n_keep = n_keep
        self.reg_weights = reg_weights
        self._parameters_changed()

    def _parameters_changed(self) -> None:
        """``frame_names`` checked and stored as a tuple (at construction and in ``set_params``)."""
        names = self.frame_names
        if isinstance(names, str) or not isinstance(names, Sequence | set | frozenset):
            raise ParameterError(f"TaskDrivenModel: frame_names must be a sequence of frame names, got {names!r}")
        self.frame_names = tuple(names)

    def _check_params(self, dim: int) -> None:
        if not self.frame_names or len(set(self.frame_names)) != len(self.frame_names) \
                or not all(isinstance(n, str) for n in self.frame_names):
            raise ParameterError(
                f"TaskDrivenModel: frame_names must be non-empty, distinct strings, got {self.frame_names}"
            )
        for name in ("reg", "reg_weights"):
            val = getattr(self, name)
            if name == "reg_weights" and val is None:
                continue
            if isinstance(val, bool) or not (isinstance(val, int | float | np.floating) and np.isfinite(val)
                                             and val > 0):
                raise ParameterError(
                    f"TaskDrivenModel: {name} (λ of eq 3.1) must be a finite number > 0 in [m²], got {val!r}"
                )
        if self.n_keep is not None and not (isinstance(self.n_keep, int | np.integer) and 1 <= self.n_keep <= dim):
            raise ParameterError(f"TaskDrivenModel: n_keep must be in 1..{dim} or None, got {self.n_keep!r}")

    def fit(self, trajectories, frames: Sequence[dict[str, Frame]]) -> TaskDrivenModel:
        """Learn the model from N trajectories and their frames.

        Args:
            trajectories: (N, T, D) world trajectories, in [m].
            frames: N mappings ``{name: Frame}``, each holding every model frame.
        Returns:
            self.
        """
        X = as_float_array(trajectories, "TaskDrivenModel.fit: trajectories", "an (N, T, D) array")
        if X.ndim != 3 or X.shape[2] not in (2, 3):
            raise ShapeError(
                f"TaskDrivenModel.fit: trajectories must be (N, T, D) with D = 2 or 3, got shape {X.shape}"
            )
        require_finite(X, "TaskDrivenModel.fit: trajectories")
        N, T, D = X.shape
        self._check_params(D)
        if N < 1:
            raise InsufficientDataError("TaskDrivenModel.fit: need at least 1 demonstration, got 0")
        if not isinstance(frames, Sequence) or len(frames) != N \
                or not all(isinstance(f, Mapping) for f in frames):
            raise ShapeError(
                f"TaskDrivenModel.fit: frames must be a sequence of {N} mappings {{name: Frame}}, one per trajectory"
            )
        return self.fit_local(local_points(self.frame_names, X, frames))

    def fit_local(self, local: np.ndarray, moments: LocalMoments | None = None, *, weights: bool = True
                  ) -> TaskDrivenModel:
        """Learn the model from the demonstrations already seen from every frame (what :meth:`fit` does next).

        The precisions and the eq 3.2 log-density come from the eigen-decomposition of eq 3.1
        (:class:`LocalMoments`): the inverse of ``V (D + λ I) Vᵀ`` is ``V (D + λ I)⁻¹ Vᵀ`` (the numbers of
        ``numpy.linalg.inv`` and of a Cholesky factor (:func:`step_logpdf`) to rounding).

        Args:
            local: (F, N, T, D) the N demonstrations in each of the model's F frames (:func:`local_points`).
            moments: their :class:`LocalMoments`, when the caller has them (a leave-one-out search that fits
                one fold at several λ); computed here otherwise.
            weights: compute the eq 3.2 weights (``log_weights_``, ``weights_``, ``step_weights_``,
                ``weighted_means_``); False: the per-step Gaussians alone (a model that is only retrieved
                from, a leave-one-out fold's robot model), those attributes then absent.
        Returns:
            self.
        """
        F, N, T, D = local.shape
        self._check_params(D)
        if F != len(self.frame_names):
            raise ShapeError(f"TaskDrivenModel.fit_local: {F} frames of local points, the model has "
                             f"{len(self.frame_names)}")
        m = LocalMoments.of(local, self.n_keep) if moments is None else moments
        reg_w = float(self.reg) if self.reg_weights is None else float(self.reg_weights)
        for name in ("log_weights_", "weights_", "step_weights_", "weighted_means_"):
            self.__dict__.pop(name, None)
        if weights:
            # eq 3.2 in log space: log N(x_{n,t} | μ_t, Σ_t), normalised over the N·T points.
            flat = m.log_density(reg_w).reshape(F, -1)  # (F, N·T)
            lmax = flat.max(axis=1, keepdims=True)
            lse = lmax + np.log(np.exp(flat - lmax).sum(axis=1, keepdims=True))
            log_w = (flat - lse).reshape(F, N, T)
            w = np.exp(log_w)
            step_w = w.sum(axis=1)  # (F, T)
            self.log_weights_ = log_w
            self.weights_ = w
            self.step_weights_ = step_w
            self.weighted_means_ = np.einsum("fnt,fntd->ftd", w, local) / np.maximum(step_w, np.finfo(float).tiny
                                                                                     )[..., None]
        self.frame_names_ = self.frame_names
        self.n_demos_ = N
        self.steps_ = T
        self.dim_ = D
        self.local_ = local
        self.means_ = m.means
        self.covs_ = m.covariances(float(self.reg))
        self.precisions_ = m.precisions(float(self.reg))
        self.reg_weights_ = reg_w
        return self

    def _require_fitted(self) -> None:
        if not hasattr(self, "means_"):
            raise NotFittedError("TaskDrivenModel: call fit(...) before using the model")

    def require_frames(self, frames, who: str) -> None:
        """:class:`UnknownFrameError` unless ``frames`` maps every model frame name to a :class:`Frame`."""
        self._require_fitted()
        if not isinstance(frames, Mapping):
            raise ShapeError(f"{who}: frames must be a mapping {{name: Frame}}, got {type(frames).__name__}")
        missing = [n for n in self.frame_names_ if n not in frames]
        if missing:
            raise UnknownFrameError(f"{who}: no frame {missing[0]!r} given; the model needs {list(self.frame_names_)}")
        for n in self.frame_names_:
            if not isinstance(frames[n], Frame) or frames[n].dim != self.dim_:
                raise ShapeError(f"{who}: frames[{n!r}] must be a D = {self.dim_} tpinfer.Frame, got {frames[n]!r}")

    def index(self, name: str) -> int:
        """Position of frame ``name`` in the model, or :class:`UnknownFrameError`."""
        self._require_fitted()
        try:
            return self.frame_names_.index(name)
        except ValueError:
            raise UnknownFrameError(f"TaskDrivenModel: no frame {name!r}; the model has {list(self.frame_names_)}")\
                from None

    def world_gaussians(self, frames: dict[str, Frame]) -> tuple[np.ndarray, np.ndarray]:
        """Every frame's per-step Gaussians mapped to world, eq 3.3 and 3.4.

        ``μ̂ = A μ + b`` and ``Σ̂ = A Σ Aᵀ`` (the thesis' eq 3.4 misprints this).

        Returns:
            means (F, T, D) in [m] and covariances (F, T, D, D) in [m²].
        """
        self.require_frames(frames, "TaskDrivenModel.world_gaussians")
        mus, covs = [], []
        for f, name in enumerate(self.frame_names_):
            fr = frames[name]
            mus.append(fr.apply(self.means_[f]))
            covs.append(fr.A @ self.covs_[f] @ fr.A.T)
        return np.stack(mus), np.stack(covs)


__all__ = ["THESIS_REG", "LocalMoments", "TaskDrivenModel", "local_points", "step_logpdf"]
