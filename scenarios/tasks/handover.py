"""Handover: the human offers a cup in the air, the robot takes it and sets it down at its side.

The task interaction primitives were made for (Maeda et al. 2014, 2017;
Campbell and Ben Amor): the robot must meet the human's hand at a place it
infers from the human's approach. The human takes a cup from a spot at their
right by its base, lifts it and holds it out at the handover point (the task
parameter: where over the table and how high, different in every
demonstration), then waits holding it. The robot reaches over the cup
(pre-grasp 7 cm above, descend, close 1.2 s); the human lets go when the
robot's grasp holds (``sim.handover``: all three fingers on the cup, the
gripper closed, for 0.3 s); the robot lifts the cup 5 cm, carries it to its
own place spot near its base, sets it down, opens (0.8 s) and retreats 8 cm
up; the human withdraws the hand after letting go.

The human holds the cup from below (``HumanReplay.grip_drop``: the palm under
the cup's base, the forearm ending there), so the robot's top-down grasp 2.5 cm
below the rim keeps about 4 cm from the human's hand. While the robot's grasp
point is within the exchange zone of the human's grip (``Handover.exchange_radius``:
the pre-grasp height, plus the cup's height above the grip, plus the
separation margin) the separation is not required; touching any human part
still fails the episode (``sim.safety``).

Task point: the grasp (the middle of its dwell). Success: the human let go by
the rule (``handed_over``), only the fingers touched the cup while the human
held it (``clean_exchange``), and the cup ends standing on the table within
3 cm of the place spot, upright and still (``placed``, ``upright``, ``still``).

Object frame: origin at the offered cup's centre (in the air), yaw = the human
frame's yaw + U(-0.35, 0.35) rad (the convention of Cuppile's and Drink's cup
frames: a round cup has no yaw of its own, so the movement cannot show it). The place spot is a robot-side
frame known at prediction time (``robot_place``, where the robot puts things:
different between layouts, Test 3).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scenarios.generator import toolkit as D
from scenarios.layout.instance import CarrySpan, ObjectSpec, TaskInstance, instance_of
from scenarios.tasks.base import Predicate, ViaPointTask, demonstration, register
from scenarios.tasks.facts import TaskFacts, obj, seat, start
from sim import predicates as P
from sim.constants import GRIPPER_CLOSE_S, GRIPPER_OPEN_S, PREGRASP_HEIGHT
from sim.safety import SeparationPolicy
from sim.types import Handover as HandoverSpec
from sim.types import HumanReplay
from tpinfer import Demonstration, Frame

#: Height of the offered cup's centre above the table top, in [m], and its spread (uniform).
OFFER_HEIGHT = 0.20
OFFER_HEIGHT_SPREAD = 0.03
#: How far below the cup's centre the human's hand grips it, in [m]: the cup's half height plus the
#: palm's half thickness (``sim.types.HumanBody.hand_radius``): the palm under the base.
GRIP_DROP = D.CUP.centre + 0.035
#: The exchange zone around the human's grip, in [m]: the pre-grasp height above the grasp, plus the
#: cup's height above the grip, plus the separation's margin (``sim.safety.SeparationPolicy``).
EXCHANGE_RADIUS = PREGRASP_HEIGHT + GRIP_DROP + SeparationPolicy().margin_m
#: How long the robot keeps its grasp closed at the handover point before lifting, in [s]: the fingers
#: close (``GRIPPER_CLOSE_S``), the human lets go 0.3 s after all three touch, and a margin.
TAKE_DWELL_S = GRIPPER_CLOSE_S + 0.5
#: The robot lifts the taken cup this much before carrying it, in [m].
TAKE_LIFT = 0.05
#: The robot releases the cup this far above the table, in [m] (it drops and settles).
PLACE_CLEARANCE = 0.004
#: Largest horizontal distance of the set-down cup from the place spot, in [m].
PLACE_TOL = 0.03
#: Margin of the pre-shaped open hand beyond the cup's radius, in [m] (``RobotPlan.open_aperture``).
APERTURE_MARGIN = 0.012
ROBOT_NEUTRAL = D.robot_neutral(D.CUP)


@register
class Handover(ViaPointTask):
    """The human hands a cup over; the robot takes it and sets it down at its place."""

    name = "handover"
    yaw_spread = 0.35
    #: The frames: the seats; the handover point (the task parameter; a round cup: its yaw follows the
    #: human seat's); the robot's place spot (known where it is, different between layouts).
    facts = TaskFacts((seat("human"), seat("robot"), obj("object", yaw_symmetric=True, yaw_ref="human"),
                       start("robot_place", "robot")))
    #: The open hand is pre-shaped to clear the cup by 1.2 cm, as in Drink.
    open_aperture = D.CUP.radius + APERTURE_MARGIN
    #: The held cup's lowest point below its centre, in [m] (``sim.types.RobotPlan.held_clearance``).
    held_clearance = D.CUP.centre

    def make_demo(self, setup: D.Setup, placement: D.Placement, k: int, rng: np.random.Generator,
                  var: D.Variability) -> Demonstration:
        cup = D.CUP
        up = np.array([0.0, 0.0, 1.0])
        hf, rf = setup.human_frame, setup.robot_frame
        style = D.Style.draw(var, rng)

        # -- the human: from the cup's spot (centre), up and over to the handover point, held there
        s_bottom = D.start_spot(setup, setup.human_cups[0], rng, var)
        S = s_bottom + up * cup.centre
        H = np.asarray(placement.b) + up * (OFFER_HEIGHT + OFFER_HEIGHT_SPREAD * rng.uniform(-1.0, 1.0))
        length = float(np.hypot(*(H - S)[:2]))
        peak = D.bulge_point(S, H, 0.5, 0.03 + style.overshoot, style.bulge_for(length, var))
        human_path = D.human_path([
            D.Via(S, stop=True, dwell=0.2, tag="human_grasp"),
            D.Via(S + up * 0.05),
            D.Via(peak),
            D.Via(H, stop=True, dwell=0.2, tag="human_offer"),
        ], style.speed, rng, var, t_min=0.35)
        human = D.record(human_path, rng, var)

        # -- the robot: over the cup, take it, carry it to its place, set it down
        N = rf.apply(ROBOT_NEUTRAL)
        place_bottom = rf.apply([*setup.robot_cup, 0.0])
        Q = place_bottom + up * (cup.centre + PLACE_CLEARANCE)
        taken = H + up * TAKE_LIFT
        pre_place = Q + up * 0.06
        mid = D.bulge_point(taken, pre_place, 0.5, 0.02 + 0.05 * style.arc, 0.2 * style.arc)
        robot_path = D.robot_path([
            D.Via(N, stop=True, dwell=0.2),
            D.Via(H + up * PREGRASP_HEIGHT, stop=True, tag="robot_pregrasp"),
            D.Via(H, stop=True, dwell=TAKE_DWELL_S, tag="robot_grasp", time=0.9),
            D.Via(taken, stop=True, tag="robot_taken", time=0.6),
            D.Via(mid),
            D.Via(pre_place, stop=True, tag="robot_preplace"),
            D.Via(Q, stop=True, dwell=GRIPPER_OPEN_S, tag="robot_release", time=0.8),
            D.Via(Q + up * 0.08, stop=True, tag="robot_retreat", time=0.8),
        ], style.robot_speed, rng, var)
        robot = D.record_robot(robot_path, rng, var)

        D.check_on_table(s_bottom, "the human's cup start", setup, fix="move Setup.human_cups")
        D.check_on_table(np.asarray(placement.b), f"handover point {k}", setup)
        D.check_on_table(place_bottom, "the robot's place spot", setup, fix="move Setup.robot_cup")
        D.check_human_reach(setup, H, f"handover point {k}")
        D.check_reach(setup, H, f"handover point {k}", target=True)
        D.check_reach(setup, Q, "the robot's place spot", target=True)
        D.check_reach(setup, robot, f"the robot movement of demonstration {k}")

        hev, rev = human_path.fractions(), robot_path.fractions()
        inst = TaskInstance(
            task=self.name, position=0, demo=k, setup=setup,
            frames={"human": hf, "robot": rf, "object": Frame.from_yaw(placement.yaw, H),
                    "robot_place": Frame(rf.A, place_bottom)},
            objects=(ObjectSpec("cup", "cup", s_bottom),),
            carries=(CarrySpan("cup", 0.0, 1.0),),
            placements={"cup": place_bottom},
            events=D.merge_events(hev, rev), human_duration=human_path.duration,
            robot_duration=robot_path.duration,
            task_point=D.step_of(0.5 * (rev["robot_grasp"] + rev["robot_grasp_end"])),
            shift_window=(0.0, rev["robot_pregrasp"], rev["robot_taken"], rev["robot_preplace"]),
            site="held", held_offset=D.held_offset(cup), success_params=("object",),
            style={"big_move": style.big, "overshoot_m": style.overshoot},
        )
        return demonstration(human, robot, D.gripper_schedule(rev["robot_grasp"], rev["robot_release"]), inst)

    def human_replay(self, demo: Demonstration) -> HumanReplay:
        """The recording, held at its end (the cup offered) until the robot's grasp holds, then withdrawn."""
        replay = super().human_replay(demo)
        return replace(replay, grip_drop=GRIP_DROP,
                       handover=HandoverSpec("cup", t_hold=float(demo.duration), exchange_radius=EXCHANGE_RADIUS))

    def predicates(self, demo: Demonstration) -> dict[str, Predicate]:
        spot = np.asarray(instance_of(demo).placements["cup"], dtype=float)
        return {
            "handed_over": lambda ep: ep.handover is not None and ep.handover.released_s is not None,
            "clean_exchange": lambda ep: ep.handover is not None and ep.handover.foreign_contact is None,
            "placed": lambda ep: P.on_table(ep, "cup") and bool(
                np.hypot(*(P.center(ep, "cup")[:2] - spot[:2])) <= PLACE_TOL),
            "upright": lambda ep: P.upright(ep, "cup"),
            "still": lambda ep: P.static(ep, "cup"),
        }
