"""Cuppile (thesis §5.1.1, app. A setup 1): the robot piles its cup on the human's.

The human takes a cup from a spot at their right and puts it down at the
object frame; the recording ends at the cup (the recorded point is the cup's
centre, §5.2). The robot then picks its own cup from a spot near its base
(pre-grasp 7 cm above, descend, close 1.2 s, lift), carries it over the
human's cup, lowers it onto it, opens (0.8 s) and retreats 8 cm up. Task
point: the placement step (the middle of the release dwell). Success: the robot's cup
rests on the human's and stands upright after release and settling.

Object frame: origin on the table top under the human's cup, yaw = the human
frame's yaw + U(-0.35, 0.35) rad (the taped orientation marks of app. A; the
cup's own orientation does not matter, the frame's does for the models).
"""

from __future__ import annotations

import numpy as np

from scenarios.data import RecordedObject, RecordingSpec
from scenarios.generator import toolkit as D
from scenarios.layout.instance import CarrySpan, ObjectSpec, TaskInstance
from scenarios.tasks.base import Predicate, ViaPointTask, demonstration, register
from scenarios.tasks.facts import TaskFacts, obj, seat, start
from sim import predicates as P
from sim.constants import GRIPPER_CLOSE_S, GRIPPER_OPEN_S, PREGRASP_HEIGHT
from tpinfer import Demonstration, Frame

#: The human releases the cup this far above the table; it drops and settles, in [m].
RELEASE_CLEARANCE = 0.003
#: The robot releases its cup this far above the human cup's top, in [m].
PLACE_CLEARANCE = 0.004
#: Neutral point of the robot's tracked point in the robot frame, in [m].
ROBOT_NEUTRAL = D.robot_neutral(D.CUP)


@register
class Cuppile(ViaPointTask):
    """Pile the robot's cup on the cup the human placed."""

    name = "cuppile"
    yaw_spread = 0.35
    #: The robot's cup's lowest point below its centre, in [m]: the controller keeps the held cup above
    #: the table top (``sim.types.RobotPlan.held_clearance``).
    held_clearance = D.CUP.centre
    # recordings (tpinfer-sim import): the human carries cup_h, the robot piles cup_r on it; the task
    # point is the robot's release, after which the gripper needs its time to open
    recording = RecordingSpec(
        task="cuppile", objects=(RecordedObject("cup_h", "cup"), RecordedObject("cup_r", "cup")),
        human_carries=("cup_h",),
        robot_object="cup_r",
        start_frames=(("robot_cup", "cup_r"),),
        task_point_event="robot_release",
        shift_events=("robot_lift", "robot_release", "end", "end"),
        min_after_task_point_s=GRIPPER_OPEN_S)
    #: The frames: the seats; the human's cup (a task parameter, round: its yaw is none and follows the
    #: human seat's by the taped marks' convention, app. A); the robot's own cup, known where it stands (it
    #: differs between layouts, Test 3).
    facts = TaskFacts((seat("human"), seat("robot"), obj("object", yaw_symmetric=True, yaw_ref="human"),
                       start("robot_cup", "robot")))

    def make_demo(self, setup: D.Setup, placement: D.Placement, k: int, rng: np.random.Generator,
                  var: D.Variability) -> Demonstration:
        cup = D.CUP
        style = D.Style.draw(var, rng)
        hf, rf = setup.human_frame, setup.robot_frame
        up = np.array([0.0, 0.0, 1.0])

        # -- the human: from the cup's start spot to the placement (cup centre)
        s_bottom = D.start_spot(setup, setup.human_cups[0], rng, var)
        p_bottom = np.asarray(placement.b)
        S = s_bottom + up * cup.centre
        P = p_bottom + up * (cup.centre + RELEASE_CLEARANCE)
        length = float(np.hypot(*(P - S)[:2]))
        frac = 0.3 + 0.15 * rng.uniform()
        peak = D.bulge_point(S, P, frac, var.lift + style.overshoot, style.bulge_for(length, var))
        human_path = D.human_path([
            D.Via(S, stop=True, dwell=0.15, tag="human_grasp"),
            D.Via(peak),
            D.Via(P + up * 0.03),
            D.Via(P, stop=True, dwell=0.15, tag="human_release"),
        ], style.speed, rng, var, t_min=0.35)
        human = D.record(human_path, rng, var)

        # -- the robot: pick its cup near the base, pile it on the human's cup
        c_bottom = rf.apply([*setup.robot_cup, 0.0])
        C = c_bottom + up * cup.centre
        Q = p_bottom + up * (cup.height + cup.centre + PLACE_CLEARANCE)
        N = rf.apply(ROBOT_NEUTRAL)
        lift = C.copy()
        lift[2] = D.TABLE_Z + 2.0 * cup.height + 0.04  # the held cup's bottom 4 cm over the human's cup
        pre_place = Q + up * 0.06
        mid = D.bulge_point(lift, pre_place, 0.5, 0.02 + 0.1 * style.arc, 0.2 * style.arc)
        robot_path = D.robot_path([
            D.Via(N, stop=True, dwell=0.3),
            D.Via(C + up * PREGRASP_HEIGHT, stop=True, tag="robot_pregrasp"),
            D.Via(C, stop=True, dwell=GRIPPER_CLOSE_S, tag="robot_grasp", time=0.9),
            D.Via(lift, stop=True, tag="robot_lifted", time=1.0),
            D.Via(mid),
            D.Via(pre_place, stop=True, tag="robot_preplace"),
            D.Via(Q, stop=True, dwell=GRIPPER_OPEN_S, tag="robot_release", time=1.0),
            D.Via(Q + up * 0.08, stop=True, tag="robot_retreat", time=0.8),
        ], style.robot_speed, rng, var)
        robot = D.record_robot(robot_path, rng, var)

        D.check_on_table(s_bottom, "the human's cup start", setup, fix="move Setup.human_cups")
        D.check_on_table(p_bottom, f"cup placement {k}", setup)
        D.check_on_table(c_bottom, "the robot's cup spot", setup, fix="move Setup.robot_cup")
        D.check_human_reach(setup, P, f"cup placement {k}")
        D.check_clearance(setup, D.carried(human_path, "human_grasp", "human_release"), cup.radius,
                          "the human's cup", [("the robot's cup", c_bottom[:2], cup.radius, D.TABLE_Z + cup.height)])
        D.check_reach(setup, C, "the robot's cup spot", target=True)
        D.check_reach(setup, Q, f"cup placement {k}", target=True)
        D.check_reach(setup, robot, f"the robot movement of demonstration {k}")

        hev, rev = human_path.fractions(), robot_path.fractions()
        inst = TaskInstance(
            task=self.name, position=0, demo=k, setup=setup,
            frames={"human": hf, "robot": rf, "object": placement.frame, "robot_cup": Frame(rf.A, c_bottom)},
            objects=(ObjectSpec("cup_h", "cup", s_bottom), ObjectSpec("cup_r", "cup", c_bottom)),
            carries=(CarrySpan("cup_h", 0.0, hev["human_release"]),),
            placements={"cup_h": p_bottom, "cup_r": p_bottom + up * cup.height},
            events=D.merge_events(hev, rev), human_duration=human_path.duration,
            robot_duration=robot_path.duration,
            task_point=D.step_of(0.5 * (rev["robot_release"] + rev["robot_release_end"])),
            shift_window=(rev["robot_lifted"], rev["robot_preplace"], 1.0, 1.0),
            site="held", held_offset=D.held_offset(cup), success_params=("object",),
            style={"big_move": style.big, "overshoot_m": style.overshoot},
        )
        return demonstration(human, robot, D.gripper_schedule(rev["robot_grasp"], rev["robot_release"]), inst)

    def predicates(self, demo: Demonstration) -> dict[str, Predicate]:
        return {
            "stacked": lambda ep: P.resting_on(ep, "cup_r", "cup_h"),
            "upright": lambda ep: P.upright(ep, "cup_r"),
            "still": lambda ep: P.static(ep, "cup_r"),
        }
