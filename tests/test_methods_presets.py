"""The built-in method variants: ``tp-planar`` is TP-inference with planar frames and λ chosen in fit."""

import numpy as np
import pytest

from scenarios.episode import generate_task_demos, known_frames
from scenarios.methods import check_method, make_method, method_entry, method_names
from scenarios.tasks import get_task
from tpinfer.metrics import task_point_error


def test_tp_planar_is_registered_with_its_settings():
    assert "tp-planar" in method_names()
    assert check_method("tp-planar") == "tp-planar"
    model = make_method("tp-planar", task=get_task("cuppile")).model
    assert model.planar_axis == "z" and model.reg == "auto"
    assert "leave-one-out" in method_entry("tp-planar").help
    thesis = make_method("tp", task=get_task("cuppile")).model
    assert thesis.planar_axis is None and thesis.reg == pytest.approx(1e-3)


def test_tp_planar_beats_the_thesis_setting_on_held_out_cup_placements():
    task = get_task("cuppile")
    demos = generate_task_demos(task, [2], seed=0)
    errors = {"tp": [], "tp-planar": []}
    for k, test in enumerate(demos):
        train = [d for i, d in enumerate(demos) if i != k]
        known = known_frames(task, test)
        for name in errors:
            pred = make_method(name, task=task).fit(train).predict(test, known)
            errors[name].append(task_point_error(pred.robot, test.robot, task.task_point(test)))
    assert np.mean(errors["tp-planar"]) < 0.5 * np.mean(errors["tp"])


def test_tp_planar_chooses_lambda_on_the_training_set_only():
    """The held-out demonstration does not enter the choice: changing it leaves λ unchanged."""
    task = get_task("cuppile")
    demos = generate_task_demos(task, [1], seed=0)
    train = demos[1:]
    a = make_method("tp-planar", task=task).fit(train).model
    b = make_method("tp-planar", task=task).fit(train).model
    c = make_method("tp-planar", task=task).fit(demos[:-1]).model
    assert a.reg_ == b.reg_ and a.reg_choice_ is not None
    assert a.reg_ in a.reg_choice_.weights_grid
    assert not np.array_equal(a.reg_choice_.scores, c.reg_choice_.scores)  # another training set, other scores
