"""Physics both ways: a task's oracle succeeds in its scene, the oracle moved 1.5 cup radii fails.

Parameterised over every registered task (a new task file gets these tests
for free; ``test_a_task_from_a_file_is_checked_both_ways`` shows it with a
task loaded from ``tests/fixtures/cuplift_task.py``). A small sample per task
(the full check is ``tpinfer-sim validate`` on ``tpinfer-sim demos`` files): two demonstrations, from
the first and the last position, the oracle and its twin shifted away from
the robot base at the task point, and a twin shifted in a random direction. Drink: its hand is
pre-shaped (``Drink.open_aperture``), so misses along the fingers' closing
line and diagonally, which the fully open hand swept in and lifted, now fail;
a miss towards the base, about 120-180 deg from the outward direction,
still ends in a two-finger pinch (fingers 1 and 3) that lifts the cup, but
3-4.6 cm off the grasp axis, so ``held_centred`` fails it. The held cup kept above the table
(``held_clearance``): a carry that dips 6 cm after the grasp fails without the guard, succeeds with it.
"""

import numpy as np
import pytest

pytest.importorskip("sim.episode")

from pathlib import Path  # noqa: E402

from scenarios.episode import generate_task_demos  # noqa: E402
from scenarios.episode.execute import execute_trajectory  # noqa: E402
from scenarios.tasks import get_task, load_task_file, task_names  # noqa: E402

pytestmark = pytest.mark.slow

FIXTURE_TASK = Path(__file__).parent / "fixtures" / "cuplift_task.py"


def samples(name):
    """Two (position, demo) of a task: demo 2 of the first position, demo 8 (or the last) of the last."""
    t = get_task(name)
    return [(1, 2), (t.n_positions, min(8, t.n_demos))]


def _demo(name, position, k):
    task = get_task(name)
    return task, generate_task_demos(task, [position], seed=0)[k - 1]


def _outward(task, demo):
    tp = task.task_point(demo)
    return demo.robot[tp, :2] - np.asarray(task.scene(demo).robot_base)[:2]


def check_both_ways(name, position, k):
    """The oracle of demonstration ``k`` of ``position`` succeeds; shifted 1.5 radii outward it fails."""
    task, demo = _demo(name, position, k)
    res = execute_trajectory(task, demo, demo.robot, demo.gripper, seed=0)
    assert res.failure is None and res.success, (res.predicates, res.failure)
    shifted = task.shifted_robot(demo, 1.5 * task.cup_radius, direction=_outward(task, demo))
    tp = task.task_point(demo)
    assert np.hypot(*(shifted[tp] - demo.robot[tp])[:2]) == pytest.approx(1.5 * task.cup_radius)
    res2 = execute_trajectory(task, demo, shifted, demo.gripper, seed=0)
    assert not res2.success, res2.predicates


@pytest.mark.parametrize("name,position,k", [(n, p, k) for n in task_names() for p, k in samples(n)])
def test_oracle_succeeds_and_its_shifted_twin_fails(name, position, k):
    check_both_ways(name, position, k)


def test_a_task_from_a_file_is_checked_both_ways():
    """A task file outside the package: registered by loading it, then the same physics checks."""
    assert load_task_file(str(FIXTURE_TASK)) in (["cuplift"], [])
    assert "cuplift" in task_names()
    check_both_ways("cuplift", 2, 5)


@pytest.mark.parametrize("name", [n for n in task_names() if n != "drink"])
def test_random_direction_shift_fails(name):
    """A random direction (drink: only misses off the base side fail, tested below by angle)."""
    position, k = samples(name)[0]
    task, demo = _demo(name, position, k)
    shifted = task.shifted_robot(demo, 1.5 * task.cup_radius, np.random.default_rng([position, k]))
    res = execute_trajectory(task, demo, shifted, demo.gripper, seed=0)
    assert not res.success, res.predicates


def test_the_episode_is_deterministic():
    task, demo = _demo("cuppile", 3, 4)
    a = execute_trajectory(task, demo, demo.robot, demo.gripper, seed=0)
    b = execute_trajectory(task, demo, demo.robot, demo.gripper, seed=0)
    assert a.success == b.success and np.array_equal(a.ee_trajectory, b.ee_trajectory)
    assert all(np.array_equal(a.object_poses[n], b.object_poses[n]) for n in a.object_poses)


def _turned(v, degrees):
    a = np.radians(degrees)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ np.asarray(v)


@pytest.mark.parametrize("angle", [-90, -60, 120])
def test_drink_miss_along_the_closing_line_fails_with_the_pre_shaped_hand(angle):
    """4.5 cm sideways (-90) and diagonal misses: a pre-shaped finger comes down on the cup, the lift fails."""
    task, demo = _demo("drink", 3, 7)
    assert task.open_aperture == pytest.approx(task.cup_radius + 0.012)
    res = execute_trajectory(task, demo, demo.robot, demo.gripper, seed=0)
    assert res.success, res.predicates  # the same oracle with the pre-shaped hand succeeds
    shifted = task.shifted_robot(demo, 1.5 * task.cup_radius, direction=_turned(_outward(task, demo), angle))
    res2 = execute_trajectory(task, demo, shifted, demo.gripper, seed=0)
    assert not res2.success, res2.predicates


def test_drink_the_fully_open_hand_forgave_the_diagonal_miss():
    """Contrast: without the pre-shape the 4.5 cm miss at -60 deg sweeps the cup in and lifts it."""
    task, demo = _demo("drink", 3, 7)
    task.open_aperture = None
    shifted = task.shifted_robot(demo, 1.5 * task.cup_radius, direction=_turned(_outward(task, demo), -60))
    res = execute_trajectory(task, demo, shifted, demo.gripper, seed=0)
    assert res.success, res.predicates


@pytest.mark.parametrize("angle", [150, 180])
def test_drink_miss_towards_the_base_is_lifted_off_centre_and_fails(angle):
    """The base-side miss: fingers 1 and 3 pinch and lift the cup, but far off the grasp axis."""
    task, demo = _demo("drink", 3, 7)
    shifted = task.shifted_robot(demo, 1.5 * task.cup_radius, direction=_turned(_outward(task, demo), angle))
    res = execute_trajectory(task, demo, shifted, demo.gripper, seed=0)
    assert not res.success, res.predicates
    assert not res.predicates["centred_in_hand"]


def _dipped(demo, depth, steps=40):
    """The demo's robot path dipped ``depth`` [m] (a sin² bump) over the ``steps`` after the close."""
    r = demo.robot.copy()
    i = int(np.argmax(demo.gripper >= 0.5))
    r[i:i + steps, 2] -= depth * np.sin(np.linspace(0.0, np.pi, steps)) ** 2
    return r


def test_tower_a_carry_dipped_into_the_table_fails_and_the_held_floor_keeps_it():
    """The measured failure of drawn layouts (``studies/test3_drawn_3132``): the path dips after the close."""
    task, demo = _demo("tower", 2, 3)
    assert task.held_clearance == pytest.approx(0.045)
    guarded = execute_trajectory(task, demo, _dipped(demo, 0.06), demo.gripper, seed=0)
    assert guarded.success, guarded.predicates
    assert guarded.info["held_floor_lift_m"] == pytest.approx(0.06, abs=2e-3)
    task.held_clearance = None
    bare = execute_trajectory(task, demo, _dipped(demo, 0.06), demo.gripper, seed=0)
    assert not bare.success and not bare.predicates["bridging"], bare.predicates
    assert bare.info["held_floor_lift_m"] == 0.0
