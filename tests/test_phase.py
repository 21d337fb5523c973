"""Phase estimation by open-end DTW (§4.2.2) on time-scaled copies of a movement."""

from __future__ import annotations

import numpy as np
import pytest

from tpinfer import Demonstration, Frame, InteractionProMP, NonFiniteError, ShapeError, resample
from tpinfer.phase import dtw_prefix_costs, estimate_phase


def reach(start, goal, T: int = 200) -> np.ndarray:
    """A minimum-jerk reach with a sideways arc, in [m]."""
    s = np.linspace(0.0, 1.0, T)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    arc = np.zeros_like(start)
    arc[-1] = 0.08
    return start + mj[:, None] * (goal - start) + np.sin(np.pi * mj)[:, None] * arc


def partial_copy(traj: np.ndarray, scale: float, fraction: float) -> tuple[np.ndarray, float]:
    """The first ``fraction`` of ``traj`` played ``scale`` times slower; and the true fraction."""
    n = int(round(traj.shape[0] * scale))
    full = resample(traj, n)
    k = int(round(fraction * (n - 1))) + 1
    return full[:k], (k - 1) / (n - 1)


@pytest.mark.parametrize("scale", [0.6, 1.0, 1.8])
@pytest.mark.parametrize("fraction", [0.3, 0.5, 0.75, 1.0])
def test_recovers_fraction_of_time_scaled_copy(scale, fraction):
    ref = reach([0.4, 0.3, 0.1], [0.1, -0.2, 0.15])
    part, true = partial_copy(ref, scale, fraction)
    assert abs(estimate_phase(part, ref) - true) < 0.05


def test_model_phase_on_time_scaled_copies_of_a_demonstration():
    rng = np.random.default_rng(0)
    demos = []
    for _ in range(9):
        start = np.array([0.4, 0.3, 0.1]) + 0.01 * rng.standard_normal(3)
        goal = np.array([0.1, -0.2, 0.15]) + 0.01 * rng.standard_normal(3)
        h = reach(start, goal)
        demos.append(Demonstration(h, h[::-1].copy(), {"human": Frame(np.eye(3), start)}))
    model = InteractionProMP().fit(demos)
    for scale in (0.7, 1.5):
        for fraction in (0.35, 0.6, 0.8):
            part, true = partial_copy(demos[2].human, scale, fraction)
            assert abs(model.estimate_phase(part) - true) < 0.05
            pred = model.predict(part, phase="auto")
            assert abs(pred.info["phase"] - true) < 0.05
            assert pred.robot.shape == (200, 3)


def test_prefix_costs_are_open_end():
    ref = reach([0.0, 0.0], [0.5, 0.2])
    part = ref[:80]
    costs = dtw_prefix_costs(part, ref)
    assert costs.shape == (200,)
    assert int(np.argmin(costs)) == 79 and costs[79] == pytest.approx(0.0, abs=1e-12)
    assert costs[-1] > 0.1  # matching the whole reference costs


def test_noisy_copy_within_tolerance_and_wrong_guess_fails():
    rng = np.random.default_rng(4)
    ref = reach([0.4, 0.3, 0.1], [0.1, -0.2, 0.15])
    part, true = partial_copy(ref, 1.3, 0.55)
    noisy = part + 0.002 * rng.standard_normal(part.shape)
    est = estimate_phase(noisy, ref)
    assert abs(est - true) < 0.05
    # the estimate follows the observation: a longer observation gives a later phase
    assert estimate_phase(partial_copy(ref, 1.3, 0.85)[0], ref) > est + 0.2


def test_bad_inputs():
    ref = reach([0.0, 0.0, 0.0], [0.5, 0.2, 0.1])
    with pytest.raises(ShapeError):
        estimate_phase(ref[:50, :2], ref)
    with pytest.raises(ShapeError):
        estimate_phase(ref[:1], ref)
    bad = ref[:50].copy()
    bad[5, 0] = np.inf
    with pytest.raises(NonFiniteError):
        estimate_phase(bad, ref)
