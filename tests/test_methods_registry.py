"""The method registry: built-in names, module:Class user methods, output normalisation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_protocol import FakeTask

from scenarios import methods
from scenarios.methods import (
    MethodImportError,
    MethodOutputError,
    UnknownMethodError,
    as_prediction,
    check_method,
    make_method,
)
from tpinfer import Prediction, TPInferError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def demos():
    return FakeTask().generate(1, np.random.default_rng(0))


class ArrayOnly:
    def fit(self, demos):
        self.mean_ = np.mean([d.robot for d in demos], axis=0)
        return self

    def predict(self, human):
        return self.mean_


class WantsFrames:
    seen = None

    def fit(self, demos):
        return self

    def predict(self, human, known_frames=None):
        WantsFrames.seen = known_frames
        return Prediction(np.zeros((len(human), 3)) + 0.5, np.zeros((len(human), 3, 3)))


class Scaled(ArrayOnly):
    def __init__(self, factor=1.0):
        self.factor = factor


class TakesFacts(ArrayOnly):
    seen = None

    def fit(self, demos, facts=None):
        TakesFacts.seen = facts
        return super().fit(demos)


class NoPredict:
    def fit(self, demos):
        return self


class ReturnsNaN:
    def fit(self, demos):
        return self

    def predict(self, human):
        out = np.zeros((len(human), 3))
        out[3, 1] = np.nan
        return out


def test_builtin_names_resolve():
    for name in methods.BUILTIN_METHODS:
        assert check_method(name) == name
        entry = methods.method_entry(name)
        assert entry.help and entry.color and entry.group in methods.GROUPS
        assert isinstance(entry.estimator_class(), type)
    assert [n for n, p in methods.REGISTRY.items() if p.recommended] == [methods.RECOMMENDED]
    assert methods.REGISTRY[methods.RECOMMENDED].group == "method"
    assert set(methods.method_names("ceiling")) == {"oracle", "tp-planar-true"}


def test_a_new_builtin_method_is_one_registration(monkeypatch, capsys):
    """One register_method call: tpinfer-sim methods, check/make_method and the report colours all see it."""
    from scenarios import report
    from scenarios.cli import main

    monkeypatch.setitem(methods.REGISTRY, "nearest", None)  # so that the entry is removed after the test
    methods.register_method("nearest", "test_methods_registry:ArrayOnly", group="baseline",
                            help="the nearest demo", color="xkcd:teal")
    assert check_method("nearest") == "nearest" and isinstance(make_method("nearest").model, ArrayOnly)
    assert main(["methods"]) == 0
    assert "nearest" in capsys.readouterr().out
    assert report.method_color("nearest") == "xkcd:teal" and report.method_color("someone:Else") == "tab:red"


def test_methods_lists_the_groups_and_the_help_does_not_repeat_them(capsys):
    import json

    from scenarios.cli import main

    assert main(["methods", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [m["name"] for m in listed] == list(methods.BUILTIN_METHODS)
    assert {m["group"] for m in listed} == set(methods.GROUPS)
    assert [m["name"] for m in listed if m["recommended"]] == [methods.RECOMMENDED]
    rec = next(m for m in listed if m["recommended"])
    assert rec["params"]["unseen_relations"] == "reconcile" and "human_frames" in rec["params"]
    assert main(["methods"]) == 0
    text = capsys.readouterr().out
    assert all(name in text for name in methods.BUILTIN_METHODS) and "(recommended)" in text
    for cmd in ("run", "eval"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        help_text = capsys.readouterr().out
        assert "tpinfer-sim methods" in " ".join(help_text.split()) and "promp-mixture" not in help_text


def test_a_spec_sets_the_estimators_parameters_and_the_record_says_so():
    bound = make_method("tp-auto(frame_fit='match', reg=0.001, reg_score='movement')", FakeTask())
    assert bound.name == "tp-auto(frame_fit='match', reg=0.001, reg_score='movement')"
    assert bound.model.frame_fit == "match" and bound.model.reg == 0.001 and bound.params["reg"] == 0.001
    assert check_method("tp-auto( reg = 1e-3 ,frame_fit='match', reg_score='movement')") == bound.name
    with pytest.raises(TPInferError, match="has no parameter 'bogus'"):
        check_method("tp-auto(bogus=1)")
    with pytest.raises(TPInferError, match="by name"):
        check_method("tp-auto(1)")
    with pytest.raises(TPInferError, match="literal"):
        check_method("tp-auto(reg=foo)")
    assert methods.split_specs("tp-auto(reg=1e-3, frame_fit='match'),promp") == \
        ["tp-auto(reg=1e-3, frame_fit='match')", "promp"]
    user = make_method("test_methods_registry:Scaled(factor=2.0)")
    assert user.model.factor == 2.0 and user.name == "test_methods_registry:Scaled(factor=2.0)"


def test_unknown_and_broken_user_methods_raise_typed_errors():
    with pytest.raises(UnknownMethodError, match="choose one of"):
        check_method("promps")
    with pytest.raises(MethodImportError, match="cannot import module"):
        check_method("no_such_module_xyz:Thing")
    with pytest.raises(MethodImportError, match="no attribute"):
        check_method("test_methods_registry:Missing")
    with pytest.raises(MethodImportError, match="lacks predict"):
        check_method("test_methods_registry:NoPredict")
    with pytest.raises(MethodImportError, match="does not exist"):
        check_method("nowhere/mine.py:Thing")
    for exc in (UnknownMethodError, MethodImportError, MethodOutputError):
        assert issubclass(exc, TPInferError)


def test_oracle_returns_the_test_demonstration(demos):
    m = make_method("oracle").fit(demos[1:])
    p = m.predict(demos[0], {})
    assert np.array_equal(p.robot, demos[0].robot) and np.array_equal(p.gripper, demos[0].gripper)


def test_array_output_gets_the_training_mean_gripper(demos):
    m = make_method("test_methods_registry:ArrayOnly").fit(demos)
    p = m.predict(demos[0], {})
    assert isinstance(p, Prediction) and p.robot.shape == (200, 3)
    assert np.array_equal(p.gripper, (np.mean([d.gripper for d in demos], axis=0) >= 0.5).astype(float))


def test_known_frames_are_passed_only_when_accepted(demos):
    known = {"human": demos[0].frames["human"], "robot": demos[0].frames["robot"]}
    m = make_method("test_methods_registry:WantsFrames").fit(demos)
    m.predict(demos[0], known)
    assert set(WantsFrames.seen) == {"human", "robot"}
    make_method("test_methods_registry:ArrayOnly").fit(demos).predict(demos[0], known)  # no TypeError


def test_non_finite_or_misshaped_output_is_a_method_output_error(demos):
    m = make_method("test_methods_registry:ReturnsNaN").fit(demos)
    with pytest.raises(MethodOutputError, match="NaN"):
        m.predict(demos[0], {})
    with pytest.raises(MethodOutputError, match=r"\(T, D\)"):
        as_prediction(np.zeros(5), demos, 200)
    with pytest.raises(MethodOutputError, match="Prediction"):
        as_prediction("robot", demos, 200)


def test_other_lengths_are_resampled(demos):
    p = as_prediction(np.linspace([0, 0, 0], [1, 1, 1], 50), demos, 200)
    assert p.robot.shape == (200, 3) and p.robot[-1] == pytest.approx([1, 1, 1])


def test_tp_gets_the_task_frames(demos):
    m = make_method("tp", FakeTask())
    assert tuple(m.model.human_frames) == ("human", "object") and tuple(m.model.robot_frames) == ("robot", "object")
    p = m.fit(demos).predict(demos[0], {"human": demos[0].frames["human"], "robot": demos[0].frames["robot"]})
    assert p.robot.shape == (200, 3) and "object" in p.frames


def test_a_user_fit_that_takes_facts_is_given_the_tasks_facts(demos):
    make_method("test_methods_registry:TakesFacts", FakeTask()).fit(demos)
    assert TakesFacts.seen == FakeTask.facts


def test_example_method_by_file_and_by_module(demos, monkeypatch):
    by_file = make_method(str(ROOT / "examples" / "my_method.py") + ":NearestDemo").fit(demos)
    p = by_file.predict(demos[2], {})
    assert np.allclose(p.robot, demos[2].robot)  # Test 1: the nearest demonstration is itself
    monkeypatch.chdir(ROOT)
    by_mod = make_method("examples.my_method:NearestDemo").fit(demos[:2] + demos[3:])
    q = by_mod.predict(demos[2], {})
    assert q.robot.shape == (200, 3) and not np.allclose(q.robot, demos[2].robot)


def test_the_true_frame_ceiling_is_given_every_true_frame():
    from scenarios import episode as protocol
    from scenarios.tasks import get_task

    task = get_task("cuppile")
    bound = make_method("tp-planar-true", task=task)
    assert bound.true_frames and not make_method("tp-planar", task=task).true_frames
    out = protocol.fit_and_predict(task, 1, 3, "tp-planar-true", "test2", 0)
    assert out.prediction.frames["object"].allclose(out.test.frames["object"])  # given, not inferred


def test_a_prediction_of_the_wrong_dimension_complex_values_or_gripper_out_of_range_is_the_methods_error(demos):
    T = 200
    with pytest.raises(MethodOutputError, match=r"\(T, 2\) but the demonstrations are 3-D"):
        as_prediction(np.zeros((T, 2)), demos, T, dim=3)
    with pytest.raises(MethodOutputError, match="complex"):
        as_prediction(np.zeros((T, 3)) + 1j, demos, T, dim=3)

    class Answer:
        robot = np.zeros((T, 3))
        gripper = np.full(T, 5.0)

    with pytest.raises(MethodOutputError, match=r"lie in \[0, 1\]"):
        as_prediction(Answer(), demos, T, dim=3)
    Answer.gripper = np.full(T, 1.0 + 1e-12)  # rounding at the edge is accepted, clipped
    assert as_prediction(Answer(), demos, T, dim=3).gripper.max() == 1.0
