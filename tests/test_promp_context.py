"""ContextInteractionProMP: the interaction ProMP in the robot's frame, conditioned on the known frames.

The conditioning against the brute-force Gaussian conditional (full and partial observation), a synthetic
task whose robot target moves with a known frame and the robot's seat (followed on a layout outside the
training ones, where the world-frame ProMP is not), invariance to moving the whole scene, D = 2, partial
observation, the parameter contract, two demonstrations, typed errors and the registry's rule.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from scenarios.episode import known_frames
from scenarios.episode.split import episode_split
from scenarios.methods import fact_params, make_method, method_entry
from scenarios.methods.registry import REGISTRY
from scenarios.tasks import get_task
from tpinfer import (
    ContextInteractionProMP,
    DegenerateInputError,
    Demonstration,
    Frame,
    InsufficientDataError,
    InteractionProMP,
    NonFiniteError,
    NotFittedError,
    ParameterError,
    ShapeError,
    TPInferError,
    UnknownFrameError,
    clone,
)
from tpinfer.basis import step_covariance
from tpinfer.promp_context import context_vector

T = 200
GRASP, END = 100, T - 1  # the robot holds its cup at the middle step and places it at the end
CTX = ("human", "robot_cup")


def min_jerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def frame(yaw: float, b, D: int) -> Frame:
    return Frame.from_yaw(yaw, np.asarray(b, dtype=float)[:D], dim=D)


def layout(rng: np.random.Generator, D: int = 3, place: Frame | None = None) -> dict[str, Frame]:
    """A layout: the robot's seat, the human's seat and the robot's own cup.

    The robot sits along the table's far side (x in [-0.3, 0.3], facing -y within 10 degrees; or at ``place``,
    a pose never seen in training); the human sits across the table, drawn independently (x in [-0.3, 0.3],
    facing +y within 30 degrees), so the human's movement does not tell where the robot sits; the robot's
    cup stands 0.2-0.35 m ahead of the robot, up to 0.2 m to either side.
    """
    robot = frame(-np.pi / 2 + rng.uniform(-0.17, 0.17), [rng.uniform(-0.3, 0.3), rng.uniform(0.3, 0.4), 0.75], D)
    if place is not None:
        robot = place
    human = frame(np.pi / 2 + rng.uniform(-0.5, 0.5), [rng.uniform(-0.3, 0.3), rng.uniform(-0.4, -0.3), 0.75], D)
    rel_cup = frame(0.0, [rng.uniform(0.2, 0.35), rng.uniform(-0.2, 0.2), 0.0], D)
    return {"robot": robot, "human": human, "robot_cup": robot.compose(rel_cup)}


def demo(rng: np.random.Generator, frames: dict[str, Frame], noise: float = 5e-4) -> Demonstration:
    """The human takes its cup (always at the same spot of its side) and carries it to a spot ahead of it;
    meanwhile the robot fetches its own cup (at ``robot_cup``) and then places it on (3-D) or just before (2-D)
    the human's. Piecewise minimum jerk through those points: linear in them."""
    D = frames["robot"].dim
    human_f = frames["human"]
    rest, take = human_f.apply(np.array([0.1, 0.1, 0.05])[:D]), human_f.apply(np.array([0.3, 0.2, 0.0])[:D])
    spot = human_f.apply(np.array([rng.uniform(0.25, 0.4), rng.uniform(-0.15, 0.15), 0.0])[:D])
    home = frames["robot"].apply(np.array([0.1, 0.0, 0.2])[:D])
    cup = frames["robot_cup"].b
    place = spot + human_f.A @ (np.array([0.0, 0.0, 0.1]) if D == 3 else np.array([-0.06, 0.0]))
    mj = min_jerk(GRASP + 1)[:, None]

    def legs(a, b, c):
        return np.concatenate([a + mj * (b - a), (b + mj * (c - b))[1:]])[:T]

    human = legs(rest, take, spot) + noise * rng.standard_normal((T, D))
    robot = legs(home, cup, place) + noise * rng.standard_normal((T, D))
    gripper = (np.arange(T) >= GRASP).astype(float)
    return Demonstration(human, robot, {**frames, "object": Frame(np.eye(D), spot)}, gripper, duration=4.0)


def dataset(seed: int = 0, n: int = 20, D: int = 3):
    """``n`` training demonstrations, each on its own layout, and a test one on a layout outside them
    (the robot seated 0.7 m further along the table than any training seat)."""
    rng = np.random.default_rng(seed)
    train = [demo(rng, layout(rng, D)) for _ in range(n)]
    test = demo(rng, layout(rng, D, place=frame(-np.pi / 2, [1.0, 0.35, 0.75], D)))
    return train, test


def known(test: Demonstration) -> dict[str, Frame]:
    return {name: test.frames[name] for name in ("robot", *CTX)}


def dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b))


@pytest.fixture(scope="module")
def data():
    return dataset()


@pytest.fixture(scope="module")
def fitted(data):
    return ContextInteractionProMP(context_frames=CTX).fit(data[0])


# ----------------------------------------------------------------------------- maths
def brute_force(model: ContextInteractionProMP, y_local: np.ndarray, c: np.ndarray, phase: float = 1.0):
    """The weight posterior as the textbook Gaussian conditional of ``[w_h; w_r]`` on ``(D, c)``.

    ``z = [w; c] ~ N(mean_, cov_)``, ``D = H w_h + ε`` with ``H = I_D ⊗ Φ_o`` (dimension-major) and
    ``ε ~ N(0, σ² I)``: ``μ_w + Σ_wb Σ_bb⁻¹ (b - μ_b)``, ``Σ_ww - Σ_wb Σ_bb⁻¹ Σ_bw`` with ``b = [D; c]``.
    """
    D, B = model.dim_, model.n_basis
    nh, n = D * B, 2 * D * B
    phi_o = model.basis(np.linspace(0.0, phase, y_local.shape[0]))
    H = np.kron(np.eye(D), phi_o)  # (m, nh)
    mu, S = model.mean_, model.cov_
    G = np.zeros((H.shape[0] + S.shape[0] - n, S.shape[0]))  # b = G z + noise
    G[:H.shape[0], :nh] = H
    G[H.shape[0]:, n:] = np.eye(S.shape[0] - n)
    noise = np.zeros(G.shape[0])
    noise[:H.shape[0]] = model.obs_noise
    S_bb = G @ S @ G.T + np.diag(noise)
    S_wb = S[:n] @ G.T
    b = np.concatenate([y_local.T.reshape(-1), c])
    mean = mu[:n] + S_wb @ np.linalg.solve(S_bb, b - G @ mu)
    cov = S[:n, :n] - S_wb @ np.linalg.solve(S_bb, S_wb.T)
    return mean, cov


@pytest.mark.parametrize("phase", [None, 0.6])
def test_the_conditioning_is_the_gaussian_conditional_on_the_human_and_the_context(fitted, data, phase):
    _, test = data
    ref = test.frames["robot"]
    human = test.human if phase is None else test.human[:120]
    pred = fitted.predict(human, known(test), phase=phase)
    c = fitted.context(known(test))
    assert c.shape == (10,) and len(fitted.context_names_) == 10
    np.testing.assert_allclose(c[:3], ref.apply_inverse(test.frames["human"].b), atol=1e-12)
    mean, cov = brute_force(fitted, ref.apply_inverse(human), c, 1.0 if phase is None else phase)
    D, B = 3, fitted.n_basis
    phi = fitted.basis(np.linspace(0.0, 1.0, T))
    robot_local = phi @ mean[D * B:].reshape(D, B).T
    np.testing.assert_allclose(ref.apply_inverse(pred.robot), robot_local, atol=1e-8)
    np.testing.assert_allclose(ref.apply_inverse(pred.info["human"]), phi @ mean[:D * B].reshape(D, B).T, atol=1e-8)
    local_cov = np.linalg.inv(ref.A) @ pred.robot_cov @ np.linalg.inv(ref.A).T
    np.testing.assert_allclose(local_cov, step_covariance(phi, cov[D * B:, D * B:]), rtol=1e-6, atol=1e-13)


def test_without_context_in_the_world_frame_it_is_the_interaction_promp(data):
    train, test = data
    world = {"robot": Frame.identity(3)}
    train = [Demonstration(d.human, d.robot, world, d.gripper, d.duration) for d in train]
    ours = ContextInteractionProMP(frame="robot").fit(train)
    theirs = InteractionProMP().fit(train)
    for kw in ({}, {"phase": 0.5}):
        human = test.human if not kw else test.human[:100]
        a, b = ours.predict(human, world, **kw), theirs.predict(human, **kw)
        np.testing.assert_allclose(a.robot, b.robot, atol=1e-9)
        np.testing.assert_allclose(a.robot_cov, b.robot_cov, rtol=1e-6, atol=1e-14)
        np.testing.assert_array_equal(a.gripper, b.gripper)


def test_context_variables_are_the_origin_and_the_yaw_in_the_frame():
    ref = Frame.from_yaw(0.3, [1.0, 2.0, 0.5])
    other = Frame.from_yaw(0.3 + 2.9, ref.apply(np.array([0.4, -0.1, 0.2])))
    c = context_vector(ref, [other])
    np.testing.assert_allclose(c, [0.4, -0.1, 0.2, np.cos(2.9), np.sin(2.9)], atol=1e-12)
    np.testing.assert_allclose(context_vector(ref, [other], yaw=False), [0.4, -0.1, 0.2], atol=1e-12)
    two = context_vector(Frame.from_yaw(-1.0, [0.0, 0.0], dim=2), [Frame.from_yaw(2.5, [1.0, 0.0], dim=2)])
    np.testing.assert_allclose(two, [np.cos(1.0), np.sin(1.0), np.cos(3.5), np.sin(3.5)], atol=1e-12)
    model = ContextInteractionProMP(context_frames=("human",), context_yaw=False)
    assert model._context_labels(3) == ("human.x", "human.y", "human.z")
    assert ContextInteractionProMP(context_frames=("a", "b"))._context_labels(2) == (
        "a.x", "a.y", "a.cos", "a.sin", "b.x", "b.y", "b.cos", "b.sin")


# ------------------------------------------------------------------- generalisation
def test_it_follows_a_known_frame_on_a_layout_outside_training_and_the_world_promp_does_not(data, fitted):
    """The robot sits 0.7 m further along the table than in any training layout, its cup with it."""
    train, test = data
    robot_b = np.array([d.frames["robot"].b for d in train])
    assert np.min(np.linalg.norm(robot_b - test.frames["robot"].b, axis=1)) > 0.6  # a seat nobody sat on
    ours = fitted.predict(test.human, known(test))
    world = InteractionProMP().fit(train).predict(test.human)
    # the robot's own cup, a known frame that moved with the robot's seat: only the robot's frame finds it
    assert dist(ours.robot[GRASP], test.robot[GRASP]) < 0.01 < 0.5 < dist(world.robot[GRASP], test.robot[GRASP])
    # the human's cup, seen in the human's movement: both find it
    assert dist(ours.robot[END], test.robot[END]) < 0.01 and dist(world.robot[END], test.robot[END]) < 0.01
    assert dist(ours.robot[GRASP], test.frames["robot_cup"].b) < 0.01
    # the robot's cup alone: without it as context the robot's frame cannot tell where it stands
    no_cup = ContextInteractionProMP(context_frames=("human",)).fit(train).predict(test.human, known(test))
    assert dist(no_cup.robot[GRASP], test.robot[GRASP]) > 3 * dist(ours.robot[GRASP], test.robot[GRASP])


def test_moving_the_whole_scene_leaves_the_prediction_in_the_robot_frame_unchanged(data, fitted):
    train, test = data
    rng = np.random.default_rng(5)
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    move = Frame(q * np.sign(np.linalg.det(q)), [2.0, -1.0, 0.3])  # any rigid motion, not only about z

    def moved(d: Demonstration) -> Demonstration:
        return Demonstration(move.apply(d.human), move.apply(d.robot),
                             {k: move.compose(f) for k, f in d.frames.items()}, d.gripper, d.duration)

    other = ContextInteractionProMP(context_frames=CTX).fit([moved(d) for d in train])
    mtest = moved(test)
    for kw, human in (({}, test.human), ({"phase": "auto", "sample_dt": 0.02}, test.human[:120])):
        a = fitted.predict(human, known(test), **kw)
        b = other.predict(move.apply(human), known(mtest), **kw)
        ra, rb = test.frames["robot"], mtest.frames["robot"]
        np.testing.assert_allclose(ra.apply_inverse(a.robot), rb.apply_inverse(b.robot), atol=1e-8)
        np.testing.assert_allclose(np.linalg.inv(ra.A) @ a.robot_cov @ np.linalg.inv(ra.A).T,
                                   np.linalg.inv(rb.A) @ b.robot_cov @ np.linalg.inv(rb.A).T, atol=1e-12)
        assert a.info["phase"] == pytest.approx(b.info["phase"])


def test_two_dimensional_scenes():
    train, test = dataset(seed=2, n=16, D=2)
    model = ContextInteractionProMP(context_frames=CTX).fit(train)
    assert model.dim_ == 2 and model.context_.shape == (16, 8)
    ours = model.predict(test.human, known(test))
    world = InteractionProMP().fit(train).predict(test.human)
    assert ours.robot.shape == (T, 2) and ours.robot_cov.shape == (T, 2, 2)
    assert dist(ours.robot[GRASP], test.robot[GRASP]) < 0.01 < 0.2 < dist(world.robot[GRASP], test.robot[GRASP])
    assert dist(ours.robot[END], test.robot[END]) < 0.01
    part = model.predict(test.human[:170], known(test), phase="auto", sample_dt=test.duration / (T - 1))
    assert dist(part.robot[GRASP], test.robot[GRASP]) < 0.01 and dist(part.robot[END], test.robot[END]) < 0.02


def test_partial_observation_returns_the_whole_movement_the_phase_and_the_human(fitted, data):
    _, test = data
    dt = test.duration / (T - 1)
    for n in (120, 170):  # past the robot's grasp; most of the way to the human's spot
        pred = fitted.predict(test.human[:n], known(test), phase="auto", sample_dt=dt)
        assert pred.robot.shape == (T, 3) and pred.robot_cov.shape == (T, 3, 3) and pred.gripper.shape == (T,)
        assert pred.info["phase"] == pytest.approx((n - 1) / (T - 1), abs=0.03) and pred.info["n_observed"] == n
        assert pred.info["human"].shape == (T, 3) and dist(pred.robot[GRASP], test.robot[GRASP]) < 0.01
        np.testing.assert_array_equal(pred.gripper, fitted.gripper_)
    assert dist(pred.robot[END], test.robot[END]) < 0.025 and dist(pred.info["human"][END], test.human[END]) < 0.025
    pos_only = fitted.predict(test.human[:120], known(test), phase="auto")
    assert pos_only.info["phase"] == pytest.approx(119 / 199, abs=0.03)
    given = fitted.predict(test.human[:120], known(test), phase=119 / 199)
    assert given.info["phase"] == pytest.approx(119 / 199)
    # the partial posterior of the whole movement is the full one
    whole = fitted.predict(test.human, known(test), phase=1.0)
    np.testing.assert_allclose(whole.robot, fitted.predict(test.human, known(test)).robot, atol=1e-8)
    assert fitted.supports_partial is True


def test_the_gripper_schedule_is_the_training_mean(fitted, data):
    train, test = data
    expected = (np.mean([d.gripper for d in train], axis=0) >= 0.5).astype(float)
    np.testing.assert_array_equal(fitted.predict(test.human, known(test)).gripper, expected)


# ----------------------------------------------------------------------- contract
OTHER = {"frame": "base", "context_frames": ("human",), "context_yaw": False, "n_basis": 12, "width": 0.05,
         "ridge": 1e-5, "obs_noise": 2e-5, "cov_reg": 2e-4, "context_reg": 4e-4, "yaw_reg": 3e-2}
assert all(v != inspect.signature(ContextInteractionProMP).parameters[k].default for k, v in OTHER.items())


def test_the_parameter_contract(data):
    est = ContextInteractionProMP()
    names = list(inspect.signature(ContextInteractionProMP.__init__).parameters)[1:]
    assert list(est.get_params()) == names == list(OTHER)
    assert repr(est) == "ContextInteractionProMP()"
    for name, value in OTHER.items():
        before = est.get_params()
        assert est.set_params(**{name: value}) is est and est.get_params()[name] == value
        assert f"{name}=" in repr(est)
        est.set_params(**{name: before[name]})
    with pytest.raises(ParameterError, match="no parameter 'bogus'"):
        est.set_params(bogus=1)
    with pytest.raises(ParameterError, match="context_reg"):
        est.set_params(n_basis=10, context_reg=-1.0)
    assert est.n_basis == 15  # a refused value changes nothing
    train, test = data
    a = ContextInteractionProMP(context_frames=list(CTX), n_basis=12).fit(train)
    assert a.context_frames == list(CTX)  # stored unchanged
    b = clone(a)
    assert not hasattr(b, "mean_") and b.get_params() == a.get_params()
    pa, pb = a.predict(test.human, known(test)), b.fit(train).predict(test.human, known(test))
    np.testing.assert_array_equal(pa.robot, pb.robot)
    np.testing.assert_array_equal(pa.robot_cov, pb.robot_cov)
    assert a.fit(train) is a


def test_fits_and_predicts_from_two_demonstrations(data):
    train, test = data
    model = ContextInteractionProMP(context_frames=CTX).fit(train[:2])
    for pred in (model.predict(test.human, known(test)), model.predict(test.human[:80], known(test), phase="auto")):
        assert pred.robot.shape == (T, 3) and np.all(np.isfinite(pred.robot)) and np.all(np.isfinite(pred.robot_cov))


# -------------------------------------------------------------------------- errors
@pytest.mark.parametrize("kwargs, match", [
    ({"context_frames": "human"}, r"tuple of frame names, e\.g\. \('human',\)"),
    ({"context_frames": ("human", "human")}, "names a frame twice"),
    ({"context_frames": ("robot",)}, "drop it from context_frames"),
    ({"context_frames": ("human", 3)}, "frame names"),
    ({"frame": ""}, "frame must be a frame name"),
    ({"context_yaw": "yes"}, "context_yaw must be True or False"),
    ({"context_reg": 0.0}, "context_reg must be a finite number > 0"),
    ({"yaw_reg": float("nan")}, "yaw_reg"),
    ({"cov_reg": -1.0}, "cov_reg"),
    ({"n_basis": 1}, "n_basis"),
    ({"obs_noise": 1e-320}, "increase obs_noise"),
])
def test_bad_parameters_say_what_to_fix(kwargs, match):
    with pytest.raises(TPInferError, match=match):
        ContextInteractionProMP(**kwargs)


def test_bad_inputs_are_typed_errors_that_say_what_to_fix(fitted, data):
    train, test = data
    kn = known(test)
    with pytest.raises(NotFittedError, match="call fit"):
        ContextInteractionProMP().predict(test.human, kn)
    with pytest.raises(NotFittedError):
        ContextInteractionProMP().context(kn)
    with pytest.raises(UnknownFrameError, match=r"lacks 'robot_cup'.*pass known_frames.*'robot', 'human', 'robot_cup'"):
        fitted.predict(test.human, {"robot": kn["robot"], "human": kn["human"]})
    with pytest.raises(UnknownFrameError, match="lacks 'robot', 'human', 'robot_cup'"):
        fitted.predict(test.human)
    with pytest.raises(ShapeError, match="known_frames must be a mapping"):
        fitted.predict(test.human, [kn["robot"]])
    with pytest.raises(ShapeError, match=r"known_frames\['human'\] must be a tpinfer.Frame"):
        fitted.predict(test.human, {**kn, "human": np.eye(4)})
    with pytest.raises(ShapeError, match="D = 2 frame.*fitted on D = 3"):
        fitted.predict(test.human, {**kn, "robot_cup": Frame.identity(2)})
    with pytest.raises(ShapeError, match="expected D in"):
        fitted.predict(test.human[:, :2], kn)
    with pytest.raises(ShapeError, match="phase='auto'"):
        fitted.predict(test.human[:150], kn)
    bad = test.human.copy()
    bad[3, 1] = np.nan
    with pytest.raises(NonFiniteError, match="non-finite"):
        fitted.predict(bad, kn)
    with pytest.raises(ParameterError, match="phase must be None, 'auto'"):
        fitted.predict(test.human[:50], kn, phase="half")
    with pytest.raises(ParameterError, match=r"phase must lie in \(0, 1\]"):
        fitted.predict(test.human[:50], kn, phase=1.5)
    with pytest.raises(ParameterError, match="sample_dt"):
        fitted.predict(test.human[:50], kn, phase="auto", sample_dt=-1.0)
    with pytest.raises(ShapeError, match="at least 2 time steps"):
        fitted.predict(test.human[:1], kn, phase="auto")
    with pytest.raises(InsufficientDataError, match="at least 2"):
        ContextInteractionProMP(context_frames=CTX).fit(train[:1])
    lacking = Demonstration(train[1].human, train[1].robot, {"robot": train[1].frames["robot"]}, train[1].gripper)
    with pytest.raises(UnknownFrameError, match="demonstration 1: missing frame 'human'"):
        ContextInteractionProMP(context_frames=CTX).fit([train[0], lacking, train[2]])
    with pytest.raises(ParameterError, match="n_basis = 15 exceeds the 10 steps"):
        short = [Demonstration(d.human[:10], d.robot[:10], d.frames) for d in train[:3]]
        ContextInteractionProMP().fit(short)
    upright = Frame(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]), [0.5, 0.0, 0.8])
    with pytest.raises(DegenerateInputError, match="context_yaw=False"):
        fitted.predict(test.human, {**kn, "robot_cup": upright})


# ------------------------------------------------------------------------ registry
def test_registered_as_a_baseline_reading_the_known_frames_of_the_task():
    entry = method_entry("promp-context")
    assert entry.group == "baseline" and entry.estimator == "tpinfer:ContextInteractionProMP"
    assert 0 < len(entry.help) < 80 and entry.color not in {p.color for n, p in REGISTRY.items() if n != entry.name}
    cup = make_method("promp-context", task=get_task("cuppile")).model
    assert isinstance(cup, ContextInteractionProMP)
    assert cup.frame == "robot" and tuple(cup.context_frames) == ("human", "robot_cup")
    assert make_method("promp-context", task=get_task("drink")).model.context_frames == ("human",)
    given = make_method("promp-context(context_frames=())", task=get_task("tower")).model
    assert given.context_frames == ()
    facts = get_task("tower").facts
    assert fact_params(ContextInteractionProMP, facts, {"frame": "human"}) == {"context_frames": ("robot", "robot_cup")}
    assert fact_params(ContextInteractionProMP, None, {}) == {}
    assert fact_params(InteractionProMP, facts, {}) == {}


def test_test3_on_a_default_layout_the_grasp_follows_the_robots_own_cup():
    """Cuppile, Test 3 (fitted on positions 1-4, predicting position 5, where the robot sits on the other long
    side): the context ProMP reaches the robot's own cup and stays within the arm's reach; the world one does
    not (no physics, development seed 0)."""
    task = get_task("cuppile")
    train, test = episode_split(task, 5, 1, "test3", 0)
    grasp = int(np.argmax(test.gripper >= 0.5))
    base = test.frames["robot"].b
    preds = {m: make_method(m, task=task).fit(train).predict(test, known_frames(task, test))
             for m in ("promp", "promp-context")}
    ours, world = preds["promp-context"].robot, preds["promp"].robot
    assert dist(ours[grasp], test.robot[grasp]) < 0.03 < 0.2 < dist(world[grasp], test.robot[grasp])
    assert np.linalg.norm(ours - base, axis=1).max() < 0.9 < np.linalg.norm(world - base, axis=1).max()
