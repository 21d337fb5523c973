"""The recommended preset chooses and predicts as the code before the speed work did (issue 24 item 5).

tests/fixtures/recommended_reference.npz holds four training sets and test movements with what the code of
commit 42aebfe made of them (tests/fixtures/make_recommended_reference.py): the λ and the frame estimator the
leave-one-out chose, every fold's frame score, the prediction from the whole movement (mean, covariance,
inferred frames) and from its first 70 % (phase estimated). The compiled kernels and the Python reference
(tpinfer.kernels off) must both give them to rounding.
"""

import ast
from pathlib import Path

import numpy as np
import pytest

from tpinfer import Demonstration, Frame, TPInferenceEM, kernels

REF = np.load(Path(__file__).parent / "fixtures" / "recommended_reference.npz")
CASES = sorted({k.split("/")[0] for k in REF.files})
#: Rounding: the predictions in [m] (a nanometre), the covariances in [m²], the frame scores in [m].
ATOL_M, ATOL_M2 = 1e-9, 1e-12


def case(name: str) -> tuple[list[Demonstration], Demonstration, dict, dict]:
    """(training set, test demonstration, the estimator's parameters, the known frames) of one stored case."""
    def g(key):
        return REF[f"{name}/{key}"]

    names = [str(n) for n in g("frame_names")]
    durations = [None if np.isnan(v) else float(v) for v in g("duration")]
    demos = [Demonstration(g("human")[n].astype(float), g("robot")[n].astype(float),
                           {nm: Frame(g("frames_A")[n, i].astype(float), g("frames_b")[n, i].astype(float))
                            for i, nm in enumerate(names)}, g("gripper")[n].astype(float), durations[n])
             for n in range(g("human").shape[0])]
    params = ast.literal_eval(str(g("params")))
    test = demos[-1]
    return demos[:-1], test, params, {str(n): test.frames[str(n)] for n in g("known")}


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "python"])
@pytest.mark.parametrize("name", CASES)
def test_the_recommended_preset_chooses_and_predicts_as_before(name, compiled, monkeypatch):
    if compiled and not kernels.available():
        pytest.skip("tpinfer.em_kernel was not built (no C compiler)")
    if not compiled:
        monkeypatch.setattr(kernels, "compiled", None)
    train, test, params, known = case(name)

    def g(key):
        return REF[f"{name}/{key}"]

    model = TPInferenceEM(**params).fit(train)
    assert model.frame_fit_ == str(g("frame_fit"))
    assert model.reg_weights_ == pytest.approx(float(g("reg")), rel=1e-9)
    np.testing.assert_allclose(model.reg_frame_scores_, g("scores"), rtol=0, atol=ATOL_M)
    pred = model.predict(test.human, known)
    np.testing.assert_allclose(pred.robot, g("predict_robot"), rtol=0, atol=ATOL_M)
    np.testing.assert_allclose(pred.robot_cov, g("predict_cov"), rtol=0, atol=ATOL_M2)
    inferred = [str(n) for n in g("inferred")]
    assert sorted(pred.info["inferred"]) == inferred
    np.testing.assert_allclose(np.stack([pred.frames[n].b for n in inferred]), g("predict_frames_b"), atol=ATOL_M)
    np.testing.assert_allclose(np.stack([pred.frames[n].A for n in inferred]), g("predict_frames_A"), atol=1e-9)
    part = model.predict(g("prefix").astype(float), known, phase="auto", sample_dt=0.01)
    assert part.info["phase"] == pytest.approx(float(g("partial_phase")), abs=1e-12)
    np.testing.assert_allclose(part.robot, g("partial_robot"), rtol=0, atol=ATOL_M)
