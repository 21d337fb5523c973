"""TP-GMM + GMR (Calinon 2016, "A tutorial on task-parameterized movement learning and retrieval").

The thesis' future work (§6.5, §7.1) asks for a GMM-GMR model in place of the
task-driven model (§3.2): K Gaussians per frame instead of T, placed by EM.

**Model.** Every step t of demonstration n is seen in views j: the human
position in each human frame and the robot position in each robot frame, as the
local vector ``z⁽ʲ⁾ = [s, A_j⁻¹(x - b_j)]`` (``s`` the phase in [0, 1], ``x`` the
human's or the robot's position). K components share priors ``π_k`` and hold
one Gaussian ``N(μ_k⁽ʲ⁾, Σ_k⁽ʲ⁾)`` per view; a point's likelihood under component k
is the product over the views (Calinon 2016 eq 11, a frame per view). EM (eq
11-13) learns them from all demonstrations' local data, initialised by equal
phase bins. The human and the robot in a shared frame (``"object"``) are two
views, not one joint Gaussian: retrieval conditions on the phase only, and a
joint (1 + 2D)-dimensional covariance estimated from 8 demonstrations
overfits (its held-out log-likelihood falls steeply with K).

**Regularisation.** ``reg`` is relative: the floor of the phase and of the
position of a view is ``reg`` times its (mean coordinate) variance over the
training data, so the model behaves the same in metres and in pixels.
It enters as a penalty ``-½ tr(Ψ Σ⁻¹)`` (an inverse-Wishart prior with
ν = -(d+1)), whose M-step is ``Σ_k = S_k + Ψ/N_k``: with ``Ψ = floor · M/K``
(M points) a component of average weight gets exactly the floor, and EM never
lowers the penalised log-likelihood it maximises.

**K.** ``n_components=None`` searches K up the grid :data:`K_GRID` (2 .. 32,
at most T/4) and stops at the first K whose leave-one-demonstration-out
log-likelihood does not rise; the best K's fit is kept. Why not BIC: the
samples of one trajectory are strongly correlated, so BIC's ``p log(N·T)``
penalty (N·T independent samples) is far too weak and keeps adding
components; the unit that generalises is the demonstration. Why beyond 8:
the tasks' robot movements have 6-8 dwells and moves, and with K = 8 the GMR
misses the cuppile placement by about 1.4 cm (K >= 12: under 1 mm, with the
true frames, on a development seed); the held-out score peaks at K = 16-22.
The held-out fit is approximated by one M-step from the full fit with the
held-out demonstration's sufficient statistics removed
(:func:`approx_heldout_score`; the exact refit, :func:`heldout_score`, costs
one EM per fold and ranks K alike, about one grid step lower at the peak).

**Retrieval.** GMR on the phase (eq 14-17) gives, in every view, a Gaussian
per step of the human's or the robot's local position; these do not depend on
the frames and are computed in ``fit``. ``predict`` infers the unknown human
frames by weighted Procrustes of the human GMR means onto the observed human
movement (thesis §3.3), maps the robot GMR Gaussians by the frames
(``A μ + b``, ``A Σ Aᵀ``) and fuses them per step by the product of Gaussians
(thesis eq 3.5-3.6).

Units: positions in the data's units ([m] in the simulator), covariances in
their square, the phase and log-likelihoods (nats) without units.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tpinfer._validate import fraction, integer, observation, optional_mapping, positive_number
from tpinfer.demonstration import (
    Demonstration,
    Prediction,
    as_demo_list,
    check_demonstrations,
    gripper_schedule,
    resample,
)
from tpinfer.errors import (
    DegenerateInputError,
    NonFiniteError,
    NotARotationError,
    NotFittedError,
    ParameterError,
    ShapeError,
    UnknownFrameError,
)
from tpinfer.frames import Frame
from tpinfer.params import Params
from tpinfer.phase import partial_observation, prefix_steps
from tpinfer.procrustes import planar_axis_index, procrustes_normalized
from tpinfer.promp import as_generator
from tpinfer.retrieval import retrieve_arrays
from tpinfer.tp_partial import Prior, infer_partial_frames, mean_frame

#: Candidate numbers of components when ``n_components`` is None (searched upwards; at most T/4).
K_GRID = (2, 3, 4, 6, 8, 11, 16, 22, 32)
#: A component whose summed responsibility is below this many points is re-seeded.
DEAD_COMPONENT = 1.0
_LOG_2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class GMMState:
    """Parameters of a TP-GMM of V views, d = 1 + D: ``priors`` (K,), ``means`` (V, K, d), ``covs`` (V, K, d, d)."""

    priors: np.ndarray
    means: np.ndarray
    covs: np.ndarray


@dataclass(frozen=True)
class EMResult:
    """One EM run: the final ``state``, the penalised log-likelihood per iteration (nats), convergence."""

    state: GMMState
    history: np.ndarray
    converged: bool


@dataclass(frozen=True)
class ViewData:
    """M points seen in V views: ``z`` (V, M, d), the phase in column 0, and ``features`` (M, V (d + d²)).

    ``features`` holds per view ``[z, z ⊗ z]`` side by side, formed once, so that
    the E-step's Mahalanobis terms over all views and components are one matrix
    product, and so are the M-step's first and second moments.
    """

    z: np.ndarray
    features: np.ndarray

    @classmethod
    def of(cls, z: np.ndarray) -> ViewData:
        """From (V, M, d) points."""
        V, M, d = z.shape
        zz = (z[..., :, None] * z[..., None, :]).reshape(V, M, d * d)
        feats = np.concatenate([z, zz], axis=2).transpose(1, 0, 2).reshape(M, V * (d + d * d))
        return cls(z, np.ascontiguousarray(feats))

    def take(self, idx: np.ndarray) -> ViewData:
        """The points ``idx`` (indices or a mask over M)."""
        return ViewData(self.z[:, idx], self.features[idx])


# ----------------------------------------------------------------- EM core
def phase_bins(phase: np.ndarray, K: int) -> np.ndarray:
    """(M, K) hard responsibilities of K equal phase bins over [min, max] (the deterministic initialisation)."""
    lo, hi = float(phase.min()), float(phase.max())
    idx = np.floor((phase - lo) / max(hi - lo, np.finfo(float).tiny) * K).astype(np.intp)
    gamma = np.zeros((phase.size, K))
    gamma[np.arange(phase.size), np.clip(idx, 0, K - 1)] = 1.0
    return gamma


def precisions(covs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Precisions (..., d, d) and log-determinants (...,) of positive definite covariances, or a typed error."""
    sign, logdet = np.linalg.slogdet(covs)
    if not np.all(sign > 0) or not np.all(np.isfinite(logdet)):
        raise DegenerateInputError(
            "TPGMM: a component covariance is not positive definite; increase reg or rescale the data"
        )
    prec = np.linalg.inv(covs)
    return 0.5 * (prec + np.swapaxes(prec, -1, -2)), logdet


def log_joint(data: ViewData, state: GMMState) -> np.ndarray:
    """(M, K) ``log π_k + Σ_j log N(z⁽ʲ⁾ | μ_k⁽ʲ⁾, Σ_k⁽ʲ⁾)``: the product over views (Calinon 2016 eq 11).

    ``(z - μ)ᵀ Λ (z - μ) = vec(Λ)·(z ⊗ z) - 2 (Λ μ)·z + μᵀ Λ μ``, vectorised over views, points and components.
    """
    V, K, d = state.means.shape
    prec, logdet = precisions(state.covs)  # (V, K, d, d), (V, K)
    h = np.einsum("vkij,vkj->vki", prec, state.means)
    c = np.einsum("vki,vki->k", h, state.means)
    weights = np.concatenate([-2.0 * h, prec.reshape(V, K, d * d)], axis=2)  # (V, K, d + d²)
    maha = data.features @ weights.transpose(0, 2, 1).reshape(-1, K)  # (M, K), summed over views
    return (np.log(state.priors) - 0.5 * (c + logdet.sum(axis=0) + V * d * _LOG_2PI))[None] - 0.5 * maha


def e_step(logj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Responsibilities ``γ`` (M, K) and per-point log-likelihoods (M,) (Calinon 2016 eq 11)."""
    top = logj.max(axis=1, keepdims=True)
    p = np.exp(logj - top)
    total = p.sum(axis=1, keepdims=True)
    return p / total, (top + np.log(total))[:, 0]


def log_penalty(state: GMMState, psi: np.ndarray) -> float:
    """``-½ Σ_k Σ_j tr(Ψ_j Σ_k⁽ʲ⁾⁻¹)``, the log-prior of the regularisation (``psi`` (V, d), Ψ_j diagonal)."""
    prec_diag = np.diagonal(precisions(state.covs)[0], axis1=-2, axis2=-1)  # (V, K, d)
    return -0.5 * float((prec_diag * psi[:, None, :]).sum())


def sufficient_stats(data: ViewData, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``N_k = Σ_m γ_mk`` (K,) and the moments ``Σ_m γ_mk [z, z ⊗ z]`` (K, V (d + d²)) of every view."""
    return gamma.sum(axis=0), gamma.T @ data.features


def state_from_stats(nk: np.ndarray, moments: np.ndarray, psi: np.ndarray) -> GMMState:
    """Priors, means and MAP covariances ``Σ_k = S_k + Ψ/N_k`` from sufficient statistics (Calinon 2016 eq 12-13).

    ``N_k S_k = Σ_m γ_mk z zᵀ - N_k μ_k μ_kᵀ``; ``psi`` (V, d) is Ψ's diagonal per view.
    """
    V, d = psi.shape
    mom = moments.reshape(-1, V, d + d * d).transpose(1, 0, 2)  # (V, K, d + d²)
    mu = mom[..., :d] / nk[None, :, None]  # (V, K, d)
    second = mom[..., d:].reshape(V, -1, d, d)
    scatter = second - nk[None, :, None, None] * (mu[..., :, None] * mu[..., None, :])
    cov = (scatter + psi[:, None, :, None] * np.eye(d)) / nk[None, :, None, None]
    return GMMState(nk / nk.sum(), mu, 0.5 * (cov + np.swapaxes(cov, -1, -2)))


def m_step(data: ViewData, gamma: np.ndarray, psi: np.ndarray, rng: np.random.Generator) -> GMMState:
    """The M-step (Calinon 2016 eq 12-13): :func:`state_from_stats` of the responsibilities ``γ`` (M, K).

    A component with less than :data:`DEAD_COMPONENT` points of weight is
    re-seeded on a point drawn with ``rng`` (the only random draw of the model).
    """
    return state_from_stats(*sufficient_stats(data, _reseed_dead(gamma, rng)), psi)


def _reseed_dead(gamma: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    dead = np.flatnonzero(gamma.sum(axis=0) < DEAD_COMPONENT)
    if dead.size == 0:
        return gamma
    gamma = gamma.copy()
    for k, m in zip(dead, rng.choice(gamma.shape[0], size=dead.size, replace=False), strict=True):
        gamma[m] = 0.0
        gamma[m, k] = DEAD_COMPONENT
    return gamma


def run_em(data: ViewData, K: int, floors: np.ndarray, *, max_iter: int, tol: float,
           rng: np.random.Generator) -> EMResult:
    """EM of a TP-GMM on M points seen in V views (Calinon 2016 eq 11-13).

    Args:
        data: the points (:class:`ViewData`); column 0 of every view is the phase.
        K: number of components.
        floors: (V, d) covariance floors (Ψ = floor · M / K, see the module doc).
        max_iter: maximum EM iterations; tol: stop when the penalised log-likelihood
            gains less than ``tol`` nats per point.
    Returns:
        :class:`EMResult`; ``history[i]`` is the penalised log-likelihood of the
        parameters after ``i + 1`` M-steps (the first from the phase bins).
    """
    M = data.z.shape[1]
    psi = floors * (M / K)
    state = m_step(data, phase_bins(data.z[0, :, 0], K), psi, rng)
    history: list[float] = []
    converged = False
    for _ in range(max_iter):
        gamma, lse = e_step(log_joint(data, state))
        history.append(float(lse.sum()) + log_penalty(state, psi))
        if not np.isfinite(history[-1]):
            raise NonFiniteError("TPGMM: the EM log-likelihood overflowed; rescale the data or increase reg")
        if len(history) > 1 and history[-1] - history[-2] < tol * M:
            converged = True
            break
        state = m_step(data, gamma, psi, rng)
    return EMResult(state, np.asarray(history), converged)


def view_floors(z: np.ndarray, reg: float) -> np.ndarray:
    """(V, d) covariance floors of (V, M, d) points: ``reg`` times the phase variance and the mean position variance.

    The position floor is isotropic (the mean of the D coordinate variances), so
    it is in the data's units squared and rotates with the frame.
    """
    var = np.maximum(z.var(axis=1), np.finfo(float).tiny)  # (V, d)
    out = np.repeat(var[:, 1:].mean(axis=1, keepdims=True), z.shape[2], axis=1)
    out[:, 0] = var[:, 0]
    return reg * out


def heldout_score(data: ViewData, n_demos: int, K: int, reg: float, *, max_iter: int, tol: float,
                  rng: np.random.Generator) -> float:
    """Mean leave-one-demonstration-out log-likelihood per point (nats) of a K-component TP-GMM.

    Args:
        data: the N·T points of ``n_demos`` demonstrations, demonstration-major.
    """
    M = data.z.shape[1]
    demo = np.repeat(np.arange(n_demos), M // n_demos)
    total = 0.0
    for n in range(n_demos):
        train = data.take(demo != n)
        res = run_em(train, K, view_floors(train.z, reg), max_iter=max_iter, tol=tol, rng=rng)
        total += float(e_step(log_joint(data.take(demo == n), res.state))[1].sum())
    return total / M


def approx_heldout_score(data: ViewData, n_demos: int, res: EMResult, reg: float) -> float:
    """Approximate leave-one-demonstration-out log-likelihood per point (nats) of a fitted TP-GMM.

    For each demonstration n, the model of the others is one M-step from the
    full fit: its sufficient statistics minus demonstration n's (with the full
    fit's responsibilities, and floors of the others' data), scored on n.
    About the cost of one E-step per demonstration instead of one EM run.
    """
    V, M, d = data.z.shape
    K = res.state.priors.size
    gamma = e_step(log_joint(data, res.state))[0]
    per = M // n_demos
    nk_n = gamma.reshape(n_demos, per, K).sum(axis=1)  # (N, K)
    mom_n = np.einsum("npk,npf->nkf", gamma.reshape(n_demos, per, K), data.features.reshape(n_demos, per, -1))
    demo = np.repeat(np.arange(n_demos), per)
    total = 0.0
    for n in range(n_demos):
        rest = demo != n
        floors = view_floors(data.z[:, rest], reg)
        nk = np.maximum(nk_n.sum(axis=0) - nk_n[n], 1e-3)  # a component only n used keeps a tiny weight
        state = state_from_stats(nk, mom_n.sum(axis=0) - mom_n[n], floors * ((M - per) / K))
        total += float(e_step(log_joint(data.take(~rest), state))[1].sum())
    return total / M


# ------------------------------------------------------------------- GMR
def gmr(priors: np.ndarray, means: np.ndarray, covs: np.ndarray, out: slice,
        phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian mixture regression of the ``out`` block on the phase (column 0), Calinon 2016 eq 14-17.

    ``h_k(s) ∝ π_k N(s | μ_k^s, Σ_k^ss)``; per component
    ``μ_k(s) = μ_k^x + Σ_k^xs (Σ_k^ss)⁻¹ (s - μ_k^s)`` and
    ``Σ_k^x|s = Σ_k^xx - Σ_k^xs (Σ_k^ss)⁻¹ Σ_k^sx``; the mixture's moments are
    ``μ(s) = Σ_k h_k μ_k(s)`` and ``Σ(s) = Σ_k h_k (Σ_k^x|s + (μ_k(s) - μ(s))(μ_k(s) - μ(s))ᵀ)``.
    Vectorised over the T phases and the K components.

    Returns:
        mean (T, D) and covariance (T, D, D) of the block, in its local units.
    """
    ms, vs = means[:, 0], covs[:, 0, 0]  # (K,)
    logh = np.log(priors)[None] - 0.5 * ((phase[:, None] - ms[None]) ** 2 / vs[None] + np.log(vs)[None] + _LOG_2PI)
    logh -= logh.max(axis=1, keepdims=True)
    h = np.exp(logh)
    h /= h.sum(axis=1, keepdims=True)  # (T, K)
    gain = covs[:, out, 0] / vs[:, None]  # (K, D)
    mu_k = means[None, :, out] + (phase[:, None] - ms[None])[..., None] * gain[None]  # (T, K, D)
    sig_k = covs[:, out, out] - gain[:, :, None] * covs[:, 0, out][:, None, :]  # (K, D, D)
    mean = np.einsum("tk,tkd->td", h, mu_k)
    dev = mu_k - mean[:, None]
    cov = np.einsum("tk,kde->tde", h, sig_k) + np.einsum("tk,tkd,tke->tde", h, dev, dev)
    return mean, 0.5 * (cov + np.swapaxes(cov, -1, -2))


# ------------------------------------------------------------- estimator
def model_views(human_frames: Sequence[str], robot_frames: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """The model's views ``(part, frame)``: the human in each human frame, then the robot in each robot frame."""
    return tuple(("human", f) for f in human_frames) + tuple(("robot", f) for f in robot_frames)


def local_data(demos: Sequence[Demonstration], views: Sequence[tuple[str, str]]) -> np.ndarray:
    """(V, N·T, 1 + D) local vectors ``[phase, A⁻¹(x - b)]`` of the demonstrations in every view ``(part, frame)``.

    Points are demonstration-major (demonstration n holds points n·T .. n·T + T - 1).
    """
    N, T, D = len(demos), demos[0].steps, demos[0].dim
    out = np.empty((len(views), N, T, 1 + D))
    out[..., 0] = np.linspace(0.0, 1.0, T)
    for v, (part, f) in enumerate(views):
        for n, d in enumerate(demos):
            out[v, n, :, 1:] = d.frames[f].apply_inverse(getattr(d, part))
    return out.reshape(len(views), N * T, 1 + D)


def procrustes_weights(cov: np.ndarray) -> np.ndarray:
    """(T,) weights of the frame inference: ``det Σ_t^{-1/2}`` of the human GMR covariance, summing to 1.

    The height of the step's Gaussian at its mean, as the thesis' eq 3.2
    weights (a Gaussian's density at the demonstrations' points). The
    inverse mean variance (the isotropic maximum-likelihood weight, if the
    steps were independent) weights the long, uncertain middle of the movement
    too much: the steps' errors are correlated over time.
    """
    logw = -0.5 * np.linalg.slogdet(cov)[1]
    w = np.exp(logw - logw.max())
    return w / w.sum()


def _frame_names(value, attr: str) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence | set | frozenset) or not value \
            or not all(isinstance(v, str) for v in value) or len(set(value)) != len(value):
        raise ParameterError(f"TPGMM: {attr} must be a non-empty sequence of distinct frame names, got {value!r}")
    return tuple(value)


class TPGMM(Params):
    """Task-parameterized GMM with GMR retrieval (Calinon 2016) and Procrustes frame inference (thesis §3.3).

    A TP-GMM is learned over the phase and the local positions of the human in
    ``human_frames`` and of the robot in ``robot_frames`` (see the module doc).
    ``predict`` infers every human frame not in ``known_frames`` from the human
    movement, then retrieves the robot's movement as the product over the robot
    frames of their GMR Gaussians mapped to world.

    Args:
        human_frames: frames of the human part (thesis: human + object).
        robot_frames: frames of the robot part (thesis: robot + object); a frame
            only here (e.g. ``"robot"``) must be given in ``known_frames``.
        n_components: K, or None to choose K on the training data by the
            (approximate) leave-one-demonstration-out log-likelihood (module doc).
        reg: covariance floor relative to the data's spread (dimensionless): each
            block's floor is ``reg`` times its mean coordinate variance (1e-3: a
            standard deviation of about 3 % of the data's spread).
        planar_axis: "x"/"y"/"z" (D = 3): inferred rotations about that axis only.
        random_state: Generator, int seed or None (seed 0); used only to re-seed a
            component that lost all its points in EM (the initialisation is
            deterministic: equal phase bins).
        gripper_threshold: the gripper schedule is the training mean command per
            step, thresholded at this value (as :class:`tpinfer.TPInference`).
        max_iter, tol: EM stops after ``max_iter`` iterations or when the penalised
            log-likelihood gains less than ``tol`` nats per point.

    Fitted attributes: ``n_components_``, ``views_`` (the ``(part, frame)`` pairs),
    ``frame_names_``, ``priors_`` (K,), ``means_`` / ``covs_`` ({view: (K, 1 + D) /
    (K, 1 + D, 1 + D)} over [phase, local position]), ``floors_`` ({view: (1 + D,)}),
    ``history_`` (penalised log-likelihood per EM iteration, nats), ``n_iter_``,
    ``converged_``, ``k_scores_`` ({K: held-out log-likelihood per point} or None),
    ``human_gmr_`` / ``robot_gmr_`` ({frame: (mean (T, D), cov (T, D, D))}),
    ``gripper_`` (T,), ``steps_``, ``dim_``.
    """

    def __init__(
        self,
        human_frames: Sequence[str] = ("human", "object"),
        robot_frames: Sequence[str] = ("robot", "object"),
        n_components: int | None = None,
        reg: float = 1e-3,
        planar_axis: str | int | None = None,
        random_state: np.random.Generator | int | None = None,
        gripper_threshold: float = 0.5,
        max_iter: int = 100,
        tol: float = 1e-5,
    ) -> None:
        self.human_frames = human_frames
        self.robot_frames = robot_frames
        self.n_components = n_components
        self.reg = reg
        self.planar_axis = planar_axis
        self.random_state = random_state
        self.gripper_threshold = gripper_threshold
        self.max_iter = max_iter
        self.tol = tol

    # ------------------------------------------------------------------ fit
    def _check_params(self, dim: int, steps: int) -> None:
        self._axis = planar_axis_index(self.planar_axis, dim)
        if self.n_components is not None:
            k = integer(self.n_components, "n_components", "TPGMM", low=1)
            if k > steps:
                raise ParameterError(f"TPGMM: n_components = {k} exceeds the {steps} steps; use at most {steps}")
        positive_number(self.reg, "reg", "TPGMM")
        fraction(self.gripper_threshold, "gripper_threshold", "TPGMM")
        integer(self.max_iter, "max_iter", "TPGMM", low=1)
        positive_number(self.tol, "tol", "TPGMM")

    def _candidates(self, steps: int) -> list[int]:
        if self.n_components is not None:
            return [int(self.n_components)]
        return [k for k in K_GRID if k <= max(K_GRID[0], steps // 4)]

    def _fit_em(self, data: ViewData, n_demos: int, floors: np.ndarray, rng: np.random.Generator,
                steps: int) -> EMResult:
        """EM for the given K, or for K up :data:`K_GRID` until the held-out score stops rising; the best run."""
        ks = self._candidates(steps)
        scores: dict[int, float] = {}
        best: tuple[int, EMResult] | None = None
        for k in ks:
            res = run_em(data, k, floors, max_iter=int(self.max_iter), tol=float(self.tol), rng=rng)
            if len(ks) == 1:
                self.k_scores_ = None
                return res
            scores[k] = approx_heldout_score(data, n_demos, res, float(self.reg))
            if best is not None and scores[k] <= scores[best[0]]:
                break
            best = (k, res)
        self.k_scores_ = scores
        return best[1]

    def fit(self, demos: Sequence[Demonstration]) -> TPGMM:
        """Learn the TP-GMM by EM (choosing K if asked) and precompute the GMR per view; return self."""
        human_frames = _frame_names(self.human_frames, "human_frames")
        robot_frames = _frame_names(self.robot_frames, "robot_frames")
        demos = as_demo_list(demos)
        T, D = check_demonstrations(demos, min_count=2, frames=tuple(dict.fromkeys([*human_frames, *robot_frames])))
        self._check_params(D, T)
        views = model_views(human_frames, robot_frames)
        rng = as_generator(self.random_state)
        data = ViewData.of(local_data(demos, views))
        floors = view_floors(data.z, float(self.reg))
        res = self._fit_em(data, len(demos), floors, rng, T)
        self._store(res, views, floors)
        self._precompute(T)
        self._frame_issues = _rotation_issues(demos, human_frames)
        self.gripper_ = gripper_schedule(demos, threshold=float(self.gripper_threshold))
        self.steps_, self.dim_ = T, D
        # partial observation (tpinfer.tp_partial): the phase reference, the frames' starts and priors
        self.human_mean_ = np.mean([d.human for d in demos], axis=0)
        durs = [d.duration for d in demos]
        self.human_duration_ = None if any(v is None for v in durs) else float(np.mean(durs))
        self.mean_frames_ = {n: mean_frame([d.frames[n] for d in demos], self._axis) for n in self.human_gmr_}
        self.frame_priors_ = {n: Prior.from_frames([d.frames[n] for d in demos], self._axis) for n in self.human_gmr_}
        return self

    def _store(self, res: EMResult, views: tuple[tuple[str, str], ...], floors: np.ndarray) -> None:
        self.views_ = views
        self.frame_names_ = tuple(dict.fromkeys(f for _, f in views))
        self.n_components_ = int(res.state.priors.size)
        self.priors_ = res.state.priors
        self.means_ = dict(zip(views, res.state.means, strict=True))
        self.covs_ = dict(zip(views, res.state.covs, strict=True))
        self.floors_ = dict(zip(views, floors, strict=True))
        self.history_ = res.history
        self.n_iter_ = len(res.history)
        self.converged_ = res.converged

    def _precompute(self, T: int) -> None:
        """GMR of every view on the T training phases (eq 14-17): frame-independent, so done once here."""
        phase = np.linspace(0.0, 1.0, T)
        out = slice(1, None)
        self.human_gmr_, self.robot_gmr_ = {}, {}
        self._human_weights, self._robot_prec, self._human_prec = {}, {}, {}
        for part, name in self.views_:
            mean, cov = gmr(self.priors_, self.means_[part, name], self.covs_[part, name], out, phase)
            if part == "human":
                self.human_gmr_[name] = (mean, cov)
                self._human_weights[name] = procrustes_weights(cov)
                self._human_prec[name] = np.linalg.inv(cov)  # the partial-observation likelihood
            else:
                self.robot_gmr_[name] = (mean, cov)
                prec = np.linalg.inv(cov)
                self._robot_prec[name] = 0.5 * (prec + np.swapaxes(prec, -1, -2))

    # -------------------------------------------------------------- predict
    def _require_fitted(self) -> None:
        if not hasattr(self, "robot_gmr_"):
            raise NotFittedError("TPGMM: call fit(demos) before infer_frames/predict")

    def _check_known(self, known_frames) -> dict[str, Frame]:
        if optional_mapping(known_frames, "known_frames", "TPGMM") is None:
            return {}
        out = {}
        for name, fr in known_frames.items():
            if not isinstance(fr, Frame):
                raise ShapeError(f"TPGMM: known_frames[{name!r}] must be a tpinfer.Frame, got {type(fr).__name__}")
            if fr.dim != self.dim_:
                raise ShapeError(f"TPGMM: known_frames[{name!r}] has D = {fr.dim}, the model D = {self.dim_}")
            out[str(name)] = fr
        return out

    def _infer(self, h: np.ndarray, known: dict[str, Frame]) -> tuple[dict[str, Frame], dict[str, float]]:
        """Every human frame: given, or by weighted Procrustes of its human GMR means onto ``h`` (thesis §3.3)."""
        frames: dict[str, Frame] = {}
        residuals: dict[str, float] = {}
        for name, (mean, _) in self.human_gmr_.items():
            if name in known:
                frames[name] = known[name]
                continue
            if name in self._frame_issues:
                raise NotARotationError(f"TPGMM: cannot infer frame {name!r}: {self._frame_issues[name]}; "
                                        "or give it in known_frames")
            try:
                res = procrustes_normalized(mean, h, self._human_weights[name], scaling=False, reflection=False,
                                            axis=self._axis)
            except (DegenerateInputError, NonFiniteError) as exc:
                raise type(exc)(f"TPGMM: inferring frame {name!r}: {exc}") from None
            frames[name] = Frame(res.A, res.b)
            residuals[name] = res.residual
        return frames, residuals

    def infer_frames(self, human, known_frames: Mapping[str, Frame] | None = None) -> dict[str, Frame]:
        """The human frames for a new human movement (T, D) in the data's units: given or inferred (§3.3)."""
        self._require_fitted()
        h = observation(human, "TPGMM: human", self.steps_, self.dim_)
        return self._infer(h, self._check_known(known_frames))[0]

    def _retrieve(self, frames: Mapping[str, Frame]) -> tuple[np.ndarray, np.ndarray]:
        """Robot GMR Gaussians mapped by the frames (``A μ + b``, ``A⁻ᵀ Λ A⁻¹``) and fused (thesis eq 3.5-3.6)."""
        prec_sum = info = None
        for name, (mean, _) in self.robot_gmr_.items():
            fr = frames[name]
            a_inv = np.linalg.inv(fr.A)
            prec = a_inv.T @ self._robot_prec[name] @ a_inv  # (T, D, D)
            contrib = np.einsum("tij,tj->ti", prec, mean @ fr.A.T + fr.b)
            prec_sum = prec if prec_sum is None else prec_sum + prec
            info = contrib if info is None else info + contrib
        cov = np.linalg.inv(prec_sum)
        cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
        return np.einsum("tij,tj->ti", cov, info), cov

    #: It predicts from the first part of a human movement (``predict(..., phase=...)``).
    supports_partial = True

    def _partial(self, human, known: dict[str, Frame], phase, sample_dt) -> tuple[dict[str, Frame], dict]:
        """Frames from the first part of a movement (the human GMR Gaussians' product, as
        :func:`tpinfer.tp_partial.infer_partial_frames`) and the partial-observation info."""
        y, _, frac, estimated = partial_observation(human, phase, sample_dt, self.human_mean_, self.human_duration_,
                                                    "TPGMM.predict")
        names = tuple(self.human_gmr_)
        unknown = [n for n in names if n not in known]
        for name in unknown:
            if name in self._frame_issues:
                raise NotARotationError(f"TPGMM: cannot infer frame {name!r}: {self._frame_issues[name]}")
        means = np.stack([self.human_gmr_[n][0] for n in names])
        precs = np.stack([self._human_prec[n] for n in names])
        start = {n: known.get(n, self.mean_frames_[n]) for n in names}
        obs = resample(y, prefix_steps(frac, self.steps_))
        frames, _, trace = infer_partial_frames(names, means, precs, obs, start, unknown, scaling=False,
                                                reflection=False, axis=self._axis, priors=self.frame_priors_)
        info = {"phase": frac, "phase_estimated": estimated, "n_observed": int(y.shape[0]),
                "partial": trace.as_info(), "human": retrieve_arrays(names, means, precs, frames)[0]}
        return frames, info

    def predict(self, human, known_frames: Mapping[str, Frame] | None = None, *,
                phase: float | str | None = None, sample_dt: float | None = None) -> Prediction:
        """Infer the frames of ``human`` (T, D) and retrieve the robot's movement.

        With ``phase`` (a fraction in (0, 1] or ``"auto"``) ``human`` is the first part (n, D) of a
        movement: the frames are those that make its steps most likely under the human GMR's
        product of Gaussians (:mod:`tpinfer.tp_partial`, as :class:`tpinfer.TPInference`).

        Returns:
            :class:`Prediction`: ``robot`` (T, D) and ``robot_cov`` (T, D, D) in the
            data's units (and squared), ``frames`` (every model frame, inferred or
            given), ``gripper`` (T,), ``info`` ``{"residuals": {frame: weighted MSE},
            "inferred": (names...), "n_components": K}``.
        """
        self._require_fitted()
        known = self._check_known(known_frames)
        extra: dict = {}
        if phase is None:
            frames, residuals = self._infer(observation(human, "TPGMM: human", self.steps_, self.dim_), known)
        else:
            frames, extra = self._partial(human, known, phase, sample_dt)
            residuals = {}
        for name in self.robot_gmr_:
            if name in frames:
                continue
            if name not in known:
                raise UnknownFrameError(
                    f"TPGMM: the robot frame {name!r} is not a human frame {list(self.human_gmr_)} and so "
                    f"cannot be inferred; pass it in known_frames={{{name!r}: Frame(A, b)}}"
                )
            frames[name] = known[name]
        mean, cov = self._retrieve(frames)
        return Prediction(robot=mean, robot_cov=cov, frames=frames, gripper=self.gripper_.copy(),
                          info={"residuals": residuals, "inferred": tuple(residuals),
                                "n_components": self.n_components_, **extra})


def _rotation_issues(demos: Sequence[Demonstration], names: Sequence[str]) -> dict[str, str]:
    """Why a human frame cannot be inferred by rigid Procrustes (a training frame is not a rotation)."""
    issues: dict[str, str] = {}
    for name in names:
        for i, d in enumerate(demos):
            if not d.frames[name].is_rotation():
                issues[name] = (f"demonstration {i}, frame {name!r}: A is not a rotation (det "
                                f"{np.linalg.det(d.frames[name].A):.4g}); inference is rigid")
                break
    return issues


__all__ = ["EMResult", "GMMState", "K_GRID", "TPGMM", "ViewData", "approx_heldout_score", "gmr", "heldout_score",
           "local_data", "model_views", "procrustes_weights", "run_em", "view_floors"]
