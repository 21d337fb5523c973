"""Compare tpinfer's InteractionProMP with ProMP conditioning built on the published ``movement_primitives``.

    pip install movement-primitives   # not a project dependency; only for this script
    python studies/promp_check/promp_reference_timing.py [--repeats 200]

Same data (9 synthetic interactions x 200 steps, human and robot stacked to
6 dimensions), same basis (``movement_primitives``' normalised RBFs, 15 per
dimension, overlap 0.7), same ridge, covariance regularisation and observation
noise. Timed with BLAS pinned to one thread; medians in [ms]:

- ``lib_sequential``: the library's own API, ``ProMP.condition_position``
  once per observed step (200 calls; the robot dimensions get a 1e6 m^2
  variance, i.e. they are unobserved);
- ``lib_eq42``: eq 4.2 as written on the library's basis matrix
  (``_rbfs_nd_sequence``), inverting the 600 x 600 ``Σ_D + H Σ_w Hᵀ`` per call;
- ``lib_eq42_pregain``: the same with the gain ``Σ_w Hᵀ (Σ_D + H Σ_w Hᵀ)⁻¹``
  and the per-step posterior covariance precomputed once (the careful
  version: predict is a gain product plus the library's
  ``trajectory_from_weights``, which rebuilds its basis matrix each call);
- ``tpinfer``: ``InteractionProMP.predict`` (small form, precomputed in fit).

It also checks that all of them predict the same robot trajectory.
"""

from __future__ import annotations

import argparse

import numpy as np
from threadpoolctl import threadpool_limits

from scenarios.bench import median_ms
from scenarios.bench.methods import synthetic_demos
from tpinfer import InteractionProMP


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    from movement_primitives.promp import ProMP

    rng = np.random.default_rng(0)
    train = synthetic_demos(rng, pattern=0)
    test = synthetic_demos(rng, n=1, pattern=0)[0]
    T, D, B = 200, 3, 15
    ridge, cov_reg, s2 = 1e-6, 1e-4, 1e-5
    ts = np.linspace(0.0, 1.0, T)

    ours = InteractionProMP(n_basis=B, ridge=ridge, cov_reg=cov_reg, obs_noise=s2).fit(train)

    lib = ProMP(n_dims=2 * D, n_weights_per_dim=B)
    W = np.array([lib.weights(ts.copy(), np.concatenate([d.human, d.robot], axis=1), lmbda=ridge) for d in train])
    mean = W.mean(axis=0)
    cov = np.cov(W, rowvar=False, bias=True) + cov_reg * np.eye(W.shape[1])
    lib.from_weight_distribution(mean, cov)
    psi = lib._rbfs_nd_sequence(ts.copy())  # (6 B, 6 T)
    H = psi[:, : D * T].T  # human rows of the observation matrix (D T, 6 B)

    def lib_eq42(y: np.ndarray) -> np.ndarray:
        s_hw = H @ cov
        gain = np.linalg.solve(s2 * np.eye(D * T) + s_hw @ H.T, s_hw).T
        w = mean + gain @ (y.T.reshape(-1) - H @ mean)
        _ = cov - gain @ s_hw
        return lib.trajectory_from_weights(ts, w)[:, D:]

    s_hw = H @ cov
    pre_gain = np.linalg.solve(s2 * np.eye(D * T) + s_hw @ H.T, s_hw).T
    post_cov = cov - pre_gain @ s_hw
    rows = psi[D * B:, D * T:]  # robot block of the basis

    c = post_cov[D * B:, D * B:].reshape(D, B, D, B)
    step_cov = np.einsum("bt,dbec,ct->tde", rows[:B, :T], c, rows[:B, :T])  # per-step covariance, precomputed

    def lib_pregain(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = mean + pre_gain @ (y.T.reshape(-1) - H @ mean)
        return lib.trajectory_from_weights(ts, w)[:, D:], step_cov.copy()

    big = np.full(2 * D, 1e6)
    big[:D] = s2

    def lib_sequential(y: np.ndarray) -> np.ndarray:
        p = lib
        for t in range(T):
            obs = np.concatenate([y[t], np.zeros(D)])
            p = p.condition_position(obs, y_cov=np.diag(big), t=ts[t], t_max=1.0)
        return p.mean_trajectory(ts)[:, D:]

    y = test.human
    ref = ours.predict(y).robot
    print(f"max |per-step covariance lib - tpinfer|: {np.abs(step_cov - ours.predict(y).robot_cov).max():.2e} m^2")
    for name, fn in (("lib_eq42", lambda: lib_eq42(y)), ("lib_eq42_pregain", lambda: lib_pregain(y)[0]),
                     ("lib_sequential", lambda: lib_sequential(y))):
        diff = np.abs(fn() - ref).max()
        print(f"max |{name} - tpinfer| robot mean: {diff:.2e} m")

    with threadpool_limits(limits=1):
        figs = {
            "tpinfer": median_ms(lambda: ours.predict(y), repeats=args.repeats),
            "lib_eq42_pregain": median_ms(lambda: lib_pregain(y), repeats=args.repeats),
            "lib_eq42": median_ms(lambda: lib_eq42(y), repeats=max(5, args.repeats // 10)),
            "lib_sequential": median_ms(lambda: lib_sequential(y), repeats=max(5, args.repeats // 20)),
        }
    for name, ms in figs.items():
        print(f"{name:>18}: {ms:9.4f} ms   ratio to tpinfer {ms / figs['tpinfer']:8.1f}")


if __name__ == "__main__":
    main()
