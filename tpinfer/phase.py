"""Phase estimation of a partially observed movement with open-end DTW (thesis §4.2.2).

Given the first part of a human movement (any number of samples, any speed)
and a reference of the full movement (the model's human mean, T steps on
normalised time), dynamic time warping aligns the observed part to a *prefix*
of the reference: the whole observation must be matched, the reference may end
anywhere (open-end DTW). The reference step ``j*`` where the cheapest
alignment ends gives the phase ``j* / (T - 1)`` reached by the observation,
i.e. the fraction of the full movement that was observed.

Limits (measured with ``studies/promp_check/promp_accuracy.py``): DTW on positions can
only place an observation where the movement moves. A human-like
(minimum-jerk) movement covers less than 1 % of its amplitude in its last
10 % of time, so beyond about 80 % observed the phase is poorly determined
(held-out median error ~0.04 at 70 %, ~0.1 at 90 %; ~0.01-0.02 up to 50 %), and
a held-out movement that ends short of the mean is matched to an earlier phase.
On time-scaled copies of the reference itself the estimate is exact to a sample.

Late in the movement (:func:`dtw_prefix_costs_with_velocity`): when the
observation's sample period and the movement's typical duration are known,
each sample is compared by position *and* velocity (in [m/s], weighted by
:data:`VELOCITY_WEIGHT_S`). The velocity profile does not depend on where the
movement ends, and it tells "still moving" from "stopped", which positions
cannot do in the slow end. Held-out generated demonstrations (Test 2,
cuppile, drink and tower, 5 positions, 135 prefixes per fraction sampled at
100 Hz; median / 90th percentile of |phase error|), positions only ->
positions and velocity: cuppile 0.9 observed 0.071 / 0.280 -> 0.026 / 0.041,
1.0 observed 0.156 / 0.380 -> 0.045 / 0.060; tower 0.9 0.045 / 0.129 ->
0.011 / 0.038; drink 0.9 0.010 / 0.016 -> 0.035 / 0.041 (tests/test_phase_late.py).

The open end is the last row of the accumulated cost matrix: computed by the compiled kernel
(:mod:`tpinfer.kernels`, two rows at a time) or, without it, read off the matrix of the maintained C
implementation of ``dtaidistance`` (``dtw_ndim.warping_paths``); the two agree to the last bit on
the tests' inputs (tests/test_kernels.py).
"""

from __future__ import annotations

import numpy as np
from dtaidistance import dtw_ndim

from tpinfer import kernels
from tpinfer._validate import as_trajectory, positive_number
from tpinfer.errors import ParameterError, ShapeError


def dtw_prefix_costs(partial: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Open-end DTW cost of matching all of ``partial`` to each prefix of ``reference``.

    Args:
        partial: (n, D) observed part of a movement, in [m].
        reference: (T, D) full reference movement, in [m].
    Returns:
        (T,) costs; entry ``j`` is the DTW distance (root of the accumulated
        squared Euclidean distances, in [m]) between ``partial`` and
        ``reference[: j + 1]``.
    """
    partial, reference = _checked_pair(partial, reference)
    return _last_row(partial, reference)


def _last_row(partial: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The open end of the accumulated DTW cost matrix (the root of each accumulated squared distance): compiled
    when the kernels are (:mod:`tpinfer.kernels`), else the last row of ``dtaidistance``'s matrix."""
    if kernels.compiled is not None:
        out = np.empty(reference.shape[0])
        kernels.compiled.dtw_last_row(np.ascontiguousarray(partial), np.ascontiguousarray(reference),
                                      partial.shape[1], out)
        return np.sqrt(out, out=out)
    _, paths = dtw_ndim.warping_paths(np.ascontiguousarray(partial), np.ascontiguousarray(reference), use_c=True)
    return np.asarray(paths[-1, 1:], dtype=np.float64)


def _checked_pair(partial: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The partial and the reference movement as (n, D) / (T, D) arrays of the same D."""
    partial = as_trajectory(partial, "partial movement", min_steps=2)
    reference = as_trajectory(reference, "reference movement", min_steps=2)
    if partial.shape[1] != reference.shape[1]:
        raise ShapeError(
            f"phase estimation: the partial movement has D = {partial.shape[1]} but the reference "
            f"has D = {reference.shape[1]}"
        )
    return partial, reference


#: Weight of the velocity against the position in the DTW distance, in [s] (1 m/s counts as 1 m).
VELOCITY_WEIGHT_S = 1.0


def _with_velocity(points: np.ndarray, dt: float, weight: float) -> np.ndarray:
    """(n, 2D) positions and ``weight``-scaled velocities (central differences, in [m/s]: ``numpy.gradient``'s
    numbers for a uniform spacing, first-order at the ends, written out)."""
    n, D = points.shape
    out = np.empty((n, 2 * D))
    out[:, :D] = points
    vel = out[:, D:]
    np.subtract(points[2:], points[:-2], out=vel[1:-1])
    vel[1:-1] /= 2.0 * dt
    vel[0] = (points[1] - points[0]) / dt
    vel[-1] = (points[-1] - points[-2]) / dt
    vel *= weight
    return out


def dtw_prefix_costs_with_velocity(partial: np.ndarray, reference: np.ndarray, partial_dt: float,
                                   reference_dt: float, weight: float = VELOCITY_WEIGHT_S) -> np.ndarray:
    """Open-end DTW costs like :func:`dtw_prefix_costs`, on positions and velocities.

    Args:
        partial: (n, D) observed part of a movement, sampled every ``partial_dt`` [s], in [m].
        reference: (T, D) full reference movement, sampled every ``reference_dt`` [s]
            (its typical duration over T - 1), in [m].
        weight: velocity weight, in [s] (:data:`VELOCITY_WEIGHT_S`).
    Returns:
        (T,) costs (root of accumulated squared distances of [position, weight * velocity]).
    """
    partial, reference = _checked_pair(partial, reference)
    if not (np.isfinite(partial_dt) and partial_dt > 0 and np.isfinite(reference_dt) and reference_dt > 0):
        raise ShapeError(f"phase estimation: sample periods must be > 0 s, got {partial_dt}, {reference_dt}")
    if kernels.compiled is not None:  # the velocities too in C (the same central differences)
        out = np.empty(reference.shape[0])
        kernels.compiled.dtw_last_row(np.ascontiguousarray(partial), np.ascontiguousarray(reference), partial.shape[1],
                                      out, float(partial_dt), float(reference_dt), float(weight))
        return np.sqrt(out, out=out)
    return _last_row(_with_velocity(partial, partial_dt, weight), _with_velocity(reference, reference_dt, weight))


def estimate_phase(partial: np.ndarray, reference: np.ndarray) -> float:
    """Fraction of the full movement covered by ``partial``, in (0, 1] (§4.2.2).

    Args:
        partial: (n, D) first part of a movement, n >= 2 samples, in [m].
        reference: (T, D) mean of the full movement on normalised time, in [m].
    Returns:
        The phase ``j* / (T - 1)`` of the reference step where the cheapest
        open-end alignment ends, at least ``1 / (T - 1)``.
    """
    costs = dtw_prefix_costs(partial, reference)
    j = int(np.argmin(costs))
    T = costs.shape[0]
    return max(j, 1) / (T - 1)


def prefix_steps(phase: float, steps: int) -> int:
    """How many of a model's ``steps`` steps a movement observed up to ``phase`` covers (at least 2)."""
    return max(2, min(steps, int(round(phase * (steps - 1))) + 1))


def estimate_phase_with(partial: np.ndarray, reference: np.ndarray, sample_dt: float | None,
                        duration: float | None) -> float:
    """:func:`estimate_phase` on positions and, when ``sample_dt`` [s] and the reference's typical
    ``duration`` [s] are known, velocities (:func:`dtw_prefix_costs_with_velocity`)."""
    T = reference.shape[0]
    if sample_dt is None or duration is None:
        costs = dtw_prefix_costs(partial, reference)
    else:
        costs = dtw_prefix_costs_with_velocity(partial, reference, sample_dt, duration / (T - 1))
    return max(int(np.argmin(costs)), 1) / (T - 1)


def phase_estimate(partial: np.ndarray, reference: np.ndarray, sample_dt: float | None, duration: float | None
                   ) -> float:
    """:func:`estimate_phase_with` of inputs already checked (finite float64 (n, D) and (T, D), n, T >= 2, the
    period and duration > 0 or None): a model's own reference, an observation it checked. The same number."""
    if kernels.compiled is None:
        return estimate_phase_with(partial, reference, sample_dt, duration)
    T = reference.shape[0]
    out = np.empty(T)
    if sample_dt is None or duration is None:
        kernels.compiled.dtw_last_row(np.ascontiguousarray(partial), np.ascontiguousarray(reference), partial.shape[1],
                                      out)
    else:
        kernels.compiled.dtw_last_row(np.ascontiguousarray(partial), np.ascontiguousarray(reference), partial.shape[1],
                                      out, float(sample_dt), float(duration / (T - 1)), VELOCITY_WEIGHT_S)
    return max(int(np.argmin(np.sqrt(out, out=out))), 1) / (T - 1)  # the roots' argmin, ties as they fall


def partial_observation(human, phase, sample_dt, reference: np.ndarray, duration: float | None, who: str
                        ) -> tuple[np.ndarray, float | None, float, bool]:
    """The checked first part of a movement given to a model's ``predict(..., phase=...)``.

    Args:
        human: (n, D) the observed part, n >= 2, D the reference's.
        phase: a fraction in (0, 1], or ``"auto"``: :func:`estimate_phase_with` against ``reference``.
        sample_dt: the observation's sample period in [s], or None.
        reference: (T, D) the model's mean human movement; duration: its typical duration [s] or None.
        who: the caller, for the error messages.
    Returns:
        (points (n, D), sample_dt or None, phase, whether it was estimated).
    """
    y = as_trajectory(human, f"{who}: human (partial)", dims=(reference.shape[1],), min_steps=2)
    dt = None if sample_dt is None else positive_number(sample_dt, "sample_dt", who)
    if isinstance(phase, str):
        if phase != "auto":
            raise ParameterError(f"{who}: phase must be None, 'auto' or a number in (0, 1], got {phase!r}")
        return y, dt, phase_estimate(y, reference, dt, duration), True
    frac = positive_number(phase, "phase", who)
    if frac > 1.0:
        raise ParameterError(f"{who}: phase must lie in (0, 1], got {phase!r}")
    return y, dt, frac, False


__all__ = ["VELOCITY_WEIGHT_S", "dtw_prefix_costs", "dtw_prefix_costs_with_velocity", "estimate_phase",
           "estimate_phase_with", "partial_observation", "phase_estimate", "prefix_steps"]
