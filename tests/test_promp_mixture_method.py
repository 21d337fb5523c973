"""``promp-mixture``: Ewerton's mixture of interaction ProMPs with K chosen on the training set."""

import numpy as np
import pytest

from scenarios.bench.methods import synthetic_demos
from scenarios.methods import make_method, method_entry, method_names
from tpinfer import InteractionProMP, MixtureInteractionProMP, NotFittedError, ParameterError
from tpinfer.promp_mixture import one_standard_error_choice


def held_out_rmse(model, tests):
    return float(np.mean([np.sqrt(np.mean(np.sum((model.predict(d.human).robot - d.robot) ** 2, axis=1)))
                          for d in tests]))


@pytest.mark.parametrize("seed", [0, 3])
def test_two_interaction_patterns_choose_two_components_and_beat_one(seed):
    rng = np.random.default_rng(seed)
    train = synthetic_demos(rng, n=12)  # the two patterns alternate
    fresh = synthetic_demos(rng, n=10)
    m = MixtureInteractionProMP(random_state=seed).fit(train)
    assert m.n_components_chosen_ == 2 and m.candidates_ == (1, 2, 3) and m.loo_rmse_.shape == (3, 12)
    one = InteractionProMP(random_state=seed).fit(train)
    assert held_out_rmse(m, fresh) < 0.5 * held_out_rmse(one, fresh)


@pytest.mark.parametrize("pattern", [0, 1])
def test_one_pattern_keeps_one_component(pattern):
    rng = np.random.default_rng(7)
    train = synthetic_demos(rng, n=9, pattern=pattern)
    m = MixtureInteractionProMP(random_state=1).fit(train)
    assert m.n_components_chosen_ == 1
    # K = 1 is the plain interaction ProMP: the same prediction
    test = synthetic_demos(rng, n=1, pattern=pattern)[0]
    np.testing.assert_array_equal(m.predict(test.human).robot, InteractionProMP().fit(train).predict(test.human).robot)


def test_one_standard_error_rule():
    scores = np.array([[10.0, 12.0, 11.0], [9.0, 11.0, 10.0], [3.0, 4.0, 5.0]])
    assert one_standard_error_choice(scores) == 2
    close = np.array([[10.0, 10.5, 9.5], [9.9, 10.2, 9.6]])  # K = 2 better by far less than its spread
    assert one_standard_error_choice(close) == 0
    assert one_standard_error_choice(np.array([[np.inf, 1.0], [2.0, 2.0]])) == 1  # a failed fold rules K out


def test_registered_with_the_episode_seed_and_distinct_from_promp():
    assert {"promp", "promp-mixture"} <= set(method_names())
    assert "one Gaussian" in method_entry("promp").help and "Ewerton" in method_entry("promp-mixture").help
    a = make_method("promp-mixture", seed=5).model
    assert isinstance(a, MixtureInteractionProMP) and a.random_state == 5
    assert isinstance(make_method("promp", seed=5).model, InteractionProMP)
    train = synthetic_demos(np.random.default_rng(1), n=12)
    b1 = make_method("promp-mixture", seed=5).fit(train).model
    b2 = make_method("promp-mixture", seed=5).fit(train).model
    np.testing.assert_array_equal(b1.loo_rmse_, b2.loo_rmse_)


def test_errors():
    with pytest.raises(NotFittedError):
        MixtureInteractionProMP().predict(np.zeros((200, 3)))
    with pytest.raises(ParameterError):
        MixtureInteractionProMP(max_components=0)
    with pytest.raises(ParameterError):
        MixtureInteractionProMP(obs_noise=-1.0)
    few = synthetic_demos(np.random.default_rng(2), n=3)
    assert MixtureInteractionProMP().fit(few).candidates_ == (1,)
