"""Drink (thesis §5.1.3, app. A setup 3): the human pours, the robot lifts the cup.

A cup stands at the object frame. The human takes the bottle from a spot at
their right, carries it to the cup, pours with the sharp curved movement of
the spout (approach high, a quick curve down to just above the rim while the
bottle tilts, a pause while pouring, a pull back up) and puts the bottle back
where it was. The recorded point is the spout (§5.2: the marker centre
translated to the pouring end of the bottle); the bottle tilts about the
spout (``HumanReplay.tilt`` towards ``pour_target``). The bottle is heavy, so
the vertical overshoot is smaller (§6.5). The robot then grasps the cup
(pre-grasp 7 cm above, descend, close 1.2 s) and lifts it 12 cm, holding it
1.5 s. Task point: the cup (the grasp step). Success: the cup is lifted and
held by the fingers (``sim.predicates.lifted_and_held``), centred in the hand
(``sim.predicates.held_centred``: its centre within 2 cm of the grasp axis,
the offset up to which it could still be put down where the robot plans).

The controller pre-shapes the open hand (``open_aperture``: the fingertips
clear the cup's radius by 1.2 cm, finger angle about 0.65 rad) instead of
opening it fully (8.5 cm), so a grasp that misses the cup by 1.5 radii along
the fingers' closing line or diagonally brings a finger down on the cup and
fails. A miss towards the robot base (about 120-180 deg from the outward
direction) puts the cup in the gap between finger 1 and finger 3, which pinch
it on closing and lift it (upright, but held 3-4.6 cm off the hand's axis;
no aperture of a three-finger hand covers that gap): ``held_centred`` is what
fails it, since the robot no longer holds the cup where it believes it is.

Object frame: origin on the table top under the cup, yaw = the human frame's
yaw + U(-0.35, 0.35) rad.
"""

from __future__ import annotations

import numpy as np

from scenarios.data import RecordedObject, RecordingSpec
from scenarios.generator import toolkit as D
from scenarios.layout.instance import CarrySpan, ObjectSpec, TaskInstance
from scenarios.tasks.base import Predicate, ViaPointTask, demonstration, register
from scenarios.tasks.facts import TaskFacts, obj, seat
from sim import predicates as P
from sim.constants import GRIPPER_CLOSE_S, PREGRASP_HEIGHT
from tpinfer import Demonstration

#: Largest bottle tilt while pouring (from upright), in [rad], and its spread.
POUR_TILT = 1.75
POUR_TILT_SPREAD = 0.15
#: Pause while pouring, in [s] (each demonstration draws it within +-20 %).
POUR_TIME = 1.0
#: Height the robot lifts the cup by, in [m], and the lifted_and_held thresholds: at least
#: LIFT_MIN [m] above its start for the last HOLD_S [s] (the demonstration holds it HOLD_S + 0.5 s).
LIFT = 0.12
LIFT_MIN = 0.06
HOLD_S = 1.0
#: Margin of the pre-shaped open hand beyond the cup's radius, in [m] (``RobotPlan.open_aperture``).
APERTURE_MARGIN = 0.012
ROBOT_NEUTRAL = D.robot_neutral(D.CUP)


def tilt_profile(path: D.MinJerkPath, tilt_max: float, steps: int) -> np.ndarray:
    """(steps,) bottle tilt over the human movement, in [rad].

    0 until the approach point, a min-jerk rise to ``tilt_max`` at the curve
    (before the spout comes down to the rim), held while pouring, a min-jerk
    fall to 0 by the first point of the return (after the spout has risen):
    the tilted bottle's body never swings below the spout's safe height.
    """
    ev = path.fractions()
    up = D.smooth_window(steps, (ev["human_approach"], ev["human_curve"], ev["human_pour_end"], ev["human_return"]))
    return tilt_max * up


@register
class Drink(ViaPointTask):
    """Pour a drink; the robot picks the cup up afterwards."""

    name = "drink"
    yaw_spread = 0.35
    #: The frames: the seats and the cup the human pours into (the task parameter; round: its yaw is none
    #: and follows the human seat's by the convention of the object frame, module docstring).
    facts = TaskFacts((seat("human"), seat("robot"), obj("object", yaw_symmetric=True, yaw_ref="human")))
    #: The open hand is pre-shaped to clear the cup by 1.2 cm (finger angle 0.65 rad instead of fully
    #: open: 8.5 cm, which sweeps in and lifts a cup missed by 4.5 cm along the fingers' closing line).
    open_aperture = D.CUP.radius + APERTURE_MARGIN
    #: The robot's cup's lowest point below its centre, in [m]: the controller keeps the held cup above
    #: the table top (``sim.types.RobotPlan.held_clearance``).
    held_clearance = D.CUP.centre
    # recordings: the human carries the bottle (its tilt from its orientation: a rigid body or three
    # markers), pours into the cup; the robot grasps the cup (the task point) and keeps holding it
    recording = RecordingSpec(
        task="drink", objects=(RecordedObject("bottle", "bottle"), RecordedObject("cup", "cup")),
        human_carries=("bottle",),
        robot_object="cup",
        robot_releases=False,
        tilt_object="bottle",
        pour_target_object="cup",
        task_point_event="robot_grasp",
        shift_events=("start", "robot_grasp", "end", "end"),
        min_after_task_point_s=GRIPPER_CLOSE_S + HOLD_S)

    def make_demo(self, setup: D.Setup, placement: D.Placement, k: int, rng: np.random.Generator,
                  var: D.Variability) -> Demonstration:
        cup = D.CUP
        up = np.array([0.0, 0.0, 1.0])
        hf, rf = setup.human_frame, setup.robot_frame
        style = D.Style.draw(var, rng, heavy=True)

        b_bottom = D.start_spot(setup, setup.human_cups[0], rng, var)
        S = b_bottom + up * D.BOTTLE_HEIGHT  # the spout
        c_bottom = np.asarray(placement.b)
        Cc = c_bottom + up * cup.centre
        rim = c_bottom + up * cup.height
        u = (S - rim) * np.array([1.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        side = np.array([-u[1], u[0], 0.0])
        flick = 0.03 * style.bulge / max(var.curvature, 1e-9)
        # the spout comes in high, the bottle tilts (about the spout, its body swinging away from the cup)
        # before the spout curves down to the rim: the bottle's bottom stays above the table throughout
        A = rim + u * 0.14 + up * 0.24
        curve = rim + u * 0.06 + up * 0.16 + side * flick
        pour = rim + u * 0.015 + up * 0.05
        back = rim + u * 0.12 + up * 0.24
        length = float(np.hypot(*(A - S)[:2]))
        pour_time = POUR_TIME * (1.0 + 0.2 * rng.uniform(-1.0, 1.0))
        tilt_max = POUR_TILT + POUR_TILT_SPREAD * rng.uniform(-1.0, 1.0)
        human_path = D.human_path([
            D.Via(S, stop=True, dwell=0.2, tag="human_grasp"),
            D.Via(D.bulge_point(S, A, 0.5, 0.04 + style.overshoot, style.bulge_for(length, var))),
            D.Via(A, tag="human_approach"),
            D.Via(curve, tag="human_curve"),
            D.Via(pour, stop=True, dwell=pour_time, tag="human_pour", time=0.45),
            D.Via(back, tag="human_back", time=0.45),
            D.Via(D.bulge_point(back, S + up * 0.04, 0.5, 0.02, -0.5 * style.bulge_for(length, var)),
                  tag="human_return"),
            D.Via(S + up * 0.03),
            D.Via(S, stop=True, dwell=0.2, tag="human_release"),
        ], style.speed, rng, var, t_min=0.35)
        human = D.record(human_path, rng, var)
        tilt = tilt_profile(human_path, tilt_max, human.shape[0])

        N = rf.apply(ROBOT_NEUTRAL)
        robot_path = D.robot_path([
            D.Via(N, stop=True, dwell=0.2),
            D.Via(Cc + up * PREGRASP_HEIGHT, stop=True, tag="robot_pregrasp"),
            D.Via(Cc, stop=True, dwell=GRIPPER_CLOSE_S, tag="robot_grasp", time=0.9),
            D.Via(Cc + up * LIFT, stop=True, dwell=HOLD_S + 0.5, tag="robot_lifted", time=1.0),
        ], style.robot_speed, rng, var)
        robot = D.record_robot(robot_path, rng, var)

        D.check_on_table(b_bottom, "the bottle's start", setup, fix="move Setup.human_cups")
        D.check_on_table(c_bottom, f"cup placement {k}", setup)
        D.check_human_reach(setup, pour, f"the pour over cup placement {k}")
        D.check_reach(setup, Cc, f"cup placement {k}", target=True)
        D.check_reach(setup, robot, f"the robot movement of demonstration {k}")

        hev, rev = human_path.fractions(), robot_path.fractions()
        inst = TaskInstance(
            task=self.name, position=0, demo=k, setup=setup,
            frames={"human": hf, "robot": rf, "object": placement.frame},
            objects=(ObjectSpec("bottle", "bottle", b_bottom), ObjectSpec("cup", "cup", c_bottom, placement.yaw)),
            carries=(CarrySpan("bottle", 0.0, hev["human_release"]),),
            placements={"bottle": b_bottom, "cup": c_bottom},
            events=D.merge_events(hev, rev), human_duration=human_path.duration,
            robot_duration=robot_path.duration,
            task_point=D.step_of(0.5 * (rev["robot_grasp"] + rev["robot_grasp_end"])),
            shift_window=(0.0, rev["robot_pregrasp"], 1.0, 1.0),
            site="held", held_offset=D.held_offset(cup), success_params=("object",),
            tilt=tilt, pour_target=Cc, style={"big_move": style.big, "overshoot_m": style.overshoot},
        )
        return demonstration(human, robot, D.gripper_schedule(rev["robot_grasp"], None), inst)

    def predicates(self, demo: Demonstration) -> dict[str, Predicate]:
        return {
            "lifted_and_held": lambda ep: P.lifted_and_held(ep, "cup", LIFT_MIN, HOLD_S),
            "centred_in_hand": lambda ep: P.held_centred(ep, "cup"),
        }
