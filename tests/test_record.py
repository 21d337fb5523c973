"""The one episode record: every key whatever failed, JSON round trip, validation."""

import json

import pytest

from scenarios.episode.record import KEY_FIELDS, EpisodeRecord, RecordError, record_keys

DESIGN_KEYS = {"task", "position", "demo", "method", "protocol", "seed", "success", "predicates",
               "task_error_m", "rmse_m", "jerk", "sim_time_s", "wall_time_s", "failure"}
ID = {"task": "cuppile", "position": 1, "demo": 2, "method": "tp", "protocol": "test2", "seed": 0}


def test_a_failure_record_has_every_key():
    rec = EpisodeRecord.failed("method process died (exit code 1)", **ID)
    out = rec.to_json()
    assert set(out) == set(record_keys()) and DESIGN_KEYS <= set(out)
    assert out["success"] is False and out["failure"].startswith("method process died")
    assert out["task_error_m"] is None and out["predicates"] == {} and out["video"] is None


def test_json_round_trip_keeps_unknown_keys():
    rec = EpisodeRecord(**ID, success=True, predicates={"stacked": True}, task_error_m=0.001)
    obj = json.loads(json.dumps({**rec.to_json(), "from_the_future": [1, 2]}))
    back = EpisodeRecord.from_json(obj)
    assert back.extra == {"from_the_future": [1, 2]} and back.to_json() == obj
    assert back.key == tuple(ID[k] for k in KEY_FIELDS)


def test_success_needs_no_failure_and_nan_becomes_none():
    rec = EpisodeRecord(**ID, success=True, failure="tracking error", rmse_m=float("nan"))
    assert rec.success is False and rec.rmse_m is None
    json.dumps(rec.to_json(), allow_nan=False)


@pytest.mark.parametrize("bad", [{"position": "one"}, {"seed": 1.5}, {"task": 3}, {"rmse_m": "far"}])
def test_malformed_values_are_typed_errors(bad):
    with pytest.raises(RecordError):
        EpisodeRecord(**{**ID, **bad})


def test_from_json_names_missing_identity_keys():
    with pytest.raises(RecordError, match="demo"):
        EpisodeRecord.from_json({k: v for k, v in ID.items() if k != "demo"})


def test_mapping_access_for_older_callers():
    rec = EpisodeRecord(**ID)
    assert rec["task"] == "cuppile" and rec.get("nope", 7) == 7 and dict(rec)["demo"] == 2
    with pytest.raises(KeyError):
        rec["nope"]


def test_unseen_frame_relations_round_trip():
    rec = EpisodeRecord(**ID, unseen_frame_relations=[("robot", "robot_cup")])
    assert rec.unseen_frame_relations == [["robot", "robot_cup"]]
    back = EpisodeRecord.from_json(json.loads(json.dumps(rec.to_json())))
    assert back.unseen_frame_relations == [["robot", "robot_cup"]]
    assert EpisodeRecord(**ID).unseen_frame_relations is None  # a method that reports none
