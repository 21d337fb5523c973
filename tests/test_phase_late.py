"""Phase estimation late in the movement: with the sample period, velocities make it reliable past 80 %."""

from __future__ import annotations

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.episode import online as online
from tpinfer import InteractionProMP
from tpinfer.errors import TPInferError
from tpinfer.phase import dtw_prefix_costs, dtw_prefix_costs_with_velocity


def _errors(fractions, *, with_dt: bool) -> dict[float, np.ndarray]:
    task = protocol.resolve_task("cuppile")
    out = {f: [] for f in fractions}
    for pos in (1, 2):
        demos = protocol.demonstrations(task, pos, 0)
        for k in range(len(demos)):
            m = InteractionProMP().fit(demos[:k] + demos[k + 1:])
            for f in fractions:
                prefix = online.human_prefix(demos[k], f * demos[k].duration, 100.0)
                est = m.estimate_phase(prefix, sample_dt=0.01 if with_dt else None)
                out[f].append(abs(est - f))
    return {f: np.asarray(v) for f, v in out.items()}


@pytest.mark.slow
def test_late_phase_error_is_small_with_velocities_and_was_not_without():
    fr = (0.9, 1.0)
    new, old = _errors(fr, with_dt=True), _errors(fr, with_dt=False)
    for f in fr:
        assert np.median(new[f]) < 0.06, (f, np.median(new[f]))
        assert np.quantile(new[f], 0.9) < np.quantile(old[f], 0.9), f
    assert np.quantile(old[1.0], 0.9) > 0.2  # positions alone: the end is placed early


def test_velocity_costs_exact_on_a_time_scaled_copy():
    t = np.linspace(0.0, 1.0, 200)
    s = t * t * (3 - 2 * t)
    ref = np.stack([0.4 * s, 0.1 * np.sin(np.pi * s), 0.05 * s], axis=1)
    dur = 2.0
    part_t = np.arange(0.0, 0.8 * 1.3 * dur + 1e-9, 0.01)  # 30 % slower, 80 % observed
    ps = np.clip(part_t / (1.3 * dur), 0, 1)
    ps = ps * ps * (3 - 2 * ps)
    part = np.stack([0.4 * ps, 0.1 * np.sin(np.pi * ps), 0.05 * ps], axis=1)
    j = int(np.argmin(dtw_prefix_costs_with_velocity(part, ref, 0.01, 1.3 * dur / 199)))
    assert abs(j / 199 - 0.8) < 0.03
    assert dtw_prefix_costs(part, ref).shape == (200,)
    with pytest.raises(TPInferError):
        dtw_prefix_costs_with_velocity(part, ref, 0.0, 0.01)
