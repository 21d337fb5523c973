"""The typed task instance: validated when built, read by the tasks, round-tripped through JSON and npz."""

import json

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.data import npz as dataset
from scenarios.layout.instance import CarrySpan, InstanceError, ObjectSpec, TaskInstance, instance_of
from scenarios.tasks import get_task
from scenarios.tasks.cuppile import Cuppile
from tpinfer import ParameterError, TPInferError


@pytest.fixture(scope="module")
def inst():
    return instance_of(protocol.demonstrations("tower", 2, 0)[0])


def test_every_generated_demonstration_carries_its_instance(inst):
    assert isinstance(inst, TaskInstance) and (inst.task, inst.position, inst.demo) == ("tower", 2, 1)
    assert {o.name for o in inst.objects} == {"cup1", "cup2", "cup_r"} and inst.site == "held"
    assert set(inst.frames) == {"human", "robot", "object", "cup1", "cup2", "robot_cup"}
    assert inst.success_params == ("object",) and 0 <= inst.task_point < 200


def test_json_round_trip_is_exact(inst):
    d = json.loads(json.dumps(inst.to_dict()))
    assert d["schema"] == "tpinfer-instance/1"
    back = TaskInstance.from_dict(d)
    assert back == inst and back.to_dict() == inst.to_dict()


@pytest.mark.parametrize("field,value,match", [
    ("site", "elbow", "site"),
    ("robot_duration", -1.0, "robot_duration"),
    ("task_point", -3, "task_point"),
    ("shift_window", (0.1, 0.2), "shift_window"),
    ("events", {"robot_grasp": 1.7}, "robot_grasp"),
    ("success_params", ("cup9",), "success_params"),
    ("carries", (CarrySpan("ghost", 0.1, 0.5),), "ghost"),
    ("held_offset", (0.0, np.nan, 0.0), "held_offset"),
])
def test_a_wrong_field_is_a_typed_error_naming_it(inst, field, value, match):
    with pytest.raises(InstanceError, match=match):
        inst.replace(**{field: value})
    assert issubclass(InstanceError, TPInferError)


def test_objects_and_carries_are_validated(inst):
    with pytest.raises(InstanceError, match="kind"):
        inst.replace(objects=(ObjectSpec("x", "teapot", (0, 0, 0.75)),))
    with pytest.raises(InstanceError, match="pos"):
        inst.replace(objects=(ObjectSpec("x", "cup", (0, 0)),))
    with pytest.raises(InstanceError, match="unique"):
        inst.replace(objects=(ObjectSpec("x", "cup", (0, 0, 0)),) * 2)
    with pytest.raises(InstanceError, match="before grasp"):
        CarrySpan("x", 0.6, 0.2)


def test_from_dict_names_what_is_missing(inst):
    d = inst.to_dict()
    del d["objects"], d["task_point"]
    with pytest.raises(InstanceError, match="objects, task_point|task_point.*objects|objects"):
        TaskInstance.from_dict(d)
    with pytest.raises(InstanceError, match="schema"):
        TaskInstance.from_dict({**inst.to_dict(), "schema": "tpinfer-instance/99"})


def test_npz_round_trip_replays_the_same_world(tmp_path):
    task = get_task("drink")
    demos = protocol.demonstrations(task, 3, 0)
    dataset.save_demos(tmp_path / "d.npz", demos)
    loaded = dataset.load_demos(tmp_path / "d.npz")
    for a, b in zip(demos, loaded, strict=True):
        assert instance_of(a) == instance_of(b)
        assert task.scene(a) == task.scene(b)
        ra, rb = task.human_replay(a), task.human_replay(b)
        assert np.array_equal(ra.points, rb.points) and ra.carries == rb.carries
        assert np.array_equal(task.oracle_plan(a).points, task.oracle_plan(b).points)


def test_files_of_format_1_still_load_and_replay(tmp_path):
    """Format tpinfer-demos/1 stored the instance's fields as meta keys: converted when replayed."""
    task = get_task("cuppile")
    demo = protocol.demonstrations(task, 1, 0)[4]
    inst = instance_of(demo)
    legacy = {"task": "cuppile", "position": 1, "demo": 5, "setup": inst.setup.to_dict(),
              "robot_duration": inst.robot_duration, "events": dict(inst.events),
              "carries": [{"obj": c.obj, "grasp": c.grasp, "release": c.release} for c in inst.carries],
              "objects": [{"name": o.name, "kind": o.kind, "pos": list(o.pos), "yaw": o.yaw} for o in inst.objects],
              "placements": {k: list(v) for k, v in inst.placements.items()}, "task_point": inst.task_point,
              "shift_window": list(inst.shift_window), "site": inst.site, "held_offset": list(inst.held_offset)}
    names = list(demo.frames)
    np.savez(tmp_path / "old.npz", human=demo.human[None], robot=demo.robot[None], gripper=demo.gripper[None],
             duration=np.array([demo.duration]), position=np.array([1]), demo=np.array([5]),
             frame_names=np.array(names), frames_A=np.stack([demo.frames[n].A for n in names])[None],
             frames_b=np.stack([demo.frames[n].b for n in names])[None],
             meta_json=np.array([json.dumps(legacy)]), format=np.array("tpinfer-demos/1"))
    old = dataset.load_demos(tmp_path / "old.npz")[0]
    assert task.scene(old) == task.scene(demo) and task.task_point(old) == inst.task_point
    assert np.array_equal(task.human_replay(old).points, task.human_replay(demo).points)


def test_a_demonstration_without_an_instance_says_what_to_add():
    from tpinfer import Demonstration, Frame

    d = Demonstration(np.zeros((200, 3)), np.zeros((200, 3)), {"human": Frame(np.eye(3), np.zeros(3))},
                      meta={"demo": 4})
    with pytest.raises(InstanceError, match="start pose"):
        get_task("cuppile").scene(d)


def test_task_settings_are_validated():
    assert Cuppile(n_demos=3).n_demos == 3 and Cuppile().n_demos == 9
    with pytest.raises(ParameterError, match="n_demoz"):
        Cuppile(n_demoz=3)
