"""The compiled kernels (tpinfer/em_kernel.c, tpinfer.kernels) against the Python code they mirror, to rounding."""

import math

import numpy as np
import pytest
from dtaidistance import dtw_ndim

from tpinfer import Frame, kernels, phase, retrieval, tp_em, tp_partial
from tpinfer import reconcile as rec
from tpinfer.tp_partial import Prior

em_kernel = pytest.importorskip("tpinfer.em_kernel", reason="tpinfer.em_kernel was not built (no C compiler)")


def spd(rng, shape, D, scale=1e-3, cond=1e4):
    """Symmetric positive definite (..., D, D) matrices with condition numbers up to ``cond``."""
    Q, _ = np.linalg.qr(rng.normal(size=(*shape, D, D)))
    ev = scale * np.exp(rng.uniform(0.0, np.log(cond), size=(*shape, D)))
    P = (Q * ev[..., None, :]) @ np.swapaxes(Q, -1, -2)
    return 0.5 * (P + np.swapaxes(P, -1, -2))


def rotation(rng, D, axis=None):
    if D == 2:
        return Frame.from_yaw(rng.uniform(-3, 3), np.zeros(2), dim=2).A
    if axis is not None:
        c, s = math.cos(t := rng.uniform(-3, 3)), math.sin(t)
        i, j = [k for k in range(3) if k != axis]
        A = np.eye(3)
        A[i, i] = A[j, j] = c
        A[j, i], A[i, j] = s, -s
        return A
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


def python(monkeypatch):
    monkeypatch.setattr(kernels, "compiled", None)


@pytest.mark.parametrize("D", [2, 3])
@pytest.mark.parametrize("general", [False, True], ids=["rotations", "scaled-mirrored"])
def test_world_terms_and_product_agree_with_numpy(D, general, monkeypatch):
    rng = np.random.default_rng(D + 10 * general)
    F, T = 3, 50
    means, precs = rng.normal(scale=0.3, size=(F, T, D)), 1.0 / 1e-3 * spd(rng, (F, T), D)
    frames = []
    for _ in range(F):
        A = rotation(rng, D)
        if general:
            A = A @ np.diag(rng.uniform(0.5, 2.0, D)) @ np.diag([1.0] * (D - 1) + [-1.0])
        frames.append((A, rng.normal(size=D)))
    P, h = retrieval.world_terms(means, precs, frames)
    mean, cov = retrieval.product_gaussian(P, h)
    P0, h0 = retrieval.world_terms_python(means, precs, frames)
    mean0, cov0 = retrieval.product_gaussian_python(P0, h0)
    np.testing.assert_allclose(P, P0, rtol=1e-12, atol=1e-12 * np.abs(P0).max())
    np.testing.assert_allclose(h, h0, rtol=1e-12, atol=1e-12 * np.abs(h0).max())
    np.testing.assert_allclose(mean, mean0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cov, cov0, rtol=1e-10, atol=1e-12 * np.abs(cov0).max())
    names = [f"f{k}" for k in range(F)]
    m1 = retrieval.fuse(names, means, precs, dict(zip(names, frames, strict=True)))[0]
    python(monkeypatch)
    np.testing.assert_allclose(m1, retrieval.fuse(names, means, precs, dict(zip(names, frames, strict=True)))[0],
                               atol=1e-12)


@pytest.mark.parametrize("rotations", [True, False])
def test_per_step_retrieval_agrees_with_numpy(rotations, monkeypatch):
    rng = np.random.default_rng(4 + rotations)
    F, T, D = 2, 40, 3
    means, precs = rng.normal(scale=0.3, size=(F, T, D)), 1.0 / 1e-3 * spd(rng, (F, T), D)
    A = np.stack([[rotation(rng, D) * (1.0 if rotations else rng.uniform(0.5, 2.0)) for _ in range(T)]
                  for _ in range(F)])
    b = rng.normal(size=(F, T, D))
    mean, cov = rec.retrieve_per_step(means, precs, A, b, rotations)
    python(monkeypatch)
    mean0, cov0 = rec.retrieve_per_step(means, precs, A, b, rotations)
    np.testing.assert_allclose(mean, mean0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cov, cov0, rtol=1e-10, atol=1e-14)


def yaw_case(rng, axis, m=120):
    """A planar frame's yaw search inputs: observed points, local means and precisions, the others' world terms."""
    R = rotation(rng, 3, axis)
    mean = rng.normal(scale=0.2, size=(m, 3))
    prec = 1.0 / 1e-4 * spd(rng, (m,), 3, scale=1.0, cond=50.0)
    P_o = 1.0 / 1e-3 * spd(rng, (m,), 3, scale=1.0, cond=50.0)
    h_o = np.einsum("tij,tj->ti", P_o, rng.normal(scale=0.3, size=(m, 3)))
    y = mean @ R.T + np.array([0.3, -0.2, 0.05]) + rng.normal(scale=0.003, size=(m, 3))
    return y, mean, prec, P_o, h_o


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("prior", ["none", "origin", "origin+yaw"])
def test_yaw_search_and_costs_agree_with_numpy(axis, prior, monkeypatch):
    rng = np.random.default_rng(3 * axis + len(prior))
    y, mean, prec, P_o, h_o = yaw_case(rng, axis)
    pr = None
    if prior != "none":
        b = rng.normal(scale=0.05, size=(6, 3)) + np.array([0.3, -0.2, 0.05])
        pr = Prior.from_arrays(b, rng.uniform(-0.3, 0.3, 6) if prior == "origin+yaw" else None)
    found = tp_partial._yaw_search(y, mean, prec, P_o, h_o, axis, 0.4, pr)
    ref = tp_partial._yaw_search_python(y, mean, prec, P_o, h_o, axis, 0.4, pr)
    assert found.theta == pytest.approx(ref.theta, abs=1e-9)
    np.testing.assert_allclose(found.origin, ref.origin, atol=1e-12)
    for key in ("cost", "data_cost", "trace_f"):
        assert getattr(found, key) == pytest.approx(getattr(ref, key), rel=1e-9), key
    np.testing.assert_allclose(found.W, ref.W, rtol=1e-10, atol=1e-10 * np.abs(ref.W).max())
    thetas = np.linspace(-math.pi, math.pi, 70)  # more than one block of the kernel's angles
    data = tp_partial._YawData.of(y, mean, prec, P_o, h_o, axis)
    costs0, origins0 = tp_partial._yaw_costs(thetas, data, pr)
    costs, origins = np.empty(70), np.empty((70, 3))
    em_kernel.yaw_costs(y, mean, prec, P_o, h_o, axis, tp_partial._prior_args(pr), thetas, costs, origins)
    np.testing.assert_allclose(costs, costs0, rtol=1e-9)
    np.testing.assert_allclose(origins, origins0, atol=1e-12)


@pytest.mark.parametrize("n,T,K", [(539, 200, 6), (140, 200, 3), (5, 7, 2), (1, 3, 1), (9, 1, 4), (6, 200, 3),
                                   (16, 9, 1), (17, 2, 3), (24, 200, 6), (64, 3, 5)])
def test_open_end_dtw_is_dtaidistances_last_row_bit_for_bit(n, T, K):
    rng = np.random.default_rng(n + T + K)
    a, b = np.cumsum(rng.normal(size=(n, K)), axis=0), np.cumsum(rng.normal(size=(T, K)), axis=0)
    out = np.empty(T)
    em_kernel.dtw_last_row(a, b, K, out)
    _, paths = dtw_ndim.warping_paths(a, b, use_c=True)
    np.testing.assert_array_equal(np.sqrt(out), paths[-1, 1:])


@pytest.mark.parametrize("n,T,K", [(539, 200, 3), (2, 5, 3), (40, 2, 2)])
def test_open_end_dtw_with_velocities_is_dtaidistances_bit_for_bit(n, T, K, monkeypatch):
    rng = np.random.default_rng(n * T)
    a, b = np.cumsum(rng.normal(size=(n, K)), axis=0), np.cumsum(rng.normal(size=(T, K)), axis=0)
    got = phase.dtw_prefix_costs_with_velocity(a, b, 0.01, 0.037, 0.8)
    python(monkeypatch)
    np.testing.assert_array_equal(got, phase.dtw_prefix_costs_with_velocity(a, b, 0.01, 0.037, 0.8))


@pytest.mark.parametrize("n", [200, 140, 260])
def test_alignment_means_agree_with_numpy(n, monkeypatch):
    rng = np.random.default_rng(n)
    ref = np.cumsum(rng.normal(scale=0.01, size=(200, 3)), axis=0)
    warp = np.linspace(0.0, 1.0, n) ** 1.3  # the observation runs slow, then fast
    obs = np.stack([np.interp(warp, np.linspace(0.0, 1.0, 200), ref[:, k]) for k in range(3)], axis=1)
    obs += rng.normal(scale=1e-3, size=obs.shape)
    aligned, shift = tp_em.dtw_align(obs, ref, 20)
    python(monkeypatch)
    aligned0, shift0 = tp_em.dtw_align(obs, ref, 20)
    assert shift == shift0 and shift > 0
    np.testing.assert_allclose(aligned, aligned0, rtol=1e-15, atol=1e-15)


def test_kernels_refuse_bad_buffers():
    T = 20
    with pytest.raises(ValueError, match="D must be 2 or 3"):
        em_kernel.world(np.zeros((1, T, 4)), np.zeros((1, T, 4, 4)), np.eye(4)[None], np.zeros((1, 4)), 4, False,
                        False, np.empty((T, 4, 4)), np.empty((T, 4)))
    with pytest.raises(ValueError, match="precisions must hold"):
        em_kernel.world(np.zeros((1, T, 3)), np.zeros((1, T - 1, 3, 3)), np.eye(3)[None], np.zeros((1, 3)), 3, False,
                        False, np.empty((T, 3, 3)), np.empty((T, 3)))
    with pytest.raises(ValueError, match="contiguous float64"):
        em_kernel.dtw_last_row(np.zeros((4, 3), dtype=np.float32), np.zeros((5, 3)), 3, np.empty(5))
    with pytest.raises(ValueError, match="axis must be 0, 1 or 2"):
        em_kernel.yaw_search(np.zeros((T, 3)), np.zeros((T, 3)), np.zeros((T, 3, 3)), np.zeros((T, 3, 3)),
                             np.zeros((T, 3)), 3, None, 0.0, tp_partial._LEVELS)
    with pytest.raises(ValueError, match="skips a step"):
        em_kernel.align([(0, 0), (1, 2)], np.zeros((3, 3)), 3, 3, np.empty((3, 3)))
    with pytest.raises(ValueError, match="does not end"):
        em_kernel.align([(0, 0), (1, 1)], np.zeros((3, 3)), 3, 3, np.empty((3, 3)))


def test_phase_estimate_is_the_same_with_either_kernel(monkeypatch):
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 200)[:, None]
    ref = np.hstack([np.sin(2 * s), s ** 2, 0.1 * s]) + rng.normal(scale=1e-3, size=(200, 3))
    part = ref[:130] + rng.normal(scale=2e-3, size=(130, 3))
    got = [phase.estimate_phase_with(part, ref, dt, 4.0) for dt in (None, 0.01)]
    python(monkeypatch)
    assert got == [phase.estimate_phase_with(part, ref, dt, 4.0) for dt in (None, 0.01)]


@pytest.mark.parametrize("D,axis", [(2, None), (3, 0), (3, 1), (3, 2)])
@pytest.mark.parametrize("scaling", [False, True])
def test_plane_procrustes_agrees_with_numpy(D, axis, scaling):
    from tpinfer.procrustes import _procrustes_python, procrustes_normalized  # noqa: PLC0415 - the reference

    rng = np.random.default_rng(D + (axis or 0) + 5 * scaling)
    for noise in (0.0, 0.01):
        X = rng.normal(scale=0.3, size=(150, D))
        R = rotation(rng, D, axis)
        Y = 1.2 * X @ R.T + rng.normal(size=D) + rng.normal(scale=noise, size=X.shape)
        w = rng.random(150)
        w /= w.sum()
        got = procrustes_normalized(X, Y, w, scaling=scaling, reflection=False, axis=axis)
        ref = _procrustes_python(X, Y, w, scaling=scaling, reflection=False, axis=axis)
        np.testing.assert_allclose(got.A, ref.A, atol=1e-12)
        np.testing.assert_allclose(got.b, ref.b, atol=1e-12)
        assert got.scale == pytest.approx(ref.scale, rel=1e-12)
        assert got.residual == pytest.approx(ref.residual, rel=1e-8, abs=1e-18)
        np.testing.assert_allclose(got.singular_values, ref.singular_values, rtol=1e-10)
    flat = np.zeros((20, D))  # all points equal: the kernel leaves it to the Python code, which raises
    assert em_kernel.procrustes(flat, flat, np.full(20, 0.05), D, -1 if axis is None else axis, scaling, 1e-10,
                                1e-8) is None


@pytest.mark.parametrize("D,axis,scaling", [(2, None, False), (2, None, True), (3, 2, True)])
def test_local_step_agrees_with_numpy(D, axis, scaling, monkeypatch):
    rng = np.random.default_rng(D + 3 * scaling)
    m = 90
    mean = rng.normal(scale=0.2, size=(m, D))
    prec = 1.0 / 1e-3 * spd(rng, (m,), D, scale=1.0, cond=20.0)
    true = Frame(rotation(rng, D, axis) * (1.1 if scaling else 1.0), rng.normal(scale=0.3, size=D))
    other = Frame(rotation(rng, D, axis), rng.normal(scale=0.3, size=D))
    y = true.apply(mean) + rng.normal(scale=0.002, size=(m, D))
    start = Frame(rotation(rng, D, axis), true.b + 0.02)
    omean = rng.normal(scale=0.2, size=(m, D))
    oprec = 1.0 / 1e-2 * spd(rng, (m,), D, scale=1.0, cond=20.0)
    world = [tp_partial._world(other.A, other.b, omean, oprec), tp_partial._world(start.A, start.b, mean, prec)]
    prior = Prior.from_arrays(rng.normal(scale=0.05, size=(5, D)) + true.b)
    for cost in (None, 1e3, 0.0):  # computed here; a step taken; one refused (it would raise the cost)
        args = (y, mean, prec, world, 1, start, (scaling, False, axis), prior, cost)
        res, share, trial, after, new = tp_partial._local_step(*args)
        with monkeypatch.context() as mp:
            python(mp)
            res0, share0, trial0, after0, new0 = tp_partial._local_step(*args)
        np.testing.assert_allclose(res.A, res0.A, atol=1e-10)
        np.testing.assert_allclose(res.b, res0.b, atol=1e-10)
        assert res.scale == pytest.approx(res0.scale, rel=1e-10)
        assert res.residual == pytest.approx(res0.residual, rel=1e-7)
        np.testing.assert_allclose(res.singular_values, res0.singular_values, rtol=1e-8)
        assert share == pytest.approx(share0, rel=1e-10) and after == pytest.approx(after0, rel=1e-9)
        assert (trial is None) == (trial0 is None) and (new is None) == (new0 is None)
        if trial is not None:
            np.testing.assert_allclose(trial[0], trial0[0], rtol=1e-10, atol=1e-10 * np.abs(trial0[0]).max())
            np.testing.assert_allclose(trial[1], trial0[1], rtol=1e-10, atol=1e-10 * np.abs(trial0[1]).max())


@pytest.mark.parametrize("D", [2, 3])
@pytest.mark.parametrize("half_turn", [False, True])
def test_reconciled_frames_agree_with_numpy(D, half_turn, monkeypatch):
    from tpinfer.frame_relations import FrameRelation  # noqa: PLC0415

    rng = np.random.default_rng(D + 2 * half_turn)
    T = 60
    train = [{"a": Frame(rotation(rng, D), rng.normal(size=D)), "b": None} for _ in range(5)]
    for fr in train:  # b sits at one pose relative to a (up to a little noise)
        fr["b"] = fr["a"].compose(Frame(rotation(np.random.default_rng(9), D), np.ones(D) * 0.3))
    rel = FrameRelation.of("a", "b", train)
    turn = np.pi if half_turn else 0.7  # a new b turned from where a implies it (by half a turn: the scipy path)
    extra = Frame.from_yaw(turn, np.zeros(D), dim=D)
    frames = {"a": Frame(rotation(rng, D), rng.normal(size=D))}
    frames["b"] = frames["a"].compose(Frame(rel.rotation, rel.offset)).compose(extra)
    alpha = {("a", "b"): np.clip(np.linspace(-0.2, 1.2, T), 0.0, 1.0)}
    A, b = rec.reconciled_frames(("a", "b"), frames, (rel,), [("a", "b")], alpha)
    python(monkeypatch)
    A0, b0 = rec.reconciled_frames(("a", "b"), frames, (rel,), [("a", "b")], alpha)
    np.testing.assert_allclose(A, A0, atol=1e-12)
    np.testing.assert_allclose(b, b0, atol=1e-12)


@pytest.mark.parametrize("D", [2, 3])
def test_departures_agree_with_numpy(D):
    from tpinfer.frame_relations import FrameRelation, departures  # noqa: PLC0415

    rng = np.random.default_rng(20 + D)
    names = ("a", "b", "c")
    train = [{n: Frame(rotation(rng, D), rng.normal(size=D)) for n in names} for _ in range(6)]
    rels = [FrameRelation.of(x, y, train) for x, y in (("a", "b"), ("a", "c"), ("b", "c"))]
    for scaled in (False, True):  # a scaled frame: its relative pose is not orthogonal, the Python code takes it
        frames = {n: Frame(rotation(rng, D) * (1.5 if scaled and n == "c" else 1.0), rng.normal(size=D))
                  for n in names}
        got = departures(rels, frames)
        want = [r.departure(frames) for r in rels]
        for g, w in zip(got, want, strict=True):
            assert g["unseen"] == w["unseen"] and g["frames"] == w["frames"]
            assert g["offset_m"] == pytest.approx(w["offset_m"], rel=1e-12, abs=1e-15)
            assert g["turn_rad"] == pytest.approx(w["turn_rad"], rel=1e-9, abs=1e-9)
