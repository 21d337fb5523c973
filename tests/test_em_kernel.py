"""The compiled planar EM loop (tpinfer/em_kernel.c) against the Python loop it mirrors (tpinfer.tp_em)."""

import numpy as np
import pytest

import tpinfer.tp_em as tp_em
from tpinfer import Frame, ParameterError, TPInferenceEM
from tpinfer.procrustes import similarity_fit

em_kernel = pytest.importorskip("tpinfer.em_kernel", reason="tpinfer.em_kernel was not built (no C compiler)")

T = 200


def planar_case(rng, axis, *, outliers, noise):
    """Source points, a target turned about ``axis`` (maybe mirrored and scaled), weights."""
    X = rng.normal(scale=0.2, size=(T, 3))
    R = Frame.from_yaw(rng.uniform(-3, 3), np.zeros(3)).A
    perm = [(axis + 1) % 3, (axis + 2) % 3, axis]  # the z rotation moved onto `axis`
    P = np.eye(3)[perm].T
    Y = 1.3 * X @ (P @ R @ P.T).T + rng.normal(scale=0.3, size=3) + rng.normal(scale=noise, size=(T, 3))
    out = rng.random(T) < outliers
    Y[out] += rng.normal(scale=0.5, size=(int(out.sum()), 3))
    w = rng.random(T)
    return X, Y, w / w.sum()


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("scaling,reflection", [(False, False), (True, False), (False, True), (True, True)])
def test_compiled_loop_agrees_with_the_python_loop(axis, scaling, reflection):
    rng = np.random.default_rng(10 * axis + 2 * scaling + reflection)
    for outliers, noise in ((0.0, 0.0), (0.0, 0.002), (0.25, 0.002)):
        X, Y, w = planar_case(rng, axis, outliers=outliers, noise=noise)
        start = similarity_fit(X, Y, w, scaling=scaling, reflection=reflection, axis=axis)
        out = {k: tp_em.em_match(X, Y, w, start, scaling=scaling, reflection=reflection, axis=axis, max_iter=25,
                                 tol_m=1e-7, tol_rad=1e-7, kernel=k) for k in ("python", "c")}
        (rp, tp), (rc, tc) = out["python"], out["c"]
        assert tc.iterations == tp.iterations and tc.converged is tp.converged
        np.testing.assert_allclose(rc.A, rp.A, atol=1e-12)
        np.testing.assert_allclose(rc.b, rp.b, atol=1e-12)
        assert rc.scale == pytest.approx(rp.scale, rel=1e-12)
        np.testing.assert_allclose(rc.singular_values, rp.singular_values, rtol=1e-9, atol=1e-15)
        assert rc.residual == pytest.approx(rp.residual, rel=1e-8, abs=1e-18)
        np.testing.assert_allclose(tc.loglik, tp.loglik, rtol=1e-12)
        np.testing.assert_allclose(tc.responsibilities, tp.responsibilities, rtol=1e-9, atol=1e-15)
        assert tc.inlier == pytest.approx(tp.inlier, rel=1e-12) and tc.kappa == pytest.approx(tp.kappa, rel=1e-9)
        if outliers:  # the case EM is for: the outliers lose their weight
            assert tc.iterations >= 2 and tc.inlier < 0.95


def test_a_fitted_model_predicts_the_same_with_either_loop(monkeypatch):
    rng = np.random.default_rng(3)
    from tests.test_tp_em import demo, known  # the module's synthetic interaction

    train = [demo(rng, warp_amount=0.15) for _ in range(8)]
    test = demo(rng, warp_amount=0.2, detour=0.06)
    model = TPInferenceEM(reg=1e-3, planar_axis="z").fit(train)
    compiled = model.predict(test.human, known(test))
    monkeypatch.setattr(tp_em, "em_kernel", None)
    python = model.predict(test.human, known(test))
    assert compiled.info["frames"]["object"]["em"]["iterations"] >= 2
    assert compiled.info["frames"]["object"]["em"]["iterations"] == python.info["frames"]["object"]["em"]["iterations"]
    np.testing.assert_allclose(compiled.robot, python.robot, atol=1e-12)
    np.testing.assert_allclose(compiled.frames["object"].A, python.frames["object"].A, atol=1e-12)


def test_kernel_choice_is_checked():
    rng = np.random.default_rng(0)
    X, Y, w = planar_case(rng, 2, outliers=0.0, noise=0.001)
    start = similarity_fit(X, Y, w, scaling=False, reflection=False, axis=None)
    with pytest.raises(ParameterError, match="kernel must be"):
        tp_em.em_match(X, Y, w, start, scaling=False, reflection=False, axis=2, kernel="fortran")
    with pytest.raises(ParameterError, match="planar axis"):
        tp_em.em_match(X, Y, w, start, scaling=False, reflection=False, axis=None, kernel="c")


def test_kernel_rejects_buffers_of_the_wrong_size():
    X = np.zeros((T, 3))
    good = dict(c=np.ones(T), h=np.zeros(T), r=np.empty(T), hist=np.empty(6), work=np.empty(4 * T))

    def args(**kw):
        return (kw.get("X", X), X, good["c"], good["h"], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                ([1.0, 0, 0, 0, 1, 0, 0, 0, 1], [0.0, 0, 0], 1.0), 1.0, 0.9, 1e-12, 0.0, 2, 0, 0, 5,
                1e-4, 1e-4, 0.5, 0.999, good["r"], kw.get("hist", good["hist"]), good["work"])

    with pytest.raises(ValueError, match="X must hold"):
        em_kernel.planar(*args(X=np.zeros((T - 1, 3))))
    with pytest.raises(ValueError, match="history must hold"):
        em_kernel.planar(*args(hist=np.empty(3)))
    with pytest.raises(ValueError, match="X must hold"):
        em_kernel.planar(*args(X=np.zeros((T, 3), dtype=np.float32)))
    it, converged, *_ = em_kernel.planar(*args())
    assert it >= 1
