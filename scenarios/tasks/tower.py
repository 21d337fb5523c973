"""Tower (thesis §5.1.2, app. A setup 2): the robot bridges two cups with a third.

The human, starting from a neutral hand pose, takes a cup from their right
and one from their left and puts them side by side (inverted tapered cups,
wide end down, 7.5 cm apart centre to centre), then returns the hand to
neutral; the recorded point is the carried cup's centre (the hand point while
not carrying). The robot picks a third cup (the solid cup, r 3 cm) near its
base, puts it on top of both (its base across the two narrow tops), opens,
retreats and returns to neutral. Task point: the placement step, in the middle of the
robot's movement. Success: the third cup bridges both cups
(``sim.predicates.bridging``, which includes standing upright).

Object frame: origin on the table top midway between the two cups, x along
their line (from the cup on the human's right to the one on their left),
yaw = the human frame's yaw + 90 deg + U(-0.6, 0.6) rad: the cups' orientation
varies between demonstrations as in the thesis (§6.5). Extra frames ``cup1``
and ``cup2`` sit at the two cups with the object frame's orientation.
"""

from __future__ import annotations

import numpy as np

from scenarios.data import RecordedObject, RecordingSpec
from scenarios.generator import toolkit as D
from scenarios.layout.instance import CarrySpan, ObjectSpec, TaskInstance
from scenarios.tasks.base import Predicate, ViaPointTask, demonstration, register
from scenarios.tasks.facts import TaskFacts, obj, part, seat, start
from sim import predicates as P
from sim.constants import GRIPPER_CLOSE_S, GRIPPER_OPEN_S, PREGRASP_HEIGHT
from tpinfer import Demonstration, Frame

#: Centre-to-centre distance of the two base cups, in [m].
CUP_SPACING = 0.075
#: The human releases each cup this far above the table, in [m].
RELEASE_CLEARANCE = 0.003
#: The robot releases the top cup this far above the base cups' tops, in [m].
PLACE_CLEARANCE = 0.004
#: Neutral points in the human and robot frames, in [m].
HUMAN_NEUTRAL = (0.12, 0.0, 0.14)
ROBOT_NEUTRAL = D.robot_neutral(D.CUP)


@register
class Tower(ViaPointTask):
    """Build a tower of three tapered cups with the human."""

    name = "tower"
    yaw_offset = 0.5 * np.pi
    yaw_spread = 0.6
    #: The robot's cup's lowest point below its centre, in [m]: the controller keeps the held cup above
    #: the table top (``sim.types.RobotPlan.held_clearance``).
    held_clearance = D.CUP.centre
    # recordings: the human carries the two inverted tapered cups (events human_grasp1/2, human_release1/2),
    # the robot bridges them with cup_r; frames cup1, cup2 sit where the cups end up
    recording = RecordingSpec(
        task="tower", objects=(RecordedObject("cup1", "tapered_cup", inverted=True),
                               RecordedObject("cup2", "tapered_cup", inverted=True), RecordedObject("cup_r", "cup")),
        human_carries=("cup1", "cup2"),
        robot_object="cup_r",
        object_frames=(("cup1", "cup1"), ("cup2", "cup2")),
        start_frames=(("robot_cup", "cup_r"),),
        task_point_event="robot_release",
        shift_events=("robot_lift", "robot_release", "end", "end"),
        min_after_task_point_s=GRIPPER_OPEN_S)

    #: The frames: the seats; the pair's frame (the task parameter: where the cups stand and how the pair
    #: is turned) with a frame at each cup rigidly linked to it (thesis §6.2, §6.5); the robot's own cup,
    #: known where it stands (it differs between layouts, Test 3).
    facts = TaskFacts((seat("human"), seat("robot"), obj("object"), part("cup1", of="object"),
                       part("cup2", of="object"), start("robot_cup", "robot")))

    def make_demo(self, setup: D.Setup, placement: D.Placement, k: int, rng: np.random.Generator,
                  var: D.Variability) -> Demonstration:
        cup, top = D.TAPERED_CUP, D.CUP
        up = np.array([0.0, 0.0, 1.0])
        hf, rf, of = setup.human_frame, setup.robot_frame, placement.frame
        style = D.Style.draw(var, rng)
        style2 = D.Style.draw(var, rng)
        starts, places, human_path, human = self._human(setup, of, rng, var, (style, style2))

        c_bottom = rf.apply([*setup.robot_cup, 0.0])
        C = c_bottom + up * top.centre
        Q = np.asarray(placement.b) + up * (cup.height + top.centre + PLACE_CLEARANCE)
        R = rf.apply(ROBOT_NEUTRAL)
        lift = C.copy()
        lift[2] = D.TABLE_Z + cup.height + top.height + 0.04
        pre_place = Q + up * 0.06
        robot_path = D.robot_path([
            D.Via(R, stop=True, dwell=0.2),
            D.Via(C + up * PREGRASP_HEIGHT, stop=True, tag="robot_pregrasp"),
            D.Via(C, stop=True, dwell=GRIPPER_CLOSE_S, tag="robot_grasp", time=0.9),
            D.Via(lift, stop=True, tag="robot_lifted", time=1.0),
            D.Via(D.bulge_point(lift, pre_place, 0.5, 0.02 + 0.1 * style.arc, 0.2 * style.arc)),
            D.Via(pre_place, stop=True, tag="robot_preplace"),
            D.Via(Q, stop=True, dwell=GRIPPER_OPEN_S, tag="robot_release", time=1.0),
            D.Via(Q + up * 0.08, stop=True, tag="robot_retreat", time=0.8),
            D.Via(R, stop=True, dwell=0.1, tag="robot_neutral"),
        ], style.robot_speed, rng, var)
        robot = D.record_robot(robot_path, rng, var)
        self._check(setup, k, starts, places, human_path, c_bottom, C, Q, robot)

        hev, rev = human_path.fractions(), robot_path.fractions()
        inst = TaskInstance(
            task=self.name, position=0, demo=k, setup=setup,
            frames={"human": hf, "robot": rf, "object": of,
                    "cup1": Frame(of.A, places[0]), "cup2": Frame(of.A, places[1]), "robot_cup": Frame(rf.A, c_bottom)},
            objects=(ObjectSpec("cup1", "tapered_cup", starts[0], inverted=True),
                     ObjectSpec("cup2", "tapered_cup", starts[1], inverted=True),
                     ObjectSpec("cup_r", "cup", c_bottom)),
            carries=tuple(CarrySpan(f"cup{i}", hev[f"human_grasp{i}"], hev[f"human_release{i}"]) for i in (1, 2)),
            placements={"cup1": places[0], "cup2": places[1], "cup_r": np.asarray(placement.b) + up * cup.height},
            events=D.merge_events(hev, rev), human_duration=human_path.duration,
            robot_duration=robot_path.duration,
            task_point=D.step_of(0.5 * (rev["robot_release"] + rev["robot_release_end"])),
            shift_window=(rev["robot_lifted"], rev["robot_preplace"], rev["robot_retreat"], rev["robot_neutral"]),
            site="held", held_offset=D.held_offset(top), success_params=("object",),
            style={"big_move": style.big or style2.big, "overshoot_m": max(style.overshoot, style2.overshoot)},
        )
        return demonstration(human, robot, D.gripper_schedule(rev["robot_grasp"], rev["robot_release"]), inst)

    def _human(self, setup: D.Setup, of, rng: np.random.Generator, var: D.Variability, styles) -> tuple:
        """The human's part: both cups from their start spots to the two places of the object frame ``of``.

        Returns (start bottoms, place bottoms, the path, the recorded (200, 3) movement).
        """
        cup, up, hf = D.TAPERED_CUP, np.array([0.0, 0.0, 1.0]), setup.human_frame
        starts = [D.start_spot(setup, spot, rng, var) for spot in setup.human_cups[:2]]
        places = [of.apply([-0.5 * CUP_SPACING, 0.0, 0.0]), of.apply([0.5 * CUP_SPACING, 0.0, 0.0])]
        # the cup from the human's right (lower local y) goes to the place on their right
        loc_y = [hf.apply_inverse(p)[1] for p in places]
        if loc_y[0] > loc_y[1]:
            places = places[::-1]
        N = hf.apply(HUMAN_NEUTRAL)
        vias = [D.Via(N, stop=True, dwell=0.2)]
        for i, (s_bottom, p_bottom, st) in enumerate(zip(starts, places, styles, strict=True), start=1):
            S = s_bottom + up * cup.centre
            P = p_bottom + up * (cup.centre + RELEASE_CLEARANCE)
            length = float(np.hypot(*(P - S)[:2]))
            peak = D.bulge_point(S, P, 0.3 + 0.15 * rng.uniform(), var.lift + st.overshoot,
                                 st.bulge_for(length, var))
            vias += [
                D.Via(S + up * 0.04),
                D.Via(S, stop=True, dwell=0.15, tag=f"human_grasp{i}"),
                D.Via(peak),
                D.Via(P + up * 0.03),
                D.Via(P, stop=True, dwell=0.1, tag=f"human_release{i}"),
                D.Via(P + up * 0.06, stop=True, time=0.3),
            ]
        vias += [D.Via(N, stop=True, dwell=0.1, tag="human_neutral")]
        human_path = D.human_path(vias, 1.3 * styles[0].speed, rng, var, t_min=0.25)  # practised, quicker
        return starts, places, human_path, D.record(human_path, rng, var)

    @staticmethod
    def _check(setup: D.Setup, k: int, starts, places, human_path, c_bottom, C, Q, robot) -> None:
        """Reach, table and clearance checks of demonstration ``k`` (:mod:`scenarios.feasibility`)."""
        cup, top = D.TAPERED_CUP, D.CUP
        for i, (s, p) in enumerate(zip(starts, places, strict=True), start=1):
            D.check_on_table(s, f"the human's cup {i} start", setup, fix="move Setup.human_cups")
            D.check_on_table(p, f"tower placement {k} (cup {i})", setup)
            D.check_human_reach(setup, p, f"tower placement {k} (cup {i})")
        robot_cup = ("the robot's cup", c_bottom[:2], top.radius, D.TABLE_Z + top.height)
        cup2 = ("cup 2", starts[1][:2], cup.radius, D.TABLE_Z + cup.height)
        D.check_clearance(setup, D.carried(human_path, "human_grasp1", "human_release1"), cup.radius,
                          "the human's cup 1", [robot_cup, cup2])
        D.check_clearance(setup, D.carried(human_path, "human_grasp2", "human_release2"), cup.radius,
                          "the human's cup 2", [robot_cup])
        D.check_on_table(c_bottom, "the robot's cup spot", setup, fix="move Setup.robot_cup")
        D.check_reach(setup, C, "the robot's cup spot", target=True)
        D.check_reach(setup, Q, f"tower placement {k}", target=True)
        D.check_reach(setup, robot, f"the robot movement of demonstration {k}")

    def predicates(self, demo: Demonstration) -> dict[str, Predicate]:
        return {"bridging": lambda ep: P.bridging(ep, "cup_r", "cup1", "cup2")}
