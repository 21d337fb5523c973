"""λ of eq 3.1 chosen inside fit by leave-one-out on the training set (tpinfer.reg_rule, TPInference(reg="auto"))."""

import numpy as np
import pytest
from test_tp_inference import noisy_demos

from tpinfer import Demonstration, Frame, InsufficientDataError, ParameterError, TPInference
from tpinfer.reg_rule import REG_GRID, choose_reg, local_scale
from tpinfer.task_driven import TaskDrivenModel, local_points

PX_PER_M = 1000.0


def to_pixels(demos, k=PX_PER_M):
    """The same demonstrations in pixels: positions and frame offsets times k, rotations unchanged."""
    return [Demonstration(d.human * k, d.robot * k, {n: Frame(f.A, f.b * k) for n, f in d.frames.items()},
                          gripper=d.gripper) for d in demos]


def loo_rmse_slow(demos, lam_w, lam_p, axis="z"):
    """Reference: refit TPInference with fixed λ on every N - 1 and predict the held-out robot movement."""
    out = []
    for k, held in enumerate(demos):
        train = [d for i, d in enumerate(demos) if i != k]
        m = TPInference(reg_weights=lam_w, reg_product=lam_p, planar_axis=axis).fit(train)
        p = m.predict(held.human, known_frames={n: held.frames[n] for n in ("human", "robot")})
        out.append(np.sqrt(np.mean(np.sum((p.robot - held.robot) ** 2, axis=1))))
    return float(np.mean(out))


@pytest.fixture(scope="module")
def metric3():
    return noisy_demos(np.random.default_rng(4), 3, N=9, noise=0.004)


def test_fast_leave_one_out_scores_equal_refitting_the_model(metric3):
    m = TPInference(reg="auto", planar_axis="z").fit(metric3)
    ch = m.reg_choice_
    assert ch.scores.shape == (len(REG_GRID), len(REG_GRID))
    for i in (0, 4, 8):
        lam = ch.weights_grid[i]
        assert ch.product_grid[i] == lam
        assert ch.scores[i, i] == pytest.approx(loo_rmse_slow(metric3, lam, lam), rel=1e-7)
    assert np.isnan(ch.scores[0, 1])  # a shared search scores the diagonal only
    best = int(np.nanargmin(np.diag(ch.scores)))
    assert m.reg_ == m.reg_weights_ == m.reg_product_ == ch.weights_grid[best]


def test_scale_is_the_mean_local_variance_and_the_grid_follows_it(metric3):
    frames = [d.frames for d in metric3]
    loc_h = local_points(("human", "object"), np.stack([d.human for d in metric3]), frames)
    loc_r = local_points(("robot", "object"), np.stack([d.robot for d in metric3]), frames)
    s2 = np.mean(np.concatenate([loc_h.var(axis=1, ddof=1).ravel(), loc_r.var(axis=1, ddof=1).ravel()]))
    assert local_scale(loc_h, loc_r) == pytest.approx(s2)
    ch = choose_reg(metric3, ("human", "object"), ("robot", "object"), known=("human", "robot"))
    np.testing.assert_allclose(ch.weights_grid, np.array(REG_GRID) * s2)


def test_the_chosen_model_is_the_model_with_that_lambda_given(metric3):
    auto = TPInference(reg="auto", planar_axis="z").fit(metric3[:-1])
    fixed = TPInference(reg=auto.reg_, planar_axis="z").fit(metric3[:-1])
    test = metric3[-1]
    known = {n: test.frames[n] for n in ("human", "robot")}
    np.testing.assert_array_equal(auto.predict(test.human, known).robot, fixed.predict(test.human, known).robot)
    assert fixed.reg_choice_ is None and fixed.reg_ == auto.reg_


def test_pixels_scale_lambda_by_a_million_and_predictions_by_a_thousand():
    """2-D data in pixels: the same choice in units, λ x 1e6, the prediction x 1000."""
    metres = noisy_demos(np.random.default_rng(8), 2, N=9, noise=0.004)
    pixels = to_pixels(metres)
    m = TPInference(reg="auto").fit(metres[:-1])
    p = TPInference(reg="auto").fit(pixels[:-1])
    assert p.reg_ == pytest.approx(m.reg_ * PX_PER_M**2, rel=1e-9)
    assert p.reg_choice_.scale == pytest.approx(m.reg_choice_.scale * PX_PER_M**2, rel=1e-9)
    np.testing.assert_allclose(p.reg_choice_.scores, m.reg_choice_.scores * PX_PER_M, rtol=1e-6)
    tm, tp_ = metres[-1], pixels[-1]
    km = {n: tm.frames[n] for n in ("human", "robot")}
    kp = {n: tp_.frames[n] for n in ("human", "robot")}
    np.testing.assert_allclose(p.predict(tp_.human, kp).robot, m.predict(tm.human, km).robot * PX_PER_M,
                               rtol=1e-6, atol=1e-6)
    # the thesis' fixed λ = 1e-3 is not unit-free: in pixels it is a 0.03 px floor, another model
    fm = TPInference().fit(metres[:-1]).predict(tm.human, km).robot
    fp = TPInference().fit(pixels[:-1]).predict(tp_.human, kp).robot
    assert np.abs(fp - fm * PX_PER_M).max() > 1.0


def test_three_d_metres_auto_is_no_worse_on_held_out_than_the_grid_edges():
    """3-D data in metres: the rule's λ beats (or ties) the smallest and largest candidates on a fresh test set."""
    rng = np.random.default_rng(12)
    demos = noisy_demos(rng, 3, N=9, noise=0.004)
    fresh = noisy_demos(rng, 3, N=20, noise=0.004)
    m = TPInference(reg="auto", planar_axis="z").fit(demos)
    grid = m.reg_choice_.weights_grid

    def err(lam):
        model = TPInference(reg=lam, planar_axis="z").fit(demos)
        return np.mean([np.sqrt(np.mean(np.sum((model.predict(d.human, {n: d.frames[n] for n in ("human", "robot")})
                                                .robot - d.robot) ** 2, axis=1))) for d in fresh])

    assert err(m.reg_) <= min(err(grid[0]), err(grid[-1])) + 1e-9
    assert grid[0] < m.reg_ <= grid[-1] or m.reg_ == grid[0]


def test_separate_weights_and_product_search_one_axis_or_the_full_grid(metric3):
    w_only = TPInference(reg_weights="auto", reg_product=1e-3, planar_axis="z").fit(metric3)
    ch = w_only.reg_choice_
    assert ch.product_grid == (1e-3,) and len(ch.weights_grid) == len(REG_GRID)
    assert w_only.reg_product_ == 1e-3 and w_only.reg_weights_ in ch.weights_grid
    assert ch.scores[2, 0] == pytest.approx(loo_rmse_slow(metric3, ch.weights_grid[2], 1e-3), rel=1e-7)
    both = TPInference(reg_weights="auto", reg_product="auto", planar_axis="z").fit(metric3)
    assert both.reg_choice_.scores.shape == (9, 9) and np.all(np.isfinite(both.reg_choice_.scores))
    assert both.reg_choice_.scores.min() <= np.nanmin(np.diag(TPInference(reg="auto", planar_axis="z")
                                                              .fit(metric3).reg_choice_.scores)) + 1e-15


def test_weights_and_product_lambda_are_used_where_they_say(metric3):
    """reg_weights changes only the eq 3.2 weights; reg_product only the fused covariances."""
    X = np.stack([d.robot for d in metric3])
    frames = [d.frames for d in metric3]
    base = TaskDrivenModel(("robot", "object"), reg=1e-3).fit(X, frames)
    w = TaskDrivenModel(("robot", "object"), reg=1e-3, reg_weights=1e-5).fit(X, frames)
    np.testing.assert_array_equal(w.covs_, base.covs_)
    assert not np.allclose(w.weights_, base.weights_)
    ref = TaskDrivenModel(("robot", "object"), reg=1e-5).fit(X, frames)
    np.testing.assert_allclose(w.weights_, ref.weights_, rtol=1e-12, atol=1e-300)
    default = TPInference().fit(metric3)
    assert default.reg_ == default.reg_weights_ == default.reg_product_ == 1e-3 and default.reg_choice_ is None
    split = TPInference(reg_weights=1e-5).fit(metric3)
    assert split.reg_ is None and split.reg_product_ == 1e-3 and split.reg_weights_ == 1e-5


def test_auto_fits_from_two_demonstrations_and_rejects_bad_values(metric3):
    two = TPInference(reg="auto").fit(metric3[:2])  # two folds of one demonstration: every λ ties, the smallest wins
    assert two.reg_ == two.reg_choice_.weights_grid[0]
    with pytest.raises(InsufficientDataError, match="at least 2"):
        TPInference(reg="auto").fit(metric3[:1])
    for bad in ({"reg": "best"}, {"reg": 0.0}, {"reg_weights": -1.0}, {"reg_product": float("nan")},
                {"loo_known": "human"}):
        with pytest.raises(ParameterError):
            TPInference(**bad).fit(metric3)
