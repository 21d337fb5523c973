"""The recommended method's bench part (scenarios/bench/recommended.py): its data and its keys (no timings asserted)."""

import math

import numpy as np

from scenarios.bench import run
from scenarios.bench.recommended import bench_recommended, demos_2d, training_sets

KEYS = ("recommended_fit_s_n8", "recommended_fit_s_n36", "recommended_fit_s_n81", "recommended_fit_s_n36_all_folds",
        "recommended_fit_s_n81_all_folds", "recommended_predict_ms", "recommended_partial_predict_ms",
        "recommended_predict_2d_ms", "recommended_predict_ms_cuppile", "recommended_partial_predict_ms_cuppile",
        "recommended_predict_ms_drink", "recommended_partial_predict_ms_drink",
        "recommended_predict_ms_reconciled_tower", "recommended_predict_ms_reconciled_cuppile")


def test_the_training_sets_are_a_simulator_tasks_of_8_36_and_81_demonstrations():
    task, sets = training_sets("tower")
    assert task.name == "tower"
    assert {k: len(v[0]) for k, v in sets.items()} == {"n8": 8, "n36": 36, "n81": 81}
    for train, test in sets.values():
        assert test.steps == 200 and all(d.steps == 200 and d.dim == 3 for d in train)
        assert all(test is not d for d in train)  # the test demonstration is never trained on
    demos = demos_2d(np.random.default_rng(0))
    assert len(demos) == 9 and all(d.dim == 2 and set(d.frames) == {"human", "robot", "object"} for d in demos)


def test_the_bench_part_gives_every_key_and_runs_with_the_others():
    out = bench_recommended(quick=True)
    for key in KEYS:
        assert math.isfinite(out[key]) and out[key] > 0, key
    assert out["recommended_reconciled_tower"] == 1.0 and out["recommended_reconciled_cuppile"] == 1.0
    assert ("scenarios.bench.recommended", "bench_recommended") in run.PARTS
