"""Physics both ways: a task's oracle succeeds in its scene, the oracle moved 1.5 cup radii fails.

A small sample per task (the full sweep is ``scripts/validate_oracle.py``):
two demonstrations from different positions, the oracle and its twin shifted
away from the robot base at the task point; for the cup pile, the tower and
the signature also a twin shifted in a random direction. Drink: its hand is
pre-shaped (``Drink.open_aperture``), so misses along the fingers' closing
line and diagonally, which the fully open hand swept in and lifted, now fail;
a miss towards the base, about 120-180 deg from the outward direction,
still ends in a two-finger pinch (fingers 1 and 3) that lifts the cup, but
3-4.6 cm off the grasp axis, so ``held_centred`` fails it.
"""

import numpy as np
import pytest

pytest.importorskip("sim.episode")

from scenarios.dataset import generate_task_demos  # noqa: E402
from scenarios.demos import execute_trajectory  # noqa: E402
from scenarios.tasks import get_task  # noqa: E402

pytestmark = pytest.mark.slow

SAMPLES = {"cuppile": [(1, 2), (4, 9)], "tower": [(3, 5), (5, 1)], "drink": [(2, 4), (4, 7)],
           "signature": [(1, 3), (1, 8)]}


def _demo(name, position, k):
    task = get_task(name)
    return task, generate_task_demos(task, [position], seed=0)[k - 1]


def _outward(task, demo):
    tp = task.task_point(demo)
    return demo.robot[tp, :2] - np.asarray(task.scene(demo).robot_base)[:2]


@pytest.mark.parametrize("name,position,k", [(n, p, k) for n, s in SAMPLES.items() for p, k in s])
def test_oracle_succeeds_and_its_shifted_twin_fails(name, position, k):
    task, demo = _demo(name, position, k)
    res = execute_trajectory(task, demo, demo.robot, demo.gripper, seed=0)
    assert res.failure is None and res.success, (res.predicates, res.failure)
    shifted = task.shifted_robot(demo, 1.5 * task.cup_radius, direction=_outward(task, demo))
    tp = task.task_point(demo)
    assert np.hypot(*(shifted[tp] - demo.robot[tp])[:2]) == pytest.approx(1.5 * task.cup_radius)
    res2 = execute_trajectory(task, demo, shifted, demo.gripper, seed=0)
    assert not res2.success, res2.predicates


@pytest.mark.parametrize("name,position,k", [("cuppile", 2, 6), ("tower", 1, 3), ("signature", 1, 5)])
def test_random_direction_shift_fails(name, position, k):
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
