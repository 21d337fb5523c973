"""Signature: the human's gesture shows where and how to sign (the object frame is observable).

DESIGN.md ("What a verdict must satisfy"): every task parameter success
depends on must be visible in the human movement. The Signature's object
frame (spot and writing direction) is shown by the human's point and stroke.
"""

from __future__ import annotations

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.generator import toolkit as D
from scenarios.layout.instance import instance_of
from scenarios.methods import make_method
from scenarios.tasks import get_task
from scenarios.tasks.signature import POINT_HEIGHT, STROKE_LENGTH


@pytest.fixture(scope="module")
def demos():
    return protocol.demonstrations("signature", 1, 0)


def _wrap_deg(angle: float) -> float:
    return float(np.degrees(np.arctan2(np.sin(angle), np.cos(angle))))


def _stroke(d) -> np.ndarray:
    ev = instance_of(d).events
    return d.human[D.step_of(ev["human_stroke"]):D.step_of(ev["human_stroke_end"]) + 1]


def test_events_order_and_the_recording(demos):
    for d in demos:
        ev = instance_of(d).events
        assert d.human.shape == (200, 3)
        assert 0.0 < ev["human_point"] < ev["human_point_end"] <= ev["human_stroke"] < ev["human_stroke_end"] < 1.0
        of = d.frames["object"]
        pointed = d.human[D.step_of(ev["human_point"])]
        assert np.linalg.norm(pointed - (of.b + [0, 0, D.PAPER_THICKNESS + POINT_HEIGHT])) < 0.005
        assert d.human[-1, 2] > pointed[2] + 0.02  # the hand lifts after the stroke


def test_the_stroke_runs_along_the_object_x_axis(demos):
    for d in demos:
        pts = _stroke(d)
        centred = pts[:, :2] - pts[:, :2].mean(axis=0)
        direction = np.linalg.svd(centred, full_matrices=False)[2][0]
        direction *= np.sign(direction @ (pts[-1, :2] - pts[0, :2]))  # from the spot on
        err = _wrap_deg(np.arctan2(direction[1], direction[0]) - d.frames["object"].yaw())
        assert abs(err) < 3.0, f"demo {instance_of(d).demo}: the stroke runs {err:.1f} deg off the signing line"
        length = np.linalg.norm(pts[-1, :2] - pts[0, :2])
        assert STROKE_LENGTH[0] - 0.005 < length < STROKE_LENGTH[1] + 0.005
        height = pts[:, 2] - (D.TABLE_Z + D.PAPER_THICKNESS)
        assert np.all(np.abs(height - POINT_HEIGHT) < 0.005)  # drawn just above the paper


def test_tp_planar_infers_the_signing_yaw(demos):
    """Test 2 on the nine demonstrations of seed 0: median yaw error <= 5 deg, better than the training mean."""
    task = get_task("signature")
    errors, baseline = [], []
    for k in range(1, len(demos) + 1):
        train, test = protocol.split(demos, k, "test2")
        method = make_method("tp-planar", task=task)
        method.fit(train)
        pred = method.predict(test, {"human": test.frames["human"], "robot": test.frames["robot"]})
        true_yaw = test.frames["object"].yaw()
        errors.append(abs(_wrap_deg(pred.frames["object"].yaw() - true_yaw)))
        rel = np.array([d.frames["object"].yaw() - d.frames["human"].yaw() for d in train])
        mean_yaw = test.frames["human"].yaw() + np.arctan2(np.sin(rel).mean(), np.cos(rel).mean())
        baseline.append(abs(_wrap_deg(mean_yaw - true_yaw)))
        assert np.linalg.norm(pred.frames["object"].b[:2] - test.frames["object"].b[:2]) < 0.01
    assert np.median(errors) <= 5.0, f"inferred yaw errors [deg]: {np.round(errors, 1)}"
    assert np.median(errors) < 0.5 * np.median(baseline)
