"""Every user-caused bad input to the core gives a typed TPInferError that says what is wrong."""

import numpy as np
import pytest

from tpinfer import (
    DegenerateInputError,
    Demonstration,
    Frame,
    InsufficientDataError,
    MeanTrajectory,
    NonFiniteError,
    NotARotationError,
    NotFittedError,
    ParameterError,
    ShapeError,
    TPInference,
    TPInferError,
    UnknownFrameError,
)

T = 40


def demos(n=4, D=3, seed=0, A=None):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)
    out = []
    for i in range(n):
        fr = {k: Frame.from_yaw(rng.uniform(-1, 1), rng.normal(size=D), dim=D) for k in ("human", "object", "robot")}
        if A is not None and i == 2:
            fr["object"] = Frame(A, np.zeros(D))
        loc = np.stack([np.sin(3 * t), t**2, 0.3 * t], axis=1)[:, :D] + rng.normal(scale=0.01, size=(T, D))
        out.append(Demonstration(fr["human"].apply(loc), fr["robot"].apply(loc), fr,
                                 meta={"name": f"pos1-demo{i + 1}"}))
    return out


def raises(err, match, fn, *args, **kw):
    with pytest.raises(err, match=match) as info:
        fn(*args, **kw)
    assert isinstance(info.value, TPInferError)
    return info.value


def test_fit_bad_training_sets():
    d = demos()
    raises(InsufficientDataError, "at least 2", TPInference().fit, d[:1])
    raises(InsufficientDataError, "at least 2", MeanTrajectory().fit, d[:1])
    short = d[1].resampled(T - 5)
    raises(ShapeError, "demonstration 1\\[pos1-demo2\\]: 35 steps .* resample", TPInference().fit, [d[0], short])
    flat = demos(n=2, D=2)
    raises(ShapeError, "demonstration 1\\[pos1-demo2\\]: D = 2", TPInference().fit, [d[0], flat[1]])
    raises(ShapeError, "Demonstration", TPInference().fit, [d[0], "not a demo"])
    raises(ShapeError, "sequence of tpinfer.Demonstration", TPInference().fit, 42)
    raises(ShapeError, "sequence of tpinfer.Demonstration", MeanTrajectory().fit, None)
    raises(UnknownFrameError, "missing frame 'cup'", TPInference(human_frames=("human", "cup")).fit, d)


def test_demonstration_with_nan_names_demo_and_field():
    d = demos()[0]
    h = d.human.copy()
    h[7, 1] = np.nan
    e = raises(NonFiniteError, "pos1-demo9.*human.*index \\(7, 1\\)", Demonstration, h, d.robot, d.frames,
               meta={"name": "pos1-demo9"})
    assert "interpolate" in str(e)


def test_bad_parameters():
    d = demos()
    for kw in ({"reg": 0.0}, {"reg": -1e-3}, {"reg": np.nan}, {"n_keep": 0}, {"n_keep": 4},
               {"planar_axis": "q"}, {"planar_axis": "z", "reflection": True}, {"gripper_threshold": 1.5},
               {"human_frames": "human"}, {"robot_frames": ()}):
        raises(ParameterError, None, TPInference(**kw).fit, d)
    raises(ParameterError, "planar_axis needs D = 3", TPInference(planar_axis="z").fit, demos(D=2))
    raises(ParameterError, "reg", MeanTrajectory(reg=-1.0).fit, d)


def test_predict_bad_human_and_frames():
    d = demos()
    m = TPInference().fit(d)
    known = {"robot": d[0].frames["robot"]}
    raises(NotFittedError, "fit", TPInference().infer_frames, d[0].human)
    raises(ShapeError, "resample", m.predict, d[0].human[:-1], known)
    raises(ShapeError, "human", m.predict, d[0].human[:, :2], known)
    raises(ShapeError, "human", m.predict, d[0].human.ravel(), known)
    bad = d[0].human.copy()
    bad[3, 0] = np.inf
    raises(NonFiniteError, "human", m.predict, bad, known)
    raises(UnknownFrameError, "'robot'.*known_frames", m.predict, d[0].human)
    raises(ShapeError, "known_frames\\['robot'\\] must be a tpinfer.Frame", m.predict, d[0].human, {"robot": np.eye(3)})
    raises(ShapeError, "known_frames\\['robot'\\] has D = 2", m.predict, d[0].human, {"robot": Frame.identity(2)})
    raises(ShapeError, "mapping", m.predict, d[0].human, [Frame.identity(3)])
    mt = MeanTrajectory().fit(d)
    raises(ShapeError, "resample", mt.predict, d[0].human[:-1])
    raises(NonFiniteError, "human", mt.predict, bad)


def test_non_rotation_training_frame_where_a_rotation_is_required():
    d = demos(A=np.diag([1.0, 2.0, 1.0]))
    m = TPInference().fit(d)  # general frames are accepted for learning...
    e = raises(NotARotationError, "demonstration 2, frame 'object'", m.predict, d[0].human,
               {"robot": d[0].frames["robot"]})
    assert "known_frames" in str(e)  # ...and the message says how to avoid inferring it
    p = m.predict(d[0].human, known_frames=d[0].frames)  # given, it need not be inferred
    assert p.info["inferred"] == ()


def test_degenerate_human_movement():
    d = demos()
    m = TPInference().fit(d)
    line = np.linspace(0, 1, T)[:, None] * np.array([1.0, 2.0, 0.5])  # collinear: rotation about it undetermined
    raises(DegenerateInputError, "inferring frame 'human'.*undetermined", m.infer_frames, line)
    raises(DegenerateInputError, "equal", m.infer_frames, np.ones((T, 3)))


def test_no_linalg_errors_leak():
    """Near-singular but valid inputs never surface a numpy LinAlgError."""
    d = demos()
    m = TPInference(reg=1e-12).fit(d)
    try:
        m.predict(d[0].human, known_frames={"robot": Frame(np.diag([1.0, 1.0, 1e-9]), np.zeros(3))})
    except np.linalg.LinAlgError as exc:  # pragma: no cover - the failure this test guards against
        pytest.fail(f"LinAlgError leaked: {exc}")
    except TPInferError:
        pass
