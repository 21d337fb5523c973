"""Choosing λ of eq 3.1 from the training demonstrations: leave-one-out over a grid relative to the data.

The thesis fixes λ = 1e-3 m² (eq 3.1) for data in metres. A fixed number has
units: it is a 3.2 cm standard-deviation floor in metres, but 0.03 px in pixel
data, and a value tuned on the episodes a method is scored on is tuning on test
data. :func:`choose_reg` picks λ inside ``fit`` from the training set only:

- **Scale.** ``s²`` is the mean per-step variance of the training
  demonstrations seen from the models' local frames: for every model (human,
  robot), frame f, step t and coordinate d the sample variance (N - 1) of the
  local points ``A_f⁻¹ (x_{n,t} - b_f)`` over the N demonstrations, averaged
  over all of them. It has the data's units squared ([m²] for metres, [px²]
  for pixels).
- **Grid.** ``λ = c · s²`` for ``c`` in :data:`REG_GRID` (1e-4 ... 1, half a
  decade apart), so the candidates scale with the data.
- **Score.** Leave-one-out on the training set: for every demonstration k the
  models are fitted on the other N - 1, the held-out human movement's frames
  are inferred by the weighted Procrustes of §3.3 (the frames named in
  ``known`` and those the human model cannot infer are taken from the held-out
  demonstration, as the protocol gives the seats), the robot's movement is
  retrieved by eq 3.3-3.6, and scored by its RMSE against the held-out robot
  movement. The score of a candidate is the mean RMSE over the N folds; the
  lowest wins (the smaller λ on a tie). With N = 2 a fold's models hold one
  demonstration, whose covariances are ``λ I`` (eq 3.1 of a zero raw
  covariance): the rule is defined from two demonstrations on, but every λ
  then scores the same (:data:`TWO_DEMO_TIE`), so it gives the smallest.

λ enters two places: the covariances behind the eq 3.2 weights (which points
the frame inference matches) and the covariances fused by the product of
Gaussians (eq 3.5-3.6). :func:`choose_reg` searches one shared λ (``shared``)
or each of the two over the grid (a full grid when both are searched) with the
other fixed.

Cost: the local points, means and eigen-decompositions of the raw covariances
are computed once per fold; each candidate then only rescales eigenvalues, so
a 9-point grid on 9 demonstrations of 200 steps costs tens of milliseconds.
The weights and precisions are the same numbers as :class:`TaskDrivenModel`'s
(eq 3.1 as ``V (E + λI) Vᵀ``), up to rounding.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from tpinfer.demonstration import Demonstration
from tpinfer.errors import DegenerateInputError, InsufficientDataError, TPInferError
from tpinfer.frames import Frame
from tpinfer.procrustes import procrustes_normalized
from tpinfer.retrieval import retrieve_arrays
from tpinfer.task_driven import local_points

#: Candidate factors c of λ = c · s² (1e-4 ... 1, half a decade apart).
REG_GRID: tuple[float, ...] = tuple(float(c) for c in np.logspace(-4.0, 0.0, 9))
#: Relative tolerance within which leave-one-out scores of two training demonstrations count as tied. Each fold
#: then fits one demonstration, whose covariances are all ``λ I`` (eq 3.1 of a zero raw covariance): the eq 3.2
#: weights are uniform and the product of Gaussians an equal-weight average whatever λ, so under the match every
#: λ scores the same number up to rounding (about 1e-16 relative), and rounding must not pick λ. With three or
#: more demonstrations scores are compared exactly (tolerance 0).
TWO_DEMO_TIE = 1e-9


def lowest_index(values: np.ndarray, rel_tol: float = 0.0) -> int:
    """Flat index of the first finite value within ``rel_tol · |lowest|`` of the lowest finite value
    (NaN and inf skipped; 0 if none is finite). With ``rel_tol = 0`` it is ``nanargmin``'s first minimum."""
    flat = np.asarray(values, dtype=np.float64).ravel()
    finite = np.isfinite(flat)
    if not np.any(finite):
        return 0
    low = float(np.min(flat[finite]))
    return int(np.flatnonzero(finite & (flat <= low + rel_tol * abs(low)))[0])


@dataclass(frozen=True)
class RegChoice:
    """The outcome of :func:`choose_reg`.

    Attributes:
        reg_weights: λ of the eq 3.2 weights, in the data's units squared.
        reg_product: λ of the fused covariances (eq 3.5-3.6), same units.
        scale: ``s²``, the mean per-step local variance of the training data.
        weights_grid: the λ candidates of the weights (one value when fixed).
        product_grid: the λ candidates of the product (one value when fixed).
        scores: (len(weights_grid), len(product_grid)) mean leave-one-out robot
            RMSE, in the data's units (inf where a fold failed; NaN off the
            diagonal of a shared search).
    """

    reg_weights: float
    reg_product: float
    scale: float
    weights_grid: tuple[float, ...]
    product_grid: tuple[float, ...]
    scores: np.ndarray


@dataclass(frozen=True)
class ProcrustesOptions:
    """How the frames are inferred (the :class:`tpinfer.TPInference` settings)."""

    scaling: bool = False
    reflection: bool = False
    axis: int | None = None


@dataclass(frozen=True)
class _Eig:
    """Per-frame, per-step statistics of one model on one fold (eq 3.1 before λ is added)."""

    local: np.ndarray  # (F, N, T, D) the fold's local points
    means: np.ndarray  # (F, T, D)
    evals: np.ndarray  # (F, T, D) raw covariance eigenvalues, clipped at 0, n_keep applied
    evecs: np.ndarray  # (F, T, D, D) columns are eigenvectors
    proj: np.ndarray  # (F, N, T, D) the points' deviations from the mean in the eigenbasis


def local_scale(*locals_: np.ndarray) -> float:
    """``s²``: the mean over models, frames, steps and coordinates of the sample variance (N - 1)
    of the local points over the demonstrations; each array is (F, N, T, D)."""
    return float(np.mean(np.concatenate([loc.var(axis=1, ddof=1).reshape(-1) for loc in locals_])))


def _eig(local: np.ndarray, n_keep: int | None) -> _Eig:
    """Means and eigen-decomposed raw covariances of local points (F, N, T, D), as eq 3.1 does."""
    N, D = local.shape[1], local.shape[3]
    means = local.mean(axis=1)
    diff = local - means[:, None]
    raw = np.einsum("fntd,fnte->ftde", diff, diff) / max(N - 1, 1)  # one demonstration: zero (eq 3.1: λI)
    evals, evecs = np.linalg.eigh(0.5 * (raw + np.swapaxes(raw, -1, -2)))
    evals = np.clip(evals, 0.0, None)
    if n_keep is not None and n_keep < D:
        evals[..., : D - n_keep] = 0.0
    proj = np.einsum("ftde,fntd->fnte", evecs, diff)
    return _Eig(local, means, evals, evecs, proj)


def _weighted_means(st: _Eig, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq 3.2 weights under ``N(μ_t, V (E + λI) Vᵀ)`` (eq 3.1), normalised over the N·T points of a frame.

    Returns:
        step weights (F, T) and the weighted local means (F, T, D) the frame inference matches.
    """
    F, N, T, D = st.proj.shape
    ev = st.evals + lam  # (F, T, D)
    maha = np.sum(st.proj**2 / ev[:, None], axis=-1)  # (F, N, T)
    logp = -0.5 * (maha + np.sum(np.log(ev), axis=-1)[:, None] + D * np.log(2.0 * np.pi))
    flat = logp.reshape(F, -1)
    w = np.exp(flat - flat.max(axis=1, keepdims=True))
    w = (w / w.sum(axis=1, keepdims=True)).reshape(F, N, T)
    step_w = w.sum(axis=1)
    wmeans = np.einsum("fnt,fntd->ftd", w, st.local) / np.maximum(step_w, np.finfo(float).tiny)[..., None]
    return step_w, wmeans


def _precisions(st: _Eig, lam: float) -> np.ndarray:
    """``(V (E + λI) Vᵀ)⁻¹ = V (E + λI)⁻¹ Vᵀ`` (eq 3.1 inverted), (F, T, D, D)."""
    return (st.evecs / (st.evals + lam)[..., None, :]) @ np.swapaxes(st.evecs, -1, -2)


def _infer(st: _Eig, lam: float, names: Sequence[str], human: np.ndarray, given: dict[str, Frame],
           opts: ProcrustesOptions) -> dict[str, Frame] | None:
    """The held-out demonstration's frames by the weighted Procrustes of §3.3 (None if it fails)."""
    step_w, wmeans = _weighted_means(st, lam)
    frames = dict(given)
    for f, name in enumerate(names):
        if name in given:
            continue
        try:
            res = procrustes_normalized(wmeans[f], human, step_w[f], scaling=opts.scaling,
                                        reflection=opts.reflection, axis=opts.axis)
            frames[name] = Frame(res.scale * res.A, res.b)
        except TPInferError:
            return None
    return frames


def _fold_scores(k: int, loc_h: np.ndarray, loc_r: np.ndarray, held: Demonstration, names: tuple[tuple, tuple],
                 grids: tuple[tuple, tuple], given_names: Collection[str], opts: ProcrustesOptions,
                 n_keep: int | None, shared: bool) -> np.ndarray:
    """Robot RMSE of held-out demonstration ``k`` for every (λ_weights, λ_product) candidate."""
    keep = np.arange(loc_h.shape[1]) != k
    st_h, st_r = _eig(loc_h[:, keep], n_keep), _eig(loc_r[:, keep], n_keep)
    names_h, names_r = names
    given = {n: held.frames[n] for n in dict.fromkeys([*names_h, *names_r])
             if n in held.frames and (n in given_names or n not in names_h)}
    grid_w, grid_p = grids
    out = np.full((len(grid_w), len(grid_p)), np.nan)
    for i, lw in enumerate(grid_w):
        frames = _infer(st_h, lw, names_h, held.human, given, opts)
        for j in ([i] if shared else range(len(grid_p))):
            if frames is None:
                out[i, j] = np.inf
                continue
            mean, _ = retrieve_arrays(names_r, st_r.means, _precisions(st_r, grid_p[j]), frames)
            out[i, j] = float(np.sqrt(np.mean(np.sum((mean - held.robot) ** 2, axis=1))))
    return out


def choose_reg(demos: Sequence[Demonstration], human_frames: Sequence[str], robot_frames: Sequence[str], *,
               weights: float | None = None, product: float | None = None, shared: bool = True,
               known: Collection[str] = (),
               opts: ProcrustesOptions = ProcrustesOptions(), n_keep: int | None = None,
               grid: Sequence[float] = REG_GRID) -> RegChoice:
    """λ of eq 3.1 by leave-one-out on the training demonstrations (module docstring).

    Args:
        demos: the N >= 2 training demonstrations (validated by the caller); with N = 2 each fold
            fits on the one other demonstration (its covariances ``λ I``, eq 3.1).
        human_frames, robot_frames: the frames of the human and robot models.
        weights: a fixed λ of the eq 3.2 weights, or None to search it.
        product: a fixed λ of the product of Gaussians (eq 3.5-3.6), or None to search it.
        shared: with both None, search one λ for both uses (the thesis uses one λ);
            False: a full grid over the two.
        known: frame names taken from the held-out demonstration instead of inferred
            (the protocol's seats, and frames that cannot be inferred).
        opts: the Procrustes settings of the frame inference.
        n_keep: eq 3.1's kept eigen-components (None: all).
        grid: the factors c of λ = c · s².
    Returns:
        :class:`RegChoice`.
    """
    N = len(demos)
    if N < 2:
        raise InsufficientDataError(f"choosing λ by leave-one-out needs at least 2 training demonstrations, got {N}; "
                                    "give reg a number")
    names = (tuple(human_frames), tuple(robot_frames))
    frames = [d.frames for d in demos]
    loc_h = local_points(names[0], np.stack([d.human for d in demos]), frames)
    loc_r = local_points(names[1], np.stack([d.robot for d in demos]), frames)
    scale = local_scale(loc_h, loc_r)
    if not (np.isfinite(scale) and scale > 0):
        raise DegenerateInputError("choosing λ: the training demonstrations do not vary in any frame "
                                   f"(mean local variance {scale:g}); give reg a number")
    cands = tuple(float(c) * scale for c in grid)
    grids = (cands if weights is None else (float(weights),), cands if product is None else (float(product),))
    shared = bool(shared) and weights is None and product is None
    scores = np.mean([_fold_scores(k, loc_h, loc_r, demos[k], names, grids, known, opts, n_keep, shared)
                      for k in range(N)], axis=0)
    if not np.any(np.isfinite(scores)):
        raise DegenerateInputError("choosing λ: the frame inference failed on every leave-one-out fold; "
                                   "give reg a number")
    i, j = np.unravel_index(lowest_index(scores, TWO_DEMO_TIE if N == 2 else 0.0), scores.shape)
    return RegChoice(grids[0][i], grids[1][j], scale, grids[0], grids[1], scores)


__all__ = ["REG_GRID", "TWO_DEMO_TIE", "ProcrustesOptions", "RegChoice", "choose_reg", "local_scale", "lowest_index"]
