"""Every registered task generates valid, deterministic demonstrations through its via-points."""

import dataclasses
import json

import numpy as np
import pytest

from scenarios.generator import toolkit as D
from scenarios.layout.instance import instance_of
from scenarios.tasks import get_task, task_names
from scenarios.tasks.base import UnknownTaskError
from sim.constants import GEOMETRY
from tpinfer import NonFiniteError, ParameterError, ShapeError, check_demonstrations

TASKS = task_names()


@pytest.fixture(scope="module")
def generated():
    """{task: {position: demos}} for seed 0 (generation is cheap: no physics)."""
    out = {}
    for name in TASKS:
        t = get_task(name)
        out[name] = {p: t.generate(p, np.random.default_rng(100 + p)) for p in range(1, t.n_positions + 1)}
    return out


def test_the_four_thesis_tasks_are_registered():
    assert set(TASKS) >= {"cuppile", "tower", "drink", "signature"}
    assert get_task("signature").n_positions == 1 and get_task("cuppile").n_positions == 5
    with pytest.raises(UnknownTaskError):
        get_task("juggling")


def test_n_positions_follows_from_the_setups():
    from scenarios.tasks.base import ViaPointTask

    for name in TASKS:
        task = get_task(name)
        if isinstance(task, ViaPointTask):
            assert task.n_positions == len(task.setups)
    with pytest.raises(ParameterError, match="n_positions = 3 but 1 setups"):
        type("Contradicting", (ViaPointTask,), {"setups": D.DEFAULT_SETUPS[:1], "n_positions": 3})


@pytest.mark.parametrize("name", TASKS)
def test_task_generates_valid_demonstrations(name, generated):
    task = get_task(name)
    for p, demos in generated[name].items():
        assert len(demos) == task.n_demos == 9
        T, dim = check_demonstrations(demos, frames=("human", "robot", "object"))
        assert (T, dim) == (200, 3)
        for k, d in enumerate(demos, start=1):
            assert d.meta["position"] == p and d.meta["demo"] == k and d.meta["task"] == name
            assert all(f.is_rotation() for f in d.frames.values())
            assert all(abs(f.A[2, 2] - 1.0) < 1e-12 for f in d.frames.values())  # rotations about z
            assert d.frames["human"].allclose(demos[0].frames["human"])  # seat frames fixed per setup
            assert d.frames["robot"].allclose(demos[0].frames["robot"])
            assert 1.0 <= d.duration <= 12.0 and 4.0 <= instance_of(d).robot_duration <= 16.0
            assert set(np.unique(d.gripper)) <= {0.0, 1.0}
            assert 0 <= task.task_point(d) < 200
            json.dumps(instance_of(d).to_dict())  # serialisable (the npz stores it as JSON)
            for key, f in instance_of(d).events.items():
                assert 0.0 <= f <= 1.0, key
        yaws = [d.frames["object"].yaw() for d in demos]
        rel = np.angle(np.exp(1j * (np.array(yaws) - demos[0].frames["human"].yaw() - task.yaw_offset)))
        assert np.all(np.abs(rel) <= task.yaw_spread + 1e-9)  # the placement yaw spread of the task's docs
        origins = np.array([d.frames["object"].b for d in demos])
        assert np.ptp(origins[:, 0]) + np.ptp(origins[:, 1]) > 0.1  # the object frame varies
        assert np.std(np.unwrap(yaws)) > 0.05


@pytest.mark.parametrize("name", TASKS)
def test_same_seed_same_demonstrations_bit_for_bit(name):
    task = get_task(name)
    a = task.generate(1, np.random.default_rng(7))
    b = task.generate(1, np.random.default_rng(7))
    c = task.generate(1, np.random.default_rng(8))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.human, y.human) and np.array_equal(x.robot, y.robot)
        assert np.array_equal(x.gripper, y.gripper) and x.duration == y.duration
        assert instance_of(x) == instance_of(y)
        assert all(np.array_equal(x.frames[n].A, y.frames[n].A) and np.array_equal(x.frames[n].b, y.frames[n].b)
                   for n in x.frames)
    assert not np.array_equal(a[0].human, c[0].human)
    assert not np.allclose(a[0].frames["object"].b, c[0].frames["object"].b)


@pytest.mark.parametrize("name", TASKS)
def test_scene_replay_and_plan_follow_the_demonstration(name, generated):
    task = get_task(name)
    d = generated[name][1][4]
    scene = task.scene(d)
    assert scene.robot_base == tuple(d.frames["robot"].b)
    replay = task.human_replay(d)
    assert np.all(np.diff(replay.times) > 0) and replay.times[199] == pytest.approx(d.duration)
    assert np.array_equal(replay.points[:200], d.human)
    for c in replay.carries:
        assert 0.0 <= c.t_grasp < c.t_release <= d.duration + 1e-9
        start = next(o for o in scene.objects if o.name == c.obj)
        i = int(np.searchsorted(replay.times, c.t_grasp))
        ref = D.BOTTLE_HEIGHT if start.kind == "bottle" else D.CUP.centre
        assert np.linalg.norm(replay.points[i] - (np.asarray(start.pos) + [0, 0, ref])) < 0.006
    plan = task.oracle_plan(d)
    assert plan.times[-1] == pytest.approx(instance_of(d).robot_duration) and np.array_equal(plan.points, d.robot)
    assert np.allclose(d.robot[0], d.frames["robot"].apply(D.robot_neutral(None if task.tool else D.CUP)))
    with pytest.raises(ShapeError):
        task.robot_plan(d.robot[:, :2], d.gripper, d, 5.0)
    with pytest.raises(ShapeError):
        task.robot_plan(d.robot, d.gripper[:-1], d, 5.0)
    with pytest.raises(NonFiniteError):
        task.robot_plan(np.where(np.arange(len(d.robot))[:, None] == 5, np.nan, d.robot), d.gripper, d, 5.0)


@pytest.mark.parametrize("position", [0, 6])
def test_position_out_of_range_is_a_typed_error(position):
    with pytest.raises(ParameterError, match="position"):
        get_task("cuppile").generate(position, np.random.default_rng(0))


# ----------------------------------------------------------------------------- via-points per task

def test_cuppile_via_points(generated):
    from scenarios.tasks.cuppile import PLACE_CLEARANCE, RELEASE_CLEARANCE

    h = D.CUP.height
    for demos in generated["cuppile"].values():
        for d in demos:
            of = d.frames["object"]
            # the recording ends at the cup centre, on the object frame (within the ~1 mm marker noise)
            assert np.linalg.norm(d.human[-1] - of.apply([0, 0, D.CUP.centre + RELEASE_CLEARANCE])) < 0.005
            # the robot releases its cup right on top of the human's, at the task point (no noise there)
            tp = instance_of(d).task_point
            assert np.linalg.norm(d.robot[tp] - of.apply([0, 0, h + D.CUP.centre + PLACE_CLEARANCE])) < 1e-3
            release = D.step_of(instance_of(d).events["robot_release"])
            assert d.gripper[release - 2] == 1.0 and d.gripper[tp] == 0.0 and release <= tp
            # it picks its own cup near its base: gripper closes at the cup spot, in the robot frame
            g = int(np.argmax(d.gripper > 0))
            spot = d.frames["robot"].apply([*instance_of(d).setup.robot_cup, D.CUP.centre])
            assert np.linalg.norm(d.robot[g] - spot) < 2e-3


def test_tower_via_points_and_cup_frames(generated):
    from scenarios.tasks.tower import CUP_SPACING, PLACE_CLEARANCE

    for demos in generated["tower"].values():
        for d in demos:
            of = d.frames["object"]
            for i in (1, 2):
                f = d.frames[f"cup{i}"]
                assert np.allclose(f.A, of.A) and np.linalg.norm(f.b - of.b) == pytest.approx(0.5 * CUP_SPACING)
                step = D.step_of(instance_of(d).events[f"human_release{i}"])
                assert np.linalg.norm(d.human[step, :2] - f.b[:2]) < 0.006  # the cup is put down at its frame
            assert np.allclose(sorted([of.apply_inverse(d.frames[n].b)[0] for n in ("cup1", "cup2")]),
                               [-0.5 * CUP_SPACING, 0.5 * CUP_SPACING])
            assert np.linalg.norm(d.human[-1] - d.human[0]) < 0.006  # back to neutral
            tp = instance_of(d).task_point
            assert 0.3 * 200 < tp < 0.85 * 200  # the task point is mid movement
            assert np.linalg.norm(d.robot[tp] - of.apply([0, 0, D.TAPERED_CUP.height + D.CUP.centre
                                                          + PLACE_CLEARANCE])) < 1e-3
            assert np.linalg.norm(d.robot[-1] - d.robot[0]) < 1e-6


def test_tower_orientations_spread_as_specified(generated):
    task = get_task("tower")
    rel = []
    for demos in generated["tower"].values():
        for d in demos:
            dy = d.frames["object"].yaw() - d.frames["human"].yaw() - task.yaw_offset
            rel.append(np.angle(np.exp(1j * dy)))
    rel = np.array(rel)
    assert np.all(np.abs(rel) <= task.yaw_spread + 1e-9)
    assert np.std(rel) > 0.25 * task.yaw_spread  # really spread, not all the same


def test_drink_pours_over_the_cup_and_the_robot_grasps_it(generated):
    from scenarios.tasks.drink import POUR_TILT, POUR_TILT_SPREAD

    for demos in generated["drink"].values():
        for d in demos:
            of = d.frames["object"]
            rim = of.apply([0, 0, D.CUP.height])
            tilt = np.asarray(instance_of(d).tilt)
            pour = D.step_of(instance_of(d).events["human_pour"])
            assert POUR_TILT - POUR_TILT_SPREAD - 1e-9 <= tilt.max() <= POUR_TILT + POUR_TILT_SPREAD + 1e-9
            assert tilt[0] == 0.0 and tilt[-1] == pytest.approx(0.0, abs=1e-9)
            # the spout is right over the cup, the bottle fully tilted, while pouring
            assert tilt[pour] == pytest.approx(tilt.max())
            assert np.linalg.norm(d.human[pour, :2] - rim[:2]) < 0.03
            assert 0.02 < d.human[pour, 2] - rim[2] < 0.08
            # the tilted bottle (about the spout, body away from the cup) stays clear of the table and the cup
            away = d.human[:, :2] - np.asarray(instance_of(d).pour_target)[:2]
            away /= np.linalg.norm(away, axis=1, keepdims=True)
            bottom = d.human.copy()
            bottom[:, :2] += away * (D.BOTTLE_HEIGHT * np.sin(tilt))[:, None]
            bottom[:, 2] -= D.BOTTLE_HEIGHT * np.cos(tilt) + GEOMETRY["bottle"].radius_bottom * np.sin(tilt)
            tilted = tilt > 0.01
            assert bottom[tilted, 2].min() > D.TABLE_Z + 0.03
            tp = instance_of(d).task_point
            assert np.linalg.norm(d.robot[tp] - of.apply([0, 0, D.CUP.centre])) < 1e-3
            assert d.gripper[tp] == 1.0 and d.gripper[-1] == 1.0 and d.robot[-1, 2] > d.robot[tp, 2] + 0.1


def test_signature_is_written_in_the_object_frame(generated):
    from scenarios.tasks.signature import PEN_DEPTH, POINT_HEIGHT, signature_local

    ref = signature_local()
    for d in generated["signature"][1]:
        of = d.frames["object"]
        surface = D.TABLE_Z + D.PAPER_THICKNESS
        ev = instance_of(d).events
        pointed = d.human[D.step_of(ev["human_point"])]  # the pointing stop (the stroke and the lift follow)
        assert np.linalg.norm(pointed - (of.b + [0, 0, D.PAPER_THICKNESS + POINT_HEIGHT])) < 0.005
        s0, s1 = D.step_of(ev["robot_write"]), D.step_of(ev["robot_write_end"])
        local = of.apply_inverse(d.robot[s0 + 1:s1])
        assert np.allclose(local[:, 2], PEN_DEPTH + D.PAPER_THICKNESS, atol=1e-9) or np.allclose(
            d.robot[s0 + 1:s1, 2], surface + PEN_DEPTH, atol=1e-9)
        # every written point lies on the fixed signature polyline (linear resampling keeps it within 1 mm)
        dist = np.min(np.linalg.norm(local[:, None, :2] - ref[None, :, :2], axis=2), axis=1)
        assert dist.max() < 1e-3
        assert np.ptp(local[:, 0]) > 0.09  # the whole signature, not a part of it
        assert not d.gripper.any()


# ----------------------------------------------------------------------------- variability and setups

def test_near_placements_get_curvier_shorter_paths():
    """§6.1.1: near placements (short paths) have curvier human paths than far ones."""
    task, var = get_task("cuppile"), D.Variability()
    near, far = [], []
    for seed in range(10):
        for p in (1, 3):
            for d in task.generate(p, np.random.default_rng(seed)):
                if instance_of(d).style["big_move"]:
                    continue
                xy = d.human[:, :2]
                chord = xy[-1] - xy[0]
                L = np.linalg.norm(chord)
                u, rel = chord / L, xy - xy[0]
                bulge = np.abs(u[0] * rel[:, 1] - u[1] * rel[:, 0]).max() / L  # largest sideways excursion / length
                (near if L < var.near_distance else far).append(bulge)
    assert len(near) > 10 and len(far) > 10
    assert np.mean(near) > 1.3 * np.mean(far)


def test_light_cups_overshoot_more_than_the_bottle():
    cup = [instance_of(d).style["overshoot_m"] for s in range(6) for d in get_task("cuppile").generate(
        1, np.random.default_rng(s))]
    bottle = [instance_of(d).style["overshoot_m"] for s in range(6) for d in get_task("drink").generate(
        1, np.random.default_rng(s))]
    assert np.mean(bottle) < 0.5 * np.mean(cup)
    peaks = [d.human[:, 2].max() - d.human[0, 2] for s in range(6) for d in get_task("cuppile").generate(
        1, np.random.default_rng(s))]
    assert np.std(peaks) > 0.01  # vertical overshoots differ between demonstrations


def test_a_user_setup_generates_and_an_unreachable_one_is_refused():
    task = get_task("cuppile")
    mine = dataclasses.replace(D.DEFAULT_SETUPS[2], name="my table", human_xy=(0.1, -0.35),
                               robot_xy=(0.15, 0.35))
    demos = task.generate_setup(mine, np.random.default_rng(0))
    assert len(demos) == 9 and demos[0].meta["position"] == 0 and instance_of(demos[0]).setup.name == "my table"
    far = dataclasses.replace(D.DEFAULT_SETUPS[2], name="far robot", robot_xy=(0.45, 0.35), robot_cup=(0.28, -0.24))
    with pytest.raises(D.UnreachableSetupError, match="far robot: cup placement"):
        task.generate_setup(far, np.random.default_rng(0))
    off = dataclasses.replace(D.DEFAULT_SETUPS[0], name="edge", region=(0.22, 0.35))
    with pytest.raises(D.UnreachableSetupError, match="edge"):
        task.generate_setup(off, np.random.default_rng(0))
    spot = dataclasses.replace(D.DEFAULT_SETUPS[1], name="spot", robot_cup=(0.28, 0.5))
    with pytest.raises(D.UnreachableSetupError, match="robot_cup"):
        task.generate_setup(spot, np.random.default_rng(0))
    with pytest.raises(ParameterError, match="Generator"):
        task.generate_setup(mine, 0)


def test_variability_parameters_change_the_demonstrations():
    task = get_task("cuppile")
    base = task.generate(2, np.random.default_rng(3))
    noisy = task.generate(2, np.random.default_rng(3), variability=D.Variability(robot_noise=0.001))
    diff = noisy[0].robot - base[0].robot
    assert 0.0005 < diff.std() < 0.0015  # the robot's marker noise is opt-in
    calm = task.generate(2, np.random.default_rng(3), variability=D.Variability(overshoot=0.0, curvature=0.0,
                                                                                 big_move_prob=0.0))
    lift = [d.human[:, 2].max() - d.human[-1, 2] for d in calm]
    assert max(lift) < D.Variability().lift + 0.04  # no overshoot: the lift stays near its nominal clearance
