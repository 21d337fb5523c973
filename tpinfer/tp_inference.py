"""The thesis' TP-inference approach (ch. 3): infer the task parameters of a new
human movement by weighted Procrustes (§3.3), retrieve the robot's movement
by a product of Gaussians (§3.4).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tpinfer._validate import as_trajectory, fraction, observation, optional_mapping, positive_number
from tpinfer.demonstration import (
    Demonstration,
    Prediction,
    as_demo_list,
    check_demonstrations,
    resample_checked,
)
from tpinfer.errors import (
    DegenerateInputError,
    NonFiniteError,
    NotARotationError,
    NotFittedError,
    ParameterError,
    ShapeError,
    SingularFrameError,
    TPInferError,
    UnknownFrameError,
)
from tpinfer.event_align import align_at_gripper_events
from tpinfer.frame_relations import departures, frame_relations
from tpinfer.frames import Frame
from tpinfer.held_yaw import check_held_yaw, circular_mean, hold, mean_offsets, relative_yaws
from tpinfer.params import Params
from tpinfer.phase import estimate_phase_with, partial_observation, prefix_steps
from tpinfer.procrustes import ProcrustesResult, frame_quality, planar_axis_index, similarity_fit
from tpinfer.reconcile import deferred_precisions, reconciled_frames, relation_authorities, retrieve_per_step
from tpinfer.reg_rule import (
    REG_GRID,
    TWO_DEMO_TIE,
    ProcrustesOptions,
    RegChoice,
    choose_reg,
    local_scale,
    lowest_index,
)
from tpinfer.retrieval import retrieve_arrays
from tpinfer.task_driven import THESIS_REG, LocalMoments, TaskDrivenModel, local_points
from tpinfer.tp_partial import PartialTrace, Prior, infer_partial_frames, mean_frame_of

#: The value of ``reg`` / ``reg_weights`` / ``reg_product`` (λ) and of ``scaling`` / ``reflection``
#: that chooses the setting from the training set.
AUTO = "auto"
#: What the robot retrieval does with a pair of frames whose relation training never showed
#: (``unseen_relations``): the thesis' product, or the pair reconciled (:mod:`tpinfer.reconcile`).
UNSEEN_RELATIONS = ("product", "reconcile", "defer")
#: How ``held_yaw`` is used: every frame of it held (``"fixed"``), or holding chosen in fit by the leave-one-out
#: frame score against inferring the yaw (``"auto"``).
HELD_YAW_CHOICES = ("fixed", "auto")
#: The time alignments of the robot's training movements (``align_robot``): none, or at the gripper's events.
ROBOT_ALIGNMENTS = (None, "gripper")


@dataclass(frozen=True)
class SimilarityChoice:
    """The outcome of ``scaling="auto"`` / ``reflection="auto"`` (:meth:`TPInference.fit`).

    Attributes:
        scaling, reflection: the chosen setting.
        candidates: the (scaling, reflection) settings compared, simplest first.
        scores: (C, N) leave-one-out robot RMSE per candidate and held-out
            demonstration, in the data's units (inf where the fold failed).
        mean, se: (C,) mean score and its standard error over the folds.
    """

    scaling: bool
    reflection: bool
    candidates: tuple[tuple[bool, bool], ...]
    scores: np.ndarray
    mean: np.ndarray
    se: np.ndarray


#: The frame estimators of ``TPInference(frame_fit=...)``: the thesis' match and the likelihood
#: (simplest first: the order in which ``frame_fit="auto"`` compares them).
FRAME_FITS = ("match", "likelihood")


@dataclass(frozen=True)
class FrameFitChoice:
    """The outcome of ``frame_fit="auto"`` (:meth:`TPInference.fit`).

    Attributes:
        frame_fit: the chosen estimator, one of :data:`FRAME_FITS`.
        candidates: the estimators compared, simplest (the thesis' match) first.
        scores: (C, N) leave-one-out frame score per candidate and held-out demonstration: the
            RMSE of the robot retrieval under the inferred frames against the retrieval under
            the held-out demonstration's true frames, in the data's units (inf where the fold failed).
        mean, se: (C,) mean score and its standard error over the folds.
    """

    frame_fit: str
    candidates: tuple[str, ...]
    scores: np.ndarray
    mean: np.ndarray
    se: np.ndarray


#: What the leave-one-out of ``reg="auto"`` scores (``TPInference(reg_score=...)``): the held-out robot
#: movement (:mod:`tpinfer.reg_rule`) or the frame inference (the retrieval under the true frames).
REG_SCORE_CHOICES = ("movement", "frames")
#: The factors c of λ = c · s² that ``reg_score="frames"`` compares (every other one of
#: :data:`tpinfer.reg_rule.REG_GRID`: 1e-4 ... 1, a decade apart).
FRAMES_REG_GRID: tuple[float, ...] = REG_GRID[::2]


@dataclass(frozen=True)
class PartialObservation:
    """The first part of a human movement given to ``predict(..., phase=...)`` (thesis §7.1).

    Attributes:
        points: (n, D) the movement as observed, n >= 2, in [m].
        sample_dt: the period of ``points`` in [s], or None (unknown).
        phase: the fraction of the whole movement ``points`` cover, in (0, 1]: given by the
            caller or estimated (:meth:`TPInference.estimate_phase`).
        estimated: whether ``phase`` was estimated.
    """

    points: np.ndarray
    sample_dt: float | None
    phase: float
    estimated: bool


def one_se_choice(scores: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """Index of the simplest candidate within one standard error of the best (one-standard-error rule).

    Args:
        scores: (C, N) per-fold losses of C candidates ordered simplest first (inf: the fold failed).
    Returns:
        (index, mean (C,), standard error (C,)); a candidate with a failed fold has mean inf.
    """
    scores = np.asarray(scores, dtype=np.float64)
    N = scores.shape[1]
    finite = np.all(np.isfinite(scores), axis=1)
    safe = np.where(finite[:, None], scores, 0.0)
    mean = np.where(finite, safe.mean(axis=1), np.inf)
    se = np.where(finite, safe.std(axis=1, ddof=1) / np.sqrt(N) if N > 1 else 0.0, np.inf)
    best = int(np.argmin(mean))
    if not np.isfinite(mean[best]):
        return 0, mean, se
    ok = np.flatnonzero(mean <= mean[best] + se[best])
    return int(ok[0]), mean, se


def retrieve(model: TaskDrivenModel, frames: Mapping[str, Frame]) -> tuple[np.ndarray, np.ndarray]:
    """Movement retrieval, eq 3.3-3.6, vectorised over all T steps (:func:`tpinfer.retrieval.retrieve_arrays`).

    Every frame's per-step Gaussian is mapped to world, ``μ̂ = A μ + b`` (eq 3.3)
    and ``Σ̂ = A Σ Aᵀ`` (eq 3.4, corrected), and the frames are fused per step by
    the product of Gaussians, ``Σ = (Σ_j Σ̂_j⁻¹)⁻¹`` (eq 3.6) and
    ``μ = Σ Σ_j Σ̂_j⁻¹ μ̂_j`` (eq 3.5), from the model's stored precisions.

    Args:
        model: a fitted :class:`TaskDrivenModel`.
        frames: a frame for every model frame name.
    Returns:
        mean (T, D) in [m], covariance (T, D, D) in [m²].
    """
    model.require_frames(frames, "retrieve")
    return retrieve_arrays(model.frame_names_, model.means_, model.precisions_, frames)


def _similarity_issue(frame: Frame, *, scaling: bool, reflection: bool) -> str | None:
    """Why ``frame`` cannot be the result of the configured Procrustes, or None."""
    A = frame.A
    D = frame.dim
    det = float(np.linalg.det(A))
    if det < 0 and not reflection:
        return f"A has det {det:.4g} < 0 (a mirrored frame); pass reflection=True or fix the frame"
    if not scaling and not reflection:
        try:
            frame.require_rotation()
        except NotARotationError as exc:
            return str(exc).split(": ", 1)[-1]
        return None
    s = abs(det) ** (1.0 / D) if scaling else 1.0
    Q = A / s
    if det < 0:
        Q = Q.copy()
        Q[:, -1] *= -1.0
    if not Frame(Q, frame.b).is_rotation():
        kind = "a scaled orthogonal matrix" if scaling else "orthogonal"
        return f"A is not {kind} (det {det:.4g}); re-orthonormalise the recorded frame"
    return None


@dataclass(frozen=True)
class _Stacks:
    """What a fit learns of each training demonstration apart from the models, stacked once, so that a fit on any
    subset of them (a leave-one-out fold, :meth:`TPInference._frame_scores`) only indexes arrays
    (:meth:`TPInference._fit_static_of`: the numbers of a fit on that subset, bit for bit).

    Attributes:
        gripper: (N, T) the gripper commands; human: (N, T, D) the human movements; durations: N durations [s]
            (None where unknown).
        A, b: ``{frame: (N, D, D), (N, D)}`` of every human-model frame; rotation: ``{frame: (N,) bool}``;
            yaw: ``{frame: (N,) angle about the planar axis [rad]}`` (with a planar axis).
        issues: ``{frame: [why the configured Procrustes cannot infer it, or None, per demonstration]}``.
        held: ``{frame: (reference, (N,) yaw relative to it [rad])}`` of ``held_yaw``.
    """

    gripper: np.ndarray
    human: np.ndarray
    durations: tuple
    A: dict
    b: dict
    rotation: dict
    yaw: dict
    issues: dict
    held: dict

    @classmethod
    def of(cls, model: TPInference, demos: Sequence[Demonstration], scaling: bool, reflection: bool,
           held: Mapping[str, str]) -> _Stacks:
        names = tuple(dict.fromkeys(model.human_frames))
        axis = model.axis_
        A = {n: np.array([d.frames[n].A for d in demos]) for n in names}
        yaw = {}
        if axis is not None:
            i, j = [k for k in range(3) if k != axis]
            yaw = {n: np.array([math.atan2(a[j, i], a[i, i]) for a in A[n]]) for n in names}
        return cls(np.array([d.gripper for d in demos]), np.array([d.human for d in demos]),
                   tuple(d.duration for d in demos), A, {n: np.array([d.frames[n].b for d in demos]) for n in names},
                   {n: np.array([d.frames[n].is_rotation() for d in demos]) for n in names}, yaw,
                   {n: [_similarity_issue(d.frames[n], scaling=scaling, reflection=reflection) for d in demos]
                    for n in names},
                   relative_yaws([d.frames for d in demos], held, axis) if held else {})


class TPInference(Params):
    """Task-parameter inference and movement retrieval (thesis ch. 3).

    Two task-driven models (:class:`TaskDrivenModel`, §3.2) are learned: one of
    the human's movement over ``human_frames``, one of the robot's over
    ``robot_frames``. Given a new human movement, every human-model frame not in
    ``known_frames`` is inferred by weighted Procrustes (§3.3); the robot model's
    Gaussians are then mapped by the frames and fused per step (§3.4). A frame
    in both models (e.g. ``"object"``) uses its inferred value in the retrieval;
    a frame only in the robot model (e.g. ``"robot"``) must be given in
    ``known_frames``.

    **Which points are matched (§3.3).** For frame ``f`` the source points are
    the N·T local demonstration points ``x_{n,t}`` of the human model, each paired
    with the new movement's point ``y_t`` at the same step and weighted by the
    eq 3.2 weight ``W_{n,t}``. For an orthogonal ``A`` (``scaling=False``) this is
    the same problem as matching the T per-step weighted local means
    ``m_t = Σ_n W_{n,t} x_{n,t} / w_t`` to ``y_t`` with weights ``w_t = Σ_n W_{n,t}``,
    because ``Σ_n W_{n,t} ||y_t - A x_{n,t} - b||² = w_t ||y_t - A m_t - b||² +
    Σ_n W_{n,t} ||x_{n,t} - m_t||²`` and the last term does not depend on ``A``
    or ``b`` (``||A v|| = ||v||``). The T-point form is what is computed (faster).
    With ``scaling=True`` the N·T form would add ``s²·Σ W ||x - m||²`` and shrink
    the scale by the spread of the demonstrations; the T-point form is used
    there too, so the scale matches the shape of the model's weighted mean.

    Args:
        human_frames: frames of the human model (thesis: human + object).
        robot_frames: frames of the robot model (thesis: robot + object).
        reg: λ of eq 3.1, in [m²] (thesis 1e-3 for data in metres: a 3.2 cm
            standard-deviation floor), or ``"auto"``: chosen inside :meth:`fit` from
            the training demonstrations only, by leave-one-out over ``λ = c · s²``
            (``s²`` the mean per-step variance of the local training data, c in
            1e-4..1; :mod:`tpinfer.reg_rule`), so it has the data's units (m², px²).
            Both models and both uses of λ take it unless set apart below.
        reg_weights: λ of the covariances behind the eq 3.2 weights (which points the
            frame inference of §3.3 matches): None (default) follows ``reg``; a number
            [m²] or ``"auto"`` (searched with the other use fixed; both ``"auto"``:
            a full grid over the two).
        reg_product: λ of the covariances fused by the product of Gaussians
            (eq 3.5-3.6): None (default) follows ``reg``; a number or ``"auto"``.
        loo_known: frame names taken from the held-out demonstration, not inferred,
            in the leave-one-out predictions of ``"auto"`` (the protocol's seats);
            frames only the robot model has are always taken.
        n_keep: eigen-components kept by eq 3.1 (None: all D).
        scaling: infer a uniform scale too (full Procrustes, eq 2.8-2.12); off in
            the thesis. ``"auto"``: chosen in :meth:`fit` by the evidence of the training
            set (below).
        reflection: allow mirrored inferred frames (no eq 2.3 correction); with
            ``planar_axis`` only as ``"auto"`` (a mirror through a plane holding the axis).
            ``"auto"``: chosen in :meth:`fit` like ``scaling``.
        planar_axis: "x"/"y"/"z" (D = 3): inferred rotations about that axis only.
        gripper_threshold: the gripper schedule is the training mean of the
            gripper command per step, thresholded at this value (0 open, 1 closed).
        frame_fit: how a whole movement's unknown frames are inferred. ``"match"``
            (default, the thesis §3.3): each frame's eq 3.2 weighted local means matched to
            the movement by weighted Procrustes. ``"likelihood"``: the frames that make the
            movement most likely under the human model's product of Gaussians (eq 3.3-3.6;
            :func:`tpinfer.tp_partial.infer_partial_frames` on all T steps, the estimator of a
            partial observation, below), which the thesis' match approximates frame by frame.
            It is a global search with ``planar_axis``; for 3-D frames a local one that, measured,
            keeps its better start, the match (:mod:`tpinfer.tp_partial`).
            λ (``reg="auto"``) is chosen with the match (:mod:`tpinfer.reg_rule`), ``"auto"``
            Procrustes settings with the estimator given. ``info["likelihood"]`` holds its trace.
            ``"auto"``: chosen in :meth:`fit` by leave-one-out on the training demonstrations, each
            fold scored by its frame inference (the robot retrieval against the retrieval under the
            held-out demonstration's true frames; see ``reg_score``), the match kept unless the
            likelihood beats it by more than one standard error; ``frame_fit_`` is the estimator
            used, ``frame_fit_choice_`` the :class:`FrameFitChoice`.
        held_yaw: ``{frame: reference frame}``, frames whose yaw about ``planar_axis`` the movement
            does not show (a round cup): held at the reference frame's yaw plus the training
            demonstrations' mean relative yaw, only the origin fitted (:mod:`tpinfer.held_yaw`;
            ``info["held_yaw"]`` gives the yaw; the frame's residual and ``frame_quality`` stay those
            of the free fit). None (default): every frame inferred whole. λ (``reg="auto"`` with
            ``reg_score="movement"``) and the ``"auto"`` Procrustes settings are chosen without it;
            the frame score (``frame_fit="auto"``, ``reg_score="frames"``) holds it in every fold.
        reg_score: what the leave-one-out of ``reg="auto"`` scores. ``"movement"`` (default,
            :mod:`tpinfer.reg_rule`): the held-out robot movement's RMSE, the frames inferred by the
            plain match. ``"frames"``: the frame inference itself, with this model's estimator
            (``frame_fit``, alignment and EM included): each fold's robot retrieval against the
            retrieval under the held-out demonstration's true frames, one λ shared by the weights and
            the product, ``c`` in :data:`FRAMES_REG_GRID`; with ``frame_fit="auto"`` λ is chosen per
            estimator and the estimators compared at their own λ. The held-out movement's RMSE is
            mostly that movement's own variability (about 25 mm on Tower, against 1-2 mm of frame
            error), so the movement score hardly sees the frames. What the frame score leaves out
            is the retrieval's own error under the true frames, which λ sets too: a larger λ blends
            the frames more, and the score does not see that cost. Here the λ it picks also gives
            the smallest such error (Tower, dev seeds 0-1: 0.02 mm against 1.4 mm at the movement
            rule's λ; ``studies/frame_error_budget/frame_error_budget.py``), but that is a measurement
            on these tasks, not a property of the score. Ties (no inferred frame; the match from two training
            demonstrations, :data:`tpinfer.reg_rule.TWO_DEMO_TIE`) go to the smallest λ. Needs
            ``reg="auto"`` (and
            ``reg_weights`` / ``reg_product`` None); ``reg_choice_`` then holds this search
            (scores: the mean frame score of the chosen estimator) and ``reg_frame_scores_`` the
            (estimators, λ, folds) scores.
        unseen_relations: what the robot retrieval does with a pair of its frames whose relative
            pose departs from every training demonstration's (``info["frame_relations"]``,
            ``"unseen"``). ``"product"`` (default): the product of Gaussians (eq 3.5-3.6) as always,
            which then lands between the two frames' answers. ``"reconcile"``: at each step the
            frame that is at least as sure in every direction takes the other along through the
            training relation (:mod:`tpinfer.reconcile`; rotation frames; ``info["reconciled"]``
            lists the pairs). ``"defer"``: at each step the less sure frame of the pair defers to the surer
            one, its precisions scaled by the other's authority (:func:`tpinfer.reconcile.deferred_precisions`):
            nothing is moved, the known frames stay where they are. A prediction with no unseen pair is the same
            in every mode.
        loo_folds: how many training demonstrations the leave-one-out choices of ``reg_score="frames"`` and
            ``frame_fit="auto"`` hold out, one a fold: None (default) every one; an integer K >= 2 at most K,
            evenly spread over the training set (:meth:`loo_fold_indices`), so the choice's cost stops
            growing with the number of demonstrations (each fold still fits on all the others).
        held_yaw_choice: ``"fixed"`` (default): every ``held_yaw`` frame held; ``"auto"``: holding chosen in
            :meth:`fit` against inferring the yaw, by the leave-one-out frame score of the chosen estimator at
            the chosen λ on the training demonstrations (the one-standard-error rule, holding first: it fits
            fewer parameters); ``held_yaw_choice_`` keeps the scores.
        align_robot: None (default, the thesis): the robot's training movements as they are; ``"gripper"``:
            each warped in normalised time so that its gripper's closing and opening land on the training
            mean's steps before the robot model learns them (:mod:`tpinfer.event_align`), so a step stands
            for the same part of every movement where the parts take different shares of it (table layouts
            of different reaches); ``robot_events_`` holds the mean event steps (None where the movements
            cannot be aligned: a different number of events).

    **Scaling and mirror by evidence.** With ``scaling`` and/or ``reflection`` set to
    ``"auto"``, λ is resolved first (with the rigid fit), then every candidate setting
    (rigid; scaled; mirrored; both) is scored by leave-one-out on the training
    demonstrations, the same protocol as the λ rule (fit on N - 1, infer the held-out
    frames with the ``loo_known`` frames given, retrieve, robot RMSE), and the simplest
    candidate within one standard error of the best wins (:func:`one_se_choice`), so a
    scale or a mirror is only used where the data ask for it.

    **Two training demonstrations.** Every ``"auto"`` choice (λ, the Procrustes setting, the
    frame estimator) works from two demonstrations: each leave-one-out fold then fits one,
    whose covariances are ``λ I`` (eq 3.1 of a zero raw covariance, :class:`TaskDrivenModel`).
    Under the match such a fold's prediction does not depend on λ (uniform eq 3.2 weights, an
    equal-weight product), so the movement-scored λ is the grid's smallest.

    Fitted attributes: ``human_model_``, ``robot_model_`` (:class:`TaskDrivenModel`),
    ``gripper_`` (T,), ``steps_``, ``dim_``; ``reg_weights_`` and ``reg_product_``
    (the λ used, chosen or given), ``reg_`` (the one λ when both are equal, else
    None) and ``reg_choice_`` (:class:`tpinfer.reg_rule.RegChoice` of an
    ``"auto"`` search: scale, candidates, leave-one-out scores; None otherwise);
    ``scaling_``, ``reflection_`` (the settings used) and ``similarity_choice_``
    (:class:`SimilarityChoice` of an ``"auto"`` choice, else None); ``axis_`` (the
    planar axis index or None) and ``frame_issues_`` (frames the training data do not
    let the configured Procrustes infer, with the reason); ``frame_relations_`` (the
    robot model's pairs of frames as training had them, :mod:`tpinfer.frame_relations`) and,
    with ``unseen_relations="reconcile"``, ``relation_authority_`` (``{pair: (T,) α}``,
    :func:`tpinfer.reconcile.relation_authorities`).

    **Partial observation** (thesis §7.1; ``supports_partial``): ``predict(prefix,
    known_frames, phase=..., sample_dt=...)`` takes the first part (n, D) of a movement.
    ``phase`` is the fraction of the whole movement it covers, or ``"auto"``: estimated by
    open-end DTW against the training demonstrations' mean human movement (positions, and
    velocities when ``sample_dt`` and the training durations are known; as the interaction
    ProMP, :func:`tpinfer.phase.dtw_prefix_costs_with_velocity`). The prefix is resampled onto
    the model's first ``m = phase · (T - 1) + 1`` steps and the unknown frames are those that
    make these steps most likely under the human model's product of Gaussians
    (:func:`tpinfer.tp_partial.infer_partial_frames`: a global yaw search with planar frames,
    a re-linearised least squares otherwise; the origins, and planar angles, under a Gaussian
    prior from the training frames, ``frame_priors_``, so what every demonstration shares,
    such as the table height, is not left to the first part of a movement), not the thesis'
    match of each frame's own local means, which needs the end of the movement; the retrieval
    (eq 3.3-3.6) then gives the *whole* robot movement (T steps), and ``info["human"]`` the whole human movement the
    model expects under the inferred frames. How far a task's frames are determined by the
    first part of the movement is the task's (``info["partial"]["observed_weight"]``).

    Extension points (:class:`tpinfer.tp_em.TPInferenceEM` overrides them):
    :meth:`match_targets` (the world points matched at each model step) and
    :meth:`match_frame` (one frame's match).
    """

    #: It predicts from the first part of a human movement (``predict(..., phase=...)``).
    supports_partial = True

    def __init__(
        self,
        human_frames: Sequence[str] = ("human", "object"),
        robot_frames: Sequence[str] = ("robot", "object"),
        reg: float | str = THESIS_REG,
        n_keep: int | None = None,
        scaling: bool | str = False,
        reflection: bool | str = False,
        planar_axis: str | int | None = None,
        gripper_threshold: float = 0.5,
        reg_weights: float | str | None = None,
        reg_product: float | str | None = None,
        loo_known: Sequence[str] = ("human", "robot"),
        frame_fit: str = "match",
        held_yaw: Mapping[str, str] | None = None,
        reg_score: str = "movement",
        unseen_relations: str = "product",
        loo_folds: int | None = None,
        held_yaw_choice: str = "fixed",
        align_robot: str | None = None,
    ) -> None:
        self.human_frames = human_frames
        self.robot_frames = robot_frames
        self.reg = reg
        self.n_keep = n_keep
        self.scaling = scaling
        self.reflection = reflection
        self.planar_axis = planar_axis
        self.gripper_threshold = gripper_threshold
        self.reg_weights = reg_weights
        self.reg_product = reg_product
        self.loo_known = loo_known
        self.frame_fit = frame_fit
        self.held_yaw = held_yaw
        self.reg_score = reg_score
        self.unseen_relations = unseen_relations
        self.loo_folds = loo_folds
        self.held_yaw_choice = held_yaw_choice
        self.align_robot = align_robot

    # ------------------------------------------------------------------ fit
    def _check_frame_params(self) -> None:
        for attr in ("human_frames", "robot_frames"):
            val = getattr(self, attr)
            if isinstance(val, str) or not isinstance(val, Sequence | set | frozenset) or not val \
                    or not all(isinstance(v, str) for v in val):
                raise ParameterError(f"TPInference: {attr} must be a non-empty sequence of frame names, got {val!r}")

    def _check_params(self, dim: int) -> int | None:
        axis = planar_axis_index(self.planar_axis, dim)
        for attr in ("scaling", "reflection"):
            val = getattr(self, attr)
            if isinstance(val, str) and val != AUTO:
                raise ParameterError(f"TPInference: {attr} must be True, False or 'auto', got {val!r}")
        if axis is not None and self.reflection != AUTO and bool(self.reflection):
            raise ParameterError("TPInference: planar_axis and reflection=True cannot be combined; choose one "
                                 "(reflection='auto' lets the training data decide a mirror about the axis)")
        fraction(self.gripper_threshold, "gripper_threshold", "TPInference")
        if not isinstance(self.reg_score, str) or self.reg_score not in REG_SCORE_CHOICES:
            raise ParameterError(f"TPInference: reg_score must be one of {REG_SCORE_CHOICES}, got {self.reg_score!r}")
        if self.reg_score == "frames" and (self.reg != AUTO or self.reg_weights is not None
                                           or self.reg_product is not None):
            raise ParameterError("TPInference: reg_score='frames' scores the choice of reg='auto'; give reg='auto' "
                                 "and leave reg_weights and reg_product None")
        lf = self.loo_folds
        if lf is not None and (isinstance(lf, bool) or not isinstance(lf, int | np.integer) or lf < 2):
            raise ParameterError(f"TPInference: loo_folds must be None (every training demonstration) or an integer "
                                 f">= 2, got {lf!r}")
        if self.held_yaw_choice not in HELD_YAW_CHOICES:
            raise ParameterError(f"TPInference: held_yaw_choice must be one of {HELD_YAW_CHOICES}, got "
                                 f"{self.held_yaw_choice!r}")
        if self.align_robot not in ROBOT_ALIGNMENTS:
            raise ParameterError(f"TPInference: align_robot must be None or 'gripper', got {self.align_robot!r}")
        if not isinstance(self.unseen_relations, str) or self.unseen_relations not in UNSEEN_RELATIONS:
            raise ParameterError(f"TPInference: unseen_relations must be one of {UNSEEN_RELATIONS}, got "
                                 f"{self.unseen_relations!r}")
        if not isinstance(self.frame_fit, str) or self.frame_fit not in (*FRAME_FITS, AUTO):
            raise ParameterError(f"TPInference: frame_fit must be 'match' (the thesis), 'likelihood' or 'auto' "
                                 f"(chosen from the training demonstrations), got {self.frame_fit!r}")
        return axis

    def _check_reg(self, dim: int) -> None:
        for attr in ("reg", "reg_weights", "reg_product"):
            val = getattr(self, attr)
            if (val is None and attr != "reg") or val == AUTO:
                continue
            if isinstance(val, bool) or not isinstance(val, int | float | np.integer | np.floating) \
                    or not np.isfinite(val) or val <= 0:
                raise ParameterError(f"TPInference: {attr} (λ of eq 3.1) must be a finite number > 0 in the data's "
                                     f"units squared, or 'auto'{'' if attr == 'reg' else ' or None'}; got {val!r}")
        n_keep = self.n_keep
        if n_keep is not None and (isinstance(n_keep, bool) or not isinstance(n_keep, int | np.integer)
                                   or not 1 <= n_keep <= dim):
            raise ParameterError(f"TPInference: n_keep must be in 1..{dim} or None, got {n_keep!r}")
        if isinstance(self.loo_known, str) or not isinstance(self.loo_known, Sequence | set | frozenset) \
                or not all(isinstance(v, str) for v in self.loo_known):
            raise ParameterError(f"TPInference: loo_known must be a sequence of frame names, got {self.loo_known!r}")

    def _frame_issue_map(self, demos: Sequence[Demonstration], scaling: bool, reflection: bool) -> dict[str, str]:
        issues: dict[str, str] = {}
        for name in dict.fromkeys(self.human_frames):
            for i, d in enumerate(demos):
                why = _similarity_issue(d.frames[name], scaling=scaling, reflection=reflection)
                if why is not None:
                    issues[name] = f"demonstration {i}, frame {name!r}: {why}"
                    break
        return issues

    def _resolve_reg(self, demos: list[Demonstration], axis: int | None,
                     issues: Mapping[str, str]) -> tuple[float, float, RegChoice | None]:
        """(λ of the weights, λ of the product, the search or None): given, or chosen by leave-one-out."""
        w = self.reg if self.reg_weights is None else self.reg_weights
        p = self.reg if self.reg_product is None else self.reg_product
        if w != AUTO and p != AUTO:
            return w, p, None
        choice = choose_reg(
            demos, tuple(self.human_frames), tuple(self.robot_frames),
            weights=None if w == AUTO else float(w), product=None if p == AUTO else float(p),
            shared=self.reg_weights is None and self.reg_product is None,
            known=set(self.loo_known) | set(issues), n_keep=self.n_keep,
            opts=ProcrustesOptions(self.scaling != AUTO and bool(self.scaling),
                                   self.reflection != AUTO and bool(self.reflection), axis),
        )
        return choice.reg_weights, choice.reg_product, choice

    def fit(self, demos: Sequence[Demonstration]) -> TPInference:
        """Learn the human and robot models from the training demonstrations; return self.

        With ``reg="auto"`` (or ``reg_weights`` / ``reg_product``) λ of eq 3.1 is
        first chosen by leave-one-out on these demonstrations (:mod:`tpinfer.reg_rule`);
        then, with ``scaling`` / ``reflection`` ``"auto"``, the Procrustes setting
        (eq 2.3-2.12) by leave-one-out too (:class:`SimilarityChoice`).
        """
        self._check_frame_params()
        demos = as_demo_list(demos)
        names = tuple(dict.fromkeys([*self.human_frames, *self.robot_frames]))
        check_demonstrations(demos, min_count=2, frames=names)
        axis = self._check_params(demos[0].dim)
        self.robot_events_ = None
        if self.align_robot == "gripper":
            demos, self.robot_events_ = align_at_gripper_events(demos)
        held = check_held_yaw(self.held_yaw, self.human_frames, axis)
        self._check_reg(demos[0].dim)
        auto = (self.scaling == AUTO, self.reflection == AUTO)
        scaling = not auto[0] and bool(self.scaling)
        reflection = not auto[1] and bool(self.reflection)
        self.axis_ = axis
        self.held_yaw_ = {}  # the movement-scored choices run without it, the frame score per fold; a refit
        #                      must not inherit the last fit's
        self.frame_relations_ = ()  # likewise: the leave-one-out folds' predictions need none
        issues = self._frame_issue_map(demos, scaling, reflection)
        self.similarity_choice_ = self.frame_fit_choice_ = self.reg_frame_scores_ = None
        self.frame_fit_ = FRAME_FITS[0] if self.frame_fit == AUTO else self.frame_fit
        if self.reg_score == "frames":
            choice = self._choose_reg_by_frames(demos, scaling, reflection)
            reg_w = reg_p = choice.reg_weights
        else:
            reg_w, reg_p, choice = self._resolve_reg(demos, axis, issues)
        if any(auto):
            sim = self._choose_similarity(demos, float(reg_w), float(reg_p), auto)
            scaling, reflection = sim.scaling, sim.reflection
            self.similarity_choice_ = sim
        if self.frame_fit == AUTO and self.reg_score != "frames":
            self.frame_fit_choice_ = self._choose_frame_fit(demos, scaling, reflection, float(reg_w), float(reg_p))
            self.frame_fit_ = self.frame_fit_choice_.frame_fit
        self.held_yaw_choice_ = None
        if held and self.held_yaw_choice == "auto":
            held = self._choose_held_yaw(demos, scaling, reflection, float(reg_w), float(reg_p), held)
        self._fit_fixed(demos, scaling, reflection, float(reg_w), float(reg_p))
        self.reg_choice_ = choice
        self.frame_relations_ = frame_relations(self.robot_model_.frame_names_, [d.frames for d in demos])
        self.relation_authority_ = (relation_authorities(self.robot_model_.frame_names_, self.frame_relations_,
                                                         self.robot_model_.precisions_)
                                    if self.unseen_relations in ("reconcile", "defer") else {})
        self.held_yaw_ = mean_offsets([d.frames for d in demos], held, axis) if held else {}
        return self

    def _choose_held_yaw(self, demos: list[Demonstration], scaling: bool, reflection: bool, reg_w: float,
                         reg_p: float, held: dict[str, str]) -> dict[str, str]:
        """``held`` or nothing (``held_yaw_choice="auto"``): the leave-one-out frame scores of the chosen estimator
        at the chosen λ with the yaw held and inferred, the one-standard-error rule with holding first (it fits
        fewer parameters); ``held_yaw_choice_`` keeps the scores."""
        scores = np.stack([self._frame_scores(demos, scaling, reflection, (self.frame_fit_,), [(reg_w, reg_p)],
                                              held=h)[0, 0] for h in (True, False)])
        i, mean, se = one_se_choice(scores)
        self.held_yaw_choice_ = {"held": i == 0, "scores": scores, "mean": mean, "se": se}
        return held if i == 0 else {}

    def _fit_fixed(self, demos: list[Demonstration], scaling: bool, reflection: bool, reg_w: float,
                   reg_p: float) -> None:
        """The models of §3.2 with every setting resolved (λ of the weights and the product, Procrustes)."""
        frames = [d.frames for d in demos]
        self._fit_static(demos, scaling, reflection)
        self._fit_models(local_points(tuple(self.human_frames), np.stack([d.human for d in demos]), frames),
                         local_points(tuple(self.robot_frames), np.stack([d.robot for d in demos]), frames),
                         reg_w, reg_p)

    def _fit_static(self, demos: list[Demonstration], scaling: bool, reflection: bool) -> None:
        """What a fit learns that does not depend on λ: the gripper schedule, the partial-observation reference
        and priors, the mean duration, the Procrustes settings and the frames they cannot infer."""
        self._fit_static_of(_Stacks.of(self, demos, scaling, reflection, {}), np.arange(len(demos)), scaling,
                            reflection)

    def _fit_static_of(self, st: _Stacks, rest: np.ndarray, scaling: bool, reflection: bool) -> None:
        """:meth:`_fit_static` on the training demonstrations ``rest`` (indices) of the stacks ``st``; with held
        yaws in the stacks, their offsets too (``held_yaw_``)."""
        self.gripper_ = (st.gripper[rest].mean(axis=0) >= float(self.gripper_threshold)).astype(np.float64)
        self.steps_, self.dim_ = st.human.shape[1], st.human.shape[2]
        # partial observation: the phase reference and the start of the frame inference
        self.human_mean_ = st.human[rest].mean(axis=0)
        names = tuple(dict.fromkeys(self.human_frames))
        self.mean_frames_ = {n: mean_frame_of(st.A[n][rest], st.b[n][rest], bool(np.all(st.rotation[n][rest])),
                                              self.axis_) for n in names}
        self.frame_priors_ = {n: Prior.from_arrays(st.b[n][rest], st.yaw[n][rest] if self.axis_ is not None else None)
                              for n in names}
        durs = [st.durations[i] for i in rest]
        self.human_duration_ = None if any(v is None for v in durs) else float(np.mean(durs))
        self.scaling_, self.reflection_ = bool(scaling), bool(reflection)
        self.frame_issues_ = {}
        for name in names:
            why = [(k, st.issues[name][i]) for k, i in enumerate(rest) if st.issues[name][i] is not None]
            if why:
                self.frame_issues_[name] = f"demonstration {why[0][0]}, frame {name!r}: {why[0][1]}"
        if st.held:
            self.held_yaw_ = {n: (ref, circular_mean(rel[rest])) for n, (ref, rel) in st.held.items()}

    def _fit_models(self, human_local: np.ndarray, robot_local: np.ndarray, reg_w: float, reg_p: float,
                    moments: tuple[LocalMoments, LocalMoments] | None = None, robot_weights: bool = True) -> None:
        """The human and robot task-driven models (§3.2) from the demonstrations' local points (F, N, T, D) at
        λ ``reg_w`` (eq 3.2 weights) and ``reg_p`` (the product), from their moments when given; without
        ``robot_weights`` the robot model's eq 3.2 weights are left out (a fold's model, only retrieved from)."""
        human = TaskDrivenModel(self.human_frames, reg=reg_p, n_keep=self.n_keep, reg_weights=reg_w)
        human.fit_local(human_local, None if moments is None else moments[0])
        robot = TaskDrivenModel(self.robot_frames, reg=reg_p, n_keep=self.n_keep, reg_weights=reg_w)
        robot.fit_local(robot_local, None if moments is None else moments[1], weights=robot_weights)
        self.human_model_, self.robot_model_ = human, robot
        self.reg_weights_, self.reg_product_ = float(reg_w), float(reg_p)
        self.reg_ = self.reg_weights_ if self.reg_weights_ == self.reg_product_ else None

    def _choose_similarity(self, demos: list[Demonstration], reg_w: float, reg_p: float,
                           auto: tuple[bool, bool]) -> SimilarityChoice:
        """Scaling / mirror by leave-one-out robot RMSE, the one-standard-error rule (class docstring)."""
        s_opts = (False, True) if auto[0] else (bool(self.scaling),)
        r_opts = (False, True) if auto[1] else (bool(self.reflection),)
        cands = tuple((sc, rf) for rf in r_opts for sc in s_opts)  # simplest first
        scores = np.array([[self._loo_score(demos, k, sc, rf, reg_w, reg_p) for k in range(len(demos))]
                           for sc, rf in cands])
        i, mean, se = one_se_choice(scores)
        return SimilarityChoice(cands[i][0], cands[i][1], cands, scores, mean, se)

    def _frame_scores(self, demos: list[Demonstration], scaling: bool, reflection: bool, cands: Sequence[str],
                      regs: Sequence[tuple[float, float]], local: tuple[np.ndarray, np.ndarray] | None = None,
                      held: bool = True) -> np.ndarray:
        """(C, G, K) leave-one-out frame scores of estimators ``cands`` x ``(λ_weights, λ_product)`` ``regs`` on
        the K folds of :meth:`loo_fold_indices`.

        Each fold is fitted once for all its λ and estimators: the training demonstrations' local points
        (``local``: the human and robot models', computed here when not given) and what a fit learns of each
        demonstration (:class:`_Stacks`) are computed once, a fold's moments
        (:class:`tpinfer.task_driven.LocalMoments`) once, the models of each λ built from them, and every
        estimator predicts from the same fold model and the same alignment (:meth:`_held_out_scores`).
        """
        frames = [d.frames for d in demos]
        if local is None:
            local = (local_points(tuple(self.human_frames), np.stack([d.human for d in demos]), frames),
                     local_points(tuple(self.robot_frames), np.stack([d.robot for d in demos]), frames))
        human_local, robot_local = local
        folds = self.loo_fold_indices(len(demos))
        scores = np.full((len(cands), len(regs), len(folds)), np.inf)
        spec = check_held_yaw(self.held_yaw, self.human_frames, self.axis_) if held else {}
        stacks = _Stacks.of(self, demos, scaling, reflection, spec)
        for j, k in enumerate(folds):
            rest = np.flatnonzero(np.arange(len(demos)) != k)
            base = copy.copy(self)
            base.held_yaw_ = {}
            try:
                base._fit_static_of(stacks, rest, scaling, reflection)
                fold_local = human_local[:, rest], robot_local[:, rest]
                moments = (LocalMoments.of(fold_local[0], self.n_keep), LocalMoments.of(fold_local[1], self.n_keep))
            except TPInferError:
                continue
            for g, (w, p) in enumerate(regs):
                try:
                    base._fit_models(*fold_local, w, p, moments, robot_weights=False)
                except TPInferError:
                    continue
                scores[:, g, j] = base._held_out_scores(demos[k], cands)
        return scores

    def loo_fold_indices(self, n: int) -> np.ndarray:
        """The training demonstrations held out, one a fold, by the leave-one-out choices of ``reg_score="frames"``
        and ``frame_fit="auto"``: all ``n``, or with ``loo_folds`` at most that many, evenly spread."""
        if self.loo_folds is None or n <= self.loo_folds:
            return np.arange(n)
        return np.unique(np.round(np.linspace(0, n - 1, int(self.loo_folds))).astype(int))

    def _held_out_scores(self, held: Demonstration, cands: Sequence[str]) -> np.ndarray:
        """(C,) RMSE of the robot retrieval under frames inferred by each estimator of ``cands`` from ``held``'s human
        movement against the retrieval under its true frames (the fold's error of the frame inference alone); inf
        where the inference fails. The estimators share the alignment (:meth:`match_targets`) and the reference."""
        out = np.full(len(cands), np.inf)
        given = {n: fr for n, fr in held.frames.items()
                 if n in self.robot_frames or n in self.human_frames
                 if n in self.loo_known or n not in self.human_frames}
        try:
            ref = retrieve(self.robot_model_, {n: held.frames[n] for n in self.robot_model_.frame_names_})[0]
            h, known = self._check_human(held.human), self._check_known(given)
            targets, info = self.match_targets(h, known)
        except TPInferError:
            return out
        for i, ff in enumerate(cands):
            self.frame_fit_ = ff
            try:
                frames = self._infer_from(targets, dict(info), known)[0]
                robot = self._retrieve_robot(self._robot_frames(frames, known), [])[0]
            except TPInferError:
                continue
            out[i] = float(np.sqrt(np.mean(np.sum((robot - ref) ** 2, axis=1))))
        return out

    @staticmethod
    def _pick_frame_fit(cands: Sequence[str], scores: np.ndarray) -> tuple[int, np.ndarray, FrameFitChoice]:
        """Each estimator's best λ (lowest mean score; inf if a fold failed), then the estimator at its own λ by
        the one-standard-error rule: (index, best λ index per estimator, the choice)."""
        means = np.where(np.all(np.isfinite(scores), axis=2), scores.mean(axis=2), np.inf)
        tie = TWO_DEMO_TIE if scores.shape[2] == 2 else 0.0  # two folds of one demonstration: the match ties
        best = np.array([lowest_index(row, tie) for row in means], dtype=np.intp)
        at_best = scores[np.arange(len(cands)), best]
        i, mean, se = one_se_choice(at_best)
        return i, best, FrameFitChoice(cands[i], tuple(cands), at_best, mean, se)

    def _choose_reg_by_frames(self, demos: list[Demonstration], scaling: bool, reflection: bool) -> RegChoice:
        """λ (and with ``frame_fit="auto"`` the estimator) by the leave-one-out frame score (``reg_score``).

        Sets ``frame_fit_``, ``frame_fit_choice_`` (with ``"auto"``) and ``reg_frame_scores_``.
        """
        frames = [d.frames for d in demos]
        local = (local_points(tuple(self.human_frames), np.stack([d.human for d in demos]), frames),
                 local_points(tuple(self.robot_frames), np.stack([d.robot for d in demos]), frames))
        scale = local_scale(*local)
        if not (np.isfinite(scale) and scale > 0):
            raise DegenerateInputError(f"TPInference: the training demonstrations do not vary in any frame (mean "
                                       f"local variance {scale:g}); give reg a number")
        grid = tuple(float(c) * scale for c in FRAMES_REG_GRID)
        cands = FRAME_FITS if self.frame_fit == AUTO else (self.frame_fit,)
        scores = self._frame_scores(demos, scaling, reflection, cands, [(lam, lam) for lam in grid], local)
        if not np.any(np.all(np.isfinite(scores), axis=2)):
            raise DegenerateInputError("TPInference: the frame inference failed on a leave-one-out fold for every "
                                       "λ; give reg a number")
        i, best, choice = self._pick_frame_fit(cands, scores)
        if self.frame_fit == AUTO:
            self.frame_fit_choice_ = choice
        self.frame_fit_ = cands[i]
        self.reg_frame_scores_ = scores
        table = np.full((len(grid), len(grid)), np.nan)
        table[np.diag_indices(len(grid))] = np.where(np.all(np.isfinite(scores[i]), axis=1), scores[i].mean(axis=1),
                                                     np.inf)
        lam = grid[int(best[i])]
        return RegChoice(lam, lam, scale, grid, grid, table)

    def _choose_frame_fit(self, demos: list[Demonstration], scaling: bool, reflection: bool, reg_w: float,
                          reg_p: float) -> FrameFitChoice:
        """Match or likelihood by the leave-one-out frame score at a given λ, the one-standard-error rule
        (``frame_fit="auto"`` with ``reg_score="movement"``)."""
        return self._pick_frame_fit(FRAME_FITS, self._frame_scores(demos, scaling, reflection, FRAME_FITS,
                                                                   [(reg_w, reg_p)]))[2]

    def _loo_score(self, demos: list[Demonstration], k: int, scaling: bool, reflection: bool,
                   reg_w: float, reg_p: float, frame_fit: str | None = None,
                   against_true_frames: bool = False) -> float:
        """Robot RMSE of held-out demonstration ``k`` under one Procrustes setting and frame estimator
        (None: ``frame_fit_``; inf if it fails): against its robot movement, or with
        ``against_true_frames`` against the retrieval (eq 3.3-3.6) under its true frames, the error of
        the frame inference alone (the held-out movement's own variability left out), with the
        ``held_yaw`` frames held as in :meth:`predict` (their offsets from the other folds)."""
        held = demos[k]
        clone = copy.copy(self)
        if frame_fit is not None:
            clone.frame_fit_ = frame_fit
        given = {n: fr for n, fr in held.frames.items()
                 if n in self.robot_frames or n in self.human_frames
                 if n in self.loo_known or n not in self.human_frames}
        rest = demos[:k] + demos[k + 1:]
        try:
            clone._fit_fixed(rest, scaling, reflection, reg_w, reg_p)
            spec = check_held_yaw(self.held_yaw, self.human_frames, self.axis_) if against_true_frames else {}
            clone.held_yaw_ = mean_offsets([d.frames for d in rest], spec, self.axis_) if spec else {}
            pred = clone.predict(held.human, given)
            ref = held.robot if not against_true_frames else \
                retrieve(clone.robot_model_, {n: held.frames[n] for n in clone.robot_model_.frame_names_})[0]
        except TPInferError:
            return float("inf")
        return float(np.sqrt(np.mean(np.sum((pred.robot - ref) ** 2, axis=1))))

    # -------------------------------------------------------------- predict
    def _require_fitted(self) -> None:
        if not hasattr(self, "robot_model_"):
            raise NotFittedError("TPInference: call fit(demos) before infer_frames/predict")

    def _check_human(self, human) -> np.ndarray:
        return observation(human, "TPInference: human", self.steps_, self.dim_)

    def _check_known(self, known_frames) -> dict[str, Frame]:
        if optional_mapping(known_frames, "known_frames", "TPInference") is None:
            return {}
        out = {}
        for name, fr in known_frames.items():
            if not isinstance(fr, Frame):
                raise ShapeError(
                    f"TPInference: known_frames[{name!r}] must be a tpinfer.Frame, got {type(fr).__name__}"
                )
            if fr.dim != self.dim_:
                raise ShapeError(f"TPInference: known_frames[{name!r}] has D = {fr.dim}, the model D = {self.dim_}")
            out[str(name)] = fr
        return out

    def match_targets(self, human: np.ndarray, known: dict[str, Frame],
                      partial: PartialObservation | None = None) -> tuple[np.ndarray, dict]:
        """The world points matched to the model's first m steps, and extra info.

        Here ``human`` itself, {}: (T, D) for a full observation; for a ``partial`` one the
        prefix already resampled onto the first :func:`prefix_steps` steps.
        """
        return human, {}

    def match_frame(self, f: int, target: np.ndarray) -> tuple[ProcrustesResult, dict]:
        """Human-model frame ``f`` matched to ``target`` (m, D) by weighted Procrustes (§3.3, eq 2.2-2.12).

        The model's eq 3.2 weighted local means of the first m steps (m = T for a full
        observation) are the source, their step weights the weights. Returns the fit and
        extra info (here {}).
        """
        model = self.human_model_
        m = target.shape[0]
        res = similarity_fit(model.weighted_means_[f][:m], target, model.step_weights_[f][:m],
                             scaling=self.scaling_, reflection=self.reflection_, axis=self.axis_)
        return res, {}

    def _infer(self, h: np.ndarray, known: dict[str, Frame], partial: PartialObservation | None = None
               ) -> tuple[dict[str, Frame], dict[str, float], dict[str, dict], dict]:
        """(frames, residuals, frame quality, extra info) of ``h``."""
        return self._infer_from(*self.match_targets(h, known, partial), known, partial)

    def _infer_from(self, targets: np.ndarray, info: dict, known: dict[str, Frame],
                    partial: PartialObservation | None = None
                    ) -> tuple[dict[str, Frame], dict[str, float], dict[str, dict], dict]:
        """:meth:`_infer` from the points :meth:`match_targets` gave and its ``info`` (extended in place)."""
        if partial is not None or self.frame_fit_ == "likelihood":
            out = self._infer_partial(targets, known, info, "partial" if partial is not None else "likelihood")
        else:
            out = self._infer_match(targets, known, info)
        if getattr(self, "held_yaw_", None):  # absent in the leave-one-out clones of fit, which run without it
            model = self.human_model_
            held = hold(out[0], known, targets, model.frame_names_, model.means_, model.precisions_,
                        self.held_yaw_, self.axis_, self.frame_priors_)
            if held:
                out[3]["held_yaw"] = held
        return out

    def _infer_match(self, targets: np.ndarray, known: dict[str, Frame], info: dict
                     ) -> tuple[dict[str, Frame], dict[str, float], dict[str, dict], dict]:
        """The thesis' match (§3.3) of every unknown frame to ``targets`` (:meth:`match_frame`)."""
        frames: dict[str, Frame] = {}
        residuals: dict[str, float] = {}
        quality: dict[str, dict] = {}
        mirror = self.reflection_ or self.reflection == AUTO
        for f, name in enumerate(self.human_model_.frame_names_):
            if name in known:
                frames[name] = known[name]
                continue
            if name in self.frame_issues_:
                raise NotARotationError(
                    f"TPInference: cannot infer frame {name!r}: {self.frame_issues_[name]}; "
                    f"or give it in known_frames"
                )
            try:
                res, more = self.match_frame(f, targets)
            except (DegenerateInputError, NonFiniteError) as exc:
                raise type(exc)(f"TPInference: inferring frame {name!r}: {exc}") from None
            frames[name] = Frame(res.scale * res.A, res.b)
            residuals[name] = res.residual
            quality[name] = frame_quality(res, reflection=mirror)
            if more:
                info.setdefault("frames", {})[name] = more
        return frames, residuals, quality, info

    def partial_frames(self, target: np.ndarray, known: dict[str, Frame]
                       ) -> tuple[dict[str, Frame], dict[str, ProcrustesResult], PartialTrace]:
        """The human model's frames from ``target`` (m, D), the first m steps of a movement
        (:func:`tpinfer.tp_partial.infer_partial_frames`, from the training mean frames and from
        the thesis' match of those steps; the result of lower cost)."""
        model = self.human_model_
        unknown = [n for n in model.frame_names_ if n not in known]
        for name in unknown:
            if name in self.frame_issues_:
                raise NotARotationError(f"TPInference: cannot infer frame {name!r}: {self.frame_issues_[name]}; "
                                        f"or give it in known_frames")
        starts = [{n: known.get(n, self.mean_frames_[n]) for n in model.frame_names_}]
        if self.axis_ is None or self.scaling_ or self.reflection_:  # a local search: a second start,
            try:  # the thesis' match of the observed steps (the planar yaw search is global and needs none)
                matched = {n: TPInference.match_frame(self, f, target)[0]
                           for f, n in enumerate(model.frame_names_) if n in unknown}
                starts.append({**starts[0], **{n: Frame(r.scale * r.A, r.b) for n, r in matched.items()}})
            except (DegenerateInputError, NonFiniteError, SingularFrameError):
                pass
        best = None
        for start in starts:
            try:
                out = infer_partial_frames(model.frame_names_, model.means_, model.precisions_, target, start,
                                           unknown, scaling=self.scaling_, reflection=self.reflection_,
                                           axis=self.axis_, priors=self.frame_priors_)
            except (DegenerateInputError, NonFiniteError, SingularFrameError) as exc:
                raise type(exc)(f"TPInference: inferring frames from a partial movement: {exc}") from None
            if best is None or out[2].cost < best[2].cost:
                best = out
        return best

    def _infer_partial(self, target: np.ndarray, known: dict[str, Frame], info: dict, key: str = "partial"
                       ) -> tuple[dict[str, Frame], dict[str, float], dict[str, dict], dict]:
        """The frames of the likelihood (:meth:`partial_frames`); its trace under ``info[key]``."""
        frames, fits, trace = self.partial_frames(target, known)
        mirror = self.reflection_ or self.reflection == AUTO
        residuals = {n: res.residual for n, res in fits.items()}
        quality = {n: frame_quality(res, reflection=mirror) for n, res in fits.items()}
        info[key] = trace.as_info()
        return frames, residuals, quality, info

    def infer_frames(self, human, known_frames: Mapping[str, Frame] | None = None) -> dict[str, Frame]:
        """The human model's frames for a new human movement (§3.3).

        Args:
            human: (T, D) new human movement, in [m], on the training's T steps.
            known_frames: frames that are known and not inferred.
        Returns:
            ``{name: Frame}`` for every human-model frame (given ones passed through).
        """
        self._require_fitted()
        h = self._check_human(human)
        return self._infer(h, self._check_known(known_frames))[0]

    def predict(self, human, known_frames: Mapping[str, Frame] | None = None, *,
                phase: float | str | None = None, sample_dt: float | None = None) -> Prediction:
        """Infer the frames of ``human`` and retrieve the robot's movement (§3.3-3.4).

        Args:
            human: (T, D) the whole new human movement on the training's T steps, in [m]; with
                ``phase`` given, (n, D) its first part (n >= 2 samples, any rate).
            known_frames: frames that are known and not inferred.
            phase: None for a whole movement; the fraction in (0, 1] of the movement the
                first part covers, or ``"auto"`` to estimate it (:meth:`estimate_phase`).
            sample_dt: the period of a partial movement's samples in [s] (the phase estimate
                then compares velocities too).
        Returns:
            :class:`Prediction` with ``robot`` (T, D), ``robot_cov`` (T, D, D),
            ``frames`` (every frame used: the human model's, inferred or given,
            and the robot model's), ``gripper``, ``frame_quality``
            (``{frame: {"sv_ratio", "residual_m", "ambiguous"}}`` of every inferred frame,
            :func:`tpinfer.procrustes.frame_quality`) and ``info``:
            ``{"residuals": {frame: weighted MSE [m²]}, "inferred": (names...),
            "frame_relations": [...]}`` (for every pair of the robot model's frames, how far
            their relative pose departs from training and whether training ever showed such a
            departure, ``"unseen"``: :meth:`tpinfer.frame_relations.FrameRelation.departure`;
            ``"inferred"``: one of the two was inferred, so the departure may be its error) and
            what :meth:`match_targets` / :meth:`match_frame` add; for a partial movement
            also ``"phase"`` (used), ``"phase_estimated"``, ``"n_observed"``, ``"matched_steps"``
            and ``"human"`` (T, D), the whole human movement retrieved under the frames.
        """
        self._require_fitted()
        known = self._check_known(known_frames)
        partial = None
        if phase is None:
            h = self._check_human(human)
        else:
            partial = self._observe_partial(human, phase, sample_dt)
            h = resample_checked(partial.points, prefix_steps(partial.phase, self.steps_))
        frames, residuals, quality, extra = self._infer(h, known, partial)
        frames = self._robot_frames(frames, known)
        relations = departures(getattr(self, "frame_relations_", ()), frames)
        for rel in relations:  # an inferred frame's departure may be the inference's error, not the setup's
            rel["inferred"] = any(n in residuals for n in rel["frames"])
        mean, cov, reconciled = self._retrieve_robot(frames, relations)
        info = {"residuals": residuals, "inferred": tuple(residuals), **extra, "frame_relations": relations}
        if reconciled:
            info["reconciled"] = reconciled
        if partial is not None:
            info.setdefault("phase", partial.phase)
            info.setdefault("matched_steps", h.shape[0])
            info.update(phase_estimated=partial.estimated, n_observed=int(partial.points.shape[0]),
                        human=retrieve(self.human_model_, frames)[0])
        return Prediction(robot=mean, robot_cov=cov, frames=frames, gripper=self.gripper_.copy(), info=info,
                          frame_quality=quality)

    def _robot_frames(self, frames: dict[str, Frame], known: dict[str, Frame]) -> dict[str, Frame]:
        """``frames`` (the human model's, changed in place) with the robot model's other frames from ``known``."""
        for name in self.robot_model_.frame_names_:
            if name in frames:
                continue
            if name not in known:
                raise UnknownFrameError(
                    f"TPInference: the robot model's frame {name!r} is not in the human model "
                    f"{list(self.human_model_.frame_names_)} and so cannot be inferred; pass it in "
                    f"known_frames={{{name!r}: Frame(A, b)}}"
                )
            frames[name] = known[name]
        return frames

    def _retrieve_robot(self, frames: dict[str, Frame], relations: list[dict]
                        ) -> tuple[np.ndarray, np.ndarray, list[tuple[str, str]]]:
        """The robot retrieval (eq 3.3-3.6), with ``unseen_relations="reconcile"`` the unseen pairs of
        rotation frames reconciled (:mod:`tpinfer.reconcile`); and the pairs reconciled."""
        unseen = [tuple(r["frames"]) for r in relations if r["unseen"]]
        mode = getattr(self, "unseen_relations", "product")  # (a subclass may not set it)
        if mode == "defer" and unseen:
            model = self.robot_model_
            precisions = deferred_precisions(model.frame_names_, model.precisions_, unseen, self.relation_authority_)
            return *retrieve_arrays(model.frame_names_, model.means_, precisions, frames), unseen
        if mode == "reconcile" and unseen:
            model = self.robot_model_
            rotation = {n: frames[n].is_rotation() for n in model.frame_names_}
            unseen = [p for p in unseen if rotation[p[0]] and rotation[p[1]]]
            if unseen:
                A, b = reconciled_frames(model.frame_names_, frames, self.frame_relations_, unseen,
                                         self.relation_authority_)
                return *retrieve_per_step(model.means_, model.precisions_, A, b, all(rotation.values())), unseen
        return *retrieve(self.robot_model_, frames), []

    def _observe_partial(self, human, phase, sample_dt) -> PartialObservation:
        """The checked first part of a movement and its phase (given or estimated)."""
        return PartialObservation(*partial_observation(human, phase, sample_dt, self.human_mean_,
                                                       self.human_duration_, "TPInference.predict"))

    def estimate_phase(self, human_partial, *, sample_dt: float | None = None) -> float:
        """Fraction of the movement covered by ``human_partial`` (n, D), by open-end DTW (§4.2.2).

        The reference is the training demonstrations' mean human movement (``human_mean_``);
        with ``sample_dt`` [s] and known training durations the DTW compares positions and
        velocities (:func:`tpinfer.phase.estimate_phase_with`).
        """
        self._require_fitted()
        y = as_trajectory(human_partial, "TPInference.estimate_phase: human", dims=(self.dim_,), min_steps=2)
        dt = None if sample_dt is None else positive_number(sample_dt, "sample_dt", "TPInference.estimate_phase")
        return estimate_phase_with(y, self.human_mean_, dt, self.human_duration_)


__all__ = ["AUTO", "FRAMES_REG_GRID", "FRAME_FITS", "REG_SCORE_CHOICES", "UNSEEN_RELATIONS", "FrameFitChoice",
           "PartialObservation", "SimilarityChoice", "TPInference", "one_se_choice", "prefix_steps", "retrieve"]
