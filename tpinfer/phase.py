"""Phase estimation of a partially observed movement with open-end DTW (thesis §4.2.2).

Given the first part of a human movement (any number of samples, any speed)
and a reference of the full movement (the model's human mean, T steps on
normalised time), dynamic time warping aligns the observed part to a *prefix*
of the reference: the whole observation must be matched, the reference may end
anywhere (open-end DTW). The reference step ``j*`` where the cheapest
alignment ends gives the phase ``j* / (T - 1)`` reached by the observation,
i.e. the fraction of the full movement that was observed.

Limits (measured with ``scripts/promp_accuracy.py``): DTW on positions can
only place an observation where the movement moves. A human-like
(minimum-jerk) movement covers less than 1 % of its amplitude in its last
10 % of time, so beyond about 80 % observed the phase is poorly determined
(held-out median error ~0.04 at 70 %, ~0.1 at 90 %; ~0.01-0.02 up to 50 %), and
a held-out movement that ends short of the mean is matched to an earlier phase.
On time-scaled copies of the reference itself the estimate is exact to a sample.

The accumulated cost matrix comes from the maintained C implementation of
``dtaidistance`` (``dtw_ndim.warping_paths``); the open end is read off its
last row.
"""

from __future__ import annotations

import numpy as np
from dtaidistance import dtw_ndim

from tpinfer._validate import as_trajectory
from tpinfer.errors import ShapeError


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
    partial = as_trajectory(partial, "partial movement", min_steps=2)
    reference = as_trajectory(reference, "reference movement", min_steps=2)
    if partial.shape[1] != reference.shape[1]:
        raise ShapeError(
            f"phase estimation: the partial movement has D = {partial.shape[1]} but the reference "
            f"has D = {reference.shape[1]}"
        )
    _, paths = dtw_ndim.warping_paths(
        np.ascontiguousarray(partial), np.ascontiguousarray(reference), use_c=True
    )
    return np.asarray(paths[-1, 1:], dtype=np.float64)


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


__all__ = ["dtw_prefix_costs", "estimate_phase"]
