"""The scikit-learn estimator contract of every tpinfer estimator (tpinfer.params), and fits from two demonstrations."""

import inspect

import numpy as np
import pytest
from test_tp_em import demo, known

from tpinfer import (
    DMP,
    TPGMM,
    DMPInteractionPrimitive,
    InsufficientDataError,
    InteractionProMP,
    MeanTrajectory,
    MixtureInteractionProMP,
    ParameterError,
    Params,
    TaskDrivenModel,
    TPInference,
    TPInferenceEM,
    clone,
)

#: The method registry's presets (scenarios' methods): name -> (class, keyword arguments).
PRESETS = {
    "tp": (TPInference, {}),
    "tp-planar": (TPInference, {"planar_axis": "z", "reg": "auto"}),
    "tp-em": (TPInferenceEM, {"planar_axis": "z", "reg": "auto"}),
    "tp-ml": (TPInferenceEM, {"planar_axis": "z", "reg": "auto", "frame_fit": "likelihood"}),
    "tp-auto": (TPInferenceEM, {"planar_axis": "z", "reg": "auto", "frame_fit": "auto", "reg_score": "frames"}),
    "tp-auto-rec": (TPInferenceEM, {"planar_axis": "z", "reg": "auto", "frame_fit": "auto", "reg_score": "frames",
                                    "unseen_relations": "reconcile"}),
    "tp-gmm": (TPGMM, {"planar_axis": "z", "random_state": 0}),
    "promp": (InteractionProMP, {"random_state": 0}),
    "promp-mixture": (MixtureInteractionProMP, {"random_state": 0}),
    "dmp": (DMPInteractionPrimitive, {}),
    "mean": (MeanTrajectory, {}),
}
#: Every estimator fitted on demonstrations, with its default parameters (tp, dmp and mean are presets already).
DEFAULTS = {f"{cls.__name__}()": (cls, {}) for cls in (TPInferenceEM, TPGMM, InteractionProMP, MixtureInteractionProMP)}
CASES = {**PRESETS, **DEFAULTS}

#: Every estimator class and how to make one (TaskDrivenModel has no default frames).
MAKERS = {
    "TPInference": TPInference,
    "TPInferenceEM": TPInferenceEM,
    "TPGMM": TPGMM,
    "InteractionProMP": InteractionProMP,
    "MixtureInteractionProMP": MixtureInteractionProMP,
    "DMPInteractionPrimitive": DMPInteractionPrimitive,
    "DMP": DMP,
    "MeanTrajectory": MeanTrajectory,
    "TaskDrivenModel": lambda: TaskDrivenModel(("human", "object")),
}
#: A valid value other than the default for every parameter name of the estimators.
OTHER = {
    "human_frames": ("human",), "robot_frames": ("robot",), "reg": 2e-3, "n_keep": 2, "scaling": True,
    "reflection": "auto", "planar_axis": "z", "gripper_threshold": 0.4, "reg_weights": "auto", "reg_product": 1e-4,
    "loo_known": ("human",), "frame_fit": "likelihood", "held_yaw": {"object": "human"}, "reg_score": "frames",
    "unseen_relations": "reconcile", "loo_folds": 4, "held_yaw_choice": "auto", "align_robot": "gripper",
    "align": None, "align_window": 0.2, "em_max_iter": 5,
    "em_tol_m": 1e-3, "em_tol_rad": 1e-2, "n_components": 2, "random_state": 7, "max_iter": 50, "tol": 1e-4,
    "n_basis": 12, "width": 0.05, "ridge": 1e-5, "obs_noise": 2e-5, "cov_reg": 2e-4, "n_pca": 3, "max_components": 2,
    "alpha_y": 20.0, "beta_y": 5.0, "alpha_x": 3.0, "width_factor": 1.5, "substeps": 5, "frame_names": ("human",),
}


def demos(n, seed=0):
    """``n`` training demonstrations and a test one (T = 200; frames human, robot, object)."""
    rng = np.random.default_rng(seed)
    return [demo(rng) for _ in range(n)], demo(rng)


def init_names(cls):
    return [p for p in inspect.signature(cls.__init__).parameters][1:]


def assert_same_prediction(a, b):
    np.testing.assert_array_equal(a.robot, b.robot)
    np.testing.assert_array_equal(a.robot_cov, b.robot_cov)
    assert a.frames.keys() == b.frames.keys()
    for name in a.frames:
        np.testing.assert_array_equal(a.frames[name].A, b.frames[name].A)
        np.testing.assert_array_equal(a.frames[name].b, b.frames[name].b)


@pytest.mark.parametrize("name", MAKERS)
def test_get_params_is_the_init_signature_and_round_trips(name):
    est = MAKERS[name]()
    params = est.get_params()
    assert list(params) == init_names(type(est))
    assert est.get_params(deep=True) == params  # no tpinfer estimator nests another
    again = type(est)(**params)
    assert again.get_params() == params and repr(again) == repr(est)


@pytest.mark.parametrize("name", MAKERS)
def test_set_params_sets_each_parameter_and_refuses_unknown_names(name):
    est = MAKERS[name]()
    defaults = {p.name: p.default for p in inspect.signature(type(est).__init__).parameters.values()}
    for param in est.get_params():
        before = est.get_params()
        assert OTHER[param] != before[param], param
        assert est.set_params(**{param: OTHER[param]}) is est
        after = est.get_params()
        assert after[param] == OTHER[param] and {k: v for k, v in after.items() if k != param} == \
            {k: v for k, v in before.items() if k != param}
        if defaults[param] is not inspect.Parameter.empty:
            assert f"{param}=" in repr(est)
        est.set_params(**{param: before[param]})
    with pytest.raises(ParameterError, match="no parameter 'bogus'.*" + ", ".join(init_names(type(est)))):
        est.set_params(bogus=1)
    with pytest.raises(ParameterError, match="no parameter 'reg__x'"):
        est.set_params(reg__x=1)


def test_set_params_of_a_refused_value_changes_nothing():
    est = InteractionProMP(n_basis=10)
    with pytest.raises(ParameterError, match="n_basis"):
        est.set_params(ridge=1e-3, n_basis=1)  # validated at once, as the constructor does
    assert est.n_basis == 10 and est.ridge == 1e-6
    dmp = DMP().set_params(alpha_y=16.0)  # the gains follow (the roll-out reads them)
    np.testing.assert_array_equal(dmp.rollout_map(50), DMP(alpha_y=16.0).rollout_map(50))


def test_repr_shows_the_parameters_that_differ_from_their_defaults():
    assert repr(TPInference()) == "TPInference()"
    assert repr(TPInferenceEM(planar_axis="z", reg="auto")) == "TPInferenceEM(reg='auto', planar_axis='z')"
    assert repr(TPInference(human_frames=["human", "object"])) == "TPInference(human_frames=['human', 'object'])"
    assert repr(TaskDrivenModel(("human",), reg=1e-4)) == "TaskDrivenModel(frame_names=('human',), reg=0.0001)"


def test_an_estimator_must_name_and_store_every_parameter():
    with pytest.raises(ParameterError, match=r"Hidden.*\*\*kwargs"):
        class Hidden(Params):
            def __init__(self, a: int = 1, **kwargs) -> None:
                self.a = a

    class Forgetful(Params):
        def __init__(self, a: int = 1) -> None:
            pass

    with pytest.raises(ParameterError, match="'a' is not stored as self.a"):
        Forgetful().get_params()


def test_tp_em_takes_every_tp_inference_parameter_with_its_default():
    tp = inspect.signature(TPInference.__init__).parameters
    em = inspect.signature(TPInferenceEM.__init__).parameters
    assert list(em)[:len(tp)] == list(tp)
    assert all(em[n].default == tp[n].default for n in tp)
    assert [n for n in em if n not in tp] == ["align", "align_window", "em_max_iter", "em_tol_m", "em_tol_rad"]
    m = TPInferenceEM(("human", "object"), ("robot", "object"), 1e-3, n_keep=2)  # the first three positionally
    assert m.get_params()["n_keep"] == 2


def test_clone_is_unfitted_with_copied_parameters():
    train, _ = demos(3)
    est = TPInference(planar_axis="z", held_yaw={"object": "human"}).fit(train)
    new = clone(est)
    assert type(new) is TPInference and not hasattr(new, "robot_model_")
    assert new.get_params() == est.get_params() and new.held_yaw is not est.held_yaw
    with pytest.raises(ParameterError, match="clone: expected a tpinfer estimator"):
        clone(object())


@pytest.mark.parametrize("name", PRESETS)
def test_clone_then_fit_predicts_bit_for_bit(name):
    cls, kw = PRESETS[name]
    train, test = demos(3, seed=1)
    fitted = cls(**kw).fit(train)
    for other in (clone(fitted).fit(train), cls().set_params(**kw).fit(train)):
        assert_same_prediction(fitted.predict(test.human, known(test)), other.predict(test.human, known(test)))


def test_clone_then_fit_of_the_building_blocks_is_bit_for_bit():
    train, test = demos(3, seed=2)
    X, frames = np.stack([d.human for d in train]), [d.frames for d in train]
    tdm = TaskDrivenModel(("human", "object"), reg=1e-4).fit(X, frames)
    again = clone(tdm).fit(X, frames)
    np.testing.assert_array_equal(tdm.precisions_, again.precisions_)
    np.testing.assert_array_equal(tdm.weighted_means_, again.weighted_means_)
    dmp = DMP(n_basis=20).fit(test.robot)
    np.testing.assert_array_equal(dmp.rollout(), clone(dmp).fit(test.robot).rollout())


@pytest.mark.parametrize("name", CASES)
def test_fits_and_predicts_from_two_demonstrations(name):
    cls, kw = CASES[name]
    train, test = demos(2, seed=3)
    model = cls(**kw).fit(train)
    pred = model.predict(test.human, known(test))
    assert pred.robot.shape == test.robot.shape and np.all(np.isfinite(pred.robot))
    assert np.all(np.isfinite(pred.robot_cov))
    if getattr(model, "supports_partial", False):
        part = model.predict(test.human[:120], known(test), phase="auto")
        assert part.robot.shape == test.robot.shape and np.all(np.isfinite(part.robot))


def test_two_demonstrations_auto_choices_are_defined():
    """Two folds of one demonstration each: the λ rule ties (the smallest λ), the evidence rules compare."""
    train, _ = demos(2, seed=4)
    tp = TPInference(reg="auto", scaling="auto", reflection="auto").fit(train)
    assert tp.reg_choice_.reg_weights == tp.reg_choice_.weights_grid[0]
    assert tp.similarity_choice_.scores.shape == (4, 2) and np.all(np.isfinite(tp.similarity_choice_.scores))
    auto = TPInferenceEM(planar_axis="z", reg="auto", frame_fit="auto", reg_score="frames").fit(train)
    assert auto.reg_frame_scores_.shape[2] == 2 and auto.frame_fit_ in ("match", "likelihood")
    match = auto.reg_frame_scores_[0]  # the match's scores do not depend on λ: its λ is the grid's smallest
    np.testing.assert_allclose(match, np.broadcast_to(match[0], match.shape), rtol=1e-9)


def test_a_mixture_with_more_components_than_demonstrations_says_what_to_give():
    train, _ = demos(2, seed=5)
    with pytest.raises(InsufficientDataError) as info:
        InteractionProMP(n_components=3).fit(train)
    msg = str(info.value)
    assert "\n" not in msg and "got 2" in msg and msg.endswith("give n_components=2 or fewer")
