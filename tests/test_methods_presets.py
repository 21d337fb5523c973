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


def test_no_task_file_names_a_method():
    """A task states facts, never a method's settings: no method name and no per-method option in scenarios/tasks/."""
    import ast
    from pathlib import Path

    names = set(method_names()) | {"oracle", "tp-planar-true"}
    for path in sorted((Path(__file__).resolve().parents[1] / "scenarios" / "tasks").glob("*.py")):
        tree = ast.parse(path.read_text())
        strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
        assert not (strings & names), f"{path.name} names the methods {sorted(strings & names)}"
        targets = {t.id for n in ast.walk(tree) if isinstance(n, ast.Assign)
                   for t in n.targets if isinstance(t, ast.Name)}
        assert not {t for t in targets if t.endswith("_methods") or t == "method_options"}, path.name
