"""Signature (thesis §5.1.4, app. A setup 4): the human shows where and how to sign, the robot signs there.

A sheet of paper (A4, fixed) lies in front of the human. The human points to
a spot on it (the recorded point is the thumb-index point, §5.2), then draws a
short stroke (4-6 cm, :data:`STROKE_LENGTH`) from the spot along the signing
line, 1.2 cm above the paper, and lifts the hand (the recording ends 3 cm
above the stroke's end; :func:`human_gesture`). The robot, a pen mounted in
its hand, writes a fixed cursive signature ("lele": four loops with a lead-in
and a tail, 11 cm long, 1.5-3 cm tall; :func:`signature_local`) centred on the
spot and running along the stroke's direction, then lifts the pen. One
position, nine demonstrations (the arm's reach, app. A).

The stroke is a declared convention of this testbed, not the thesis: in §5.1.4
the human only points, so the signature's orientation (the object frame's yaw,
drawn independently of both agents' movements) could not be seen in the human
movement, and a method's success would rest partly on the luck of the draw
(measured: a yaw-only TP-inference's inferred yaw was off by 14-18 deg median, worse than the
training-mean yaw). DESIGN.md ("What a verdict must satisfy") requires every
task parameter that success depends on to be visible in what the method is
given; with the stroke, the human movement carries both the spot (the
object frame's origin) and the signing direction (its x axis), so a verdict
measures the method, not the generator (study signature_observability,
``studies/signature_observability/signature_observability.py``: median yaw error 0.3-1.1 deg
per seed). Events: ``human_point`` / ``human_point_end`` (the
pointing dwell), ``human_stroke`` (leaving the spot) and ``human_stroke_end``
(the stroke's end), ``human_lift``.

Object frame: origin on the paper at the pointed spot (the signature's centre),
x along the writing direction (left to right as the human reads; the stroke's
direction), yaw = the human frame's yaw - 90 deg + U(-0.35, 0.35) rad; spots on
a 3 x 3 grid of 4.5 x 6 cm with 8 mm jitter, all inside the sheet.

Success: ``sim.predicates.trace_matches`` of the pen-tip trace against the
signature placed at the TRUE spot, mean distance <= 1.0 cm and largest
distance <= 2.5 cm. Why: the letters are 1.5-3 cm tall and their loops ~2 cm
wide, so a trace whose mean deviation is below 1 cm keeps every loop in its
letter (legible, the same name), while tracking noise of a few millimetres
passes; a signature moved by 1.5 cup radii (4.5 cm, the validity shift) lies
beside its place (mean deviation ~4.5 cm) and must fail.
"""

from __future__ import annotations

import numpy as np

from scenarios.data import RecordedObject, RecordingSpec
from scenarios.generator import toolkit as D
from scenarios.layout.instance import ObjectSpec, TaskInstance
from scenarios.tasks.base import Predicate, ViaPointTask, demonstration, register
from scenarios.tasks.facts import TaskFacts, obj, seat
from sim import predicates as P
from sim.constants import TRACE_MAX_TOL, TRACE_MEAN_TOL
from tpinfer import Demonstration

#: Writing speed (mean over the signature), in [m/s].
WRITE_SPEED = 0.035
#: The human's pointing finger stops this far above the paper, in [m]; the stroke is drawn at this height.
POINT_HEIGHT = 0.012
#: Length of the human's stroke along the signing line, drawn uniformly per demonstration, in [m].
STROKE_LENGTH = (0.04, 0.06)
#: The human lifts the hand this far after the stroke (the recording ends there), in [m].
STROKE_LIFT = 0.03
#: Pen lift between the approach and the writing, in [m].
PEN_LIFT = 0.04
#: The pen tip's target height above the paper surface, in [m]: the tip's contact is detected
#: within 2 mm (assets/pen.xml margin), so 1 mm above the sheet draws without pressing.
PEN_DEPTH = 0.001
HUMAN_NEUTRAL = (0.10, -0.12, 0.16)
ROBOT_NEUTRAL = D.robot_neutral(None)
#: Paper centre in the human frame (depth, lateral), in [m].
PAPER_CENTRE = (0.23, 0.0)

SIGNATURE_SETUP = D.Setup(
    "position 1", human_xy=(0.0, -0.35), human_yaw=0.5 * np.pi, robot_xy=(0.0, 0.35), robot_yaw=-0.5 * np.pi,
    region=PAPER_CENTRE, spacing=(0.045, 0.06), jitter=0.008, robot_cup=(0.28, 0.24),
)


def signature_local(n: int = 400) -> np.ndarray:
    """The signature as an (n, 3) polyline in the object frame (z = 0), centred on the origin, in [m].

    Four cursive loops of alternating height (``l e l e``): a prolate cycloid
    ``x = a u - b sin u``, ``y = c(u) (1 - cos u) / 2`` with a lead-in stroke and
    an upward tail.
    """
    loops = 4
    u = np.linspace(0.0, 2.0 * np.pi * loops, n - 60)
    a, b = 0.0036, 0.0075
    heights = np.array([0.030, 0.016, 0.030, 0.016])
    k = np.clip((u / (2.0 * np.pi)).astype(int), 0, loops - 1)
    c = heights[k]
    x = a * u - b * np.sin(u)
    y = c * (1.0 - np.cos(u)) / 2.0
    lead_t = np.linspace(0.0, 1.0, 30, endpoint=False)
    lead = np.stack([-0.015 + 0.015 * lead_t, -0.004 + 0.004 * lead_t**2], axis=1)
    tail_t = np.linspace(0.0, 1.0, 31)[1:]
    tail = np.stack([x[-1] + 0.016 * tail_t, y[-1] + 0.012 * tail_t**1.5], axis=1)
    xy = np.vstack([lead, np.stack([x, y], axis=1), tail])
    xy -= 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    return np.hstack([xy, np.zeros((xy.shape[0], 1))])


def paper_surface_z() -> float:
    """World height of the paper's top surface, in [m]."""
    return D.TABLE_Z + D.PAPER_THICKNESS


def signature_world(demo_or_frame) -> np.ndarray:
    """The signature placed at an object frame (or a demonstration's), on the paper, world (K, 3)."""
    fr = demo_or_frame.frame("object") if isinstance(demo_or_frame, Demonstration) else demo_or_frame
    pts = fr.apply(signature_local())
    pts[:, 2] = paper_surface_z()
    return pts


@register
class Signature(ViaPointTask):
    """Sign at the spot the human points to."""

    name = "signature"
    setups = (SIGNATURE_SETUP,)  # one position (the arm's reach, app. A)
    cup_radius = D.CUP.radius
    tool = "pen"
    #: The frames: the seats and the signature's place on the sheet (the task parameter: the spot and the
    #: signing direction, both shown by the human's stroke).
    facts = TaskFacts((seat("human"), seat("robot"), obj("object")))
    yaw_offset = -0.5 * np.pi
    yaw_spread = 0.35
    # recordings: the paper (fixed) is mapped as an object; the task point is where the pen touches down,
    # and the robot must then write for at least 2 s (the signature takes ~8 s at WRITE_SPEED)
    recording = RecordingSpec(
        task="signature", objects=(RecordedObject("paper", "paper", fixed=True),),
        touch_object="paper",
        task_point_event="robot_write",
        shift_events=("start", "robot_write", "end", "end"),
        site="tool",
        min_after_task_point_s=2.0)

    def make_demo(self, setup: D.Setup, placement: D.Placement, k: int, rng: np.random.Generator,
                  var: D.Variability) -> Demonstration:
        hf, rf, of = setup.human_frame, setup.robot_frame, placement.frame
        style = D.Style.draw(var, rng)
        spot = np.array([placement.b[0], placement.b[1], paper_surface_z()])
        human_path, stroke = human_gesture(hf.apply(HUMAN_NEUTRAL), spot, of, style, rng, var)
        human = D.record(human_path, rng, var)
        sig = signature_world(of)
        sig[:, 2] += PEN_DEPTH
        robot_path = robot_signing(rf.apply(ROBOT_NEUTRAL), sig, style, rng, var)
        robot = D.record_robot(robot_path, rng, var)

        self._check_paper(setup, of, k)
        D.check_human_reach(setup, stroke, f"signature spot {k}")
        D.check_reach(setup, sig, f"the signature of demonstration {k}", target=True)
        D.check_reach(setup, robot, f"the robot movement of demonstration {k}")

        hev, rev = human_path.fractions(), robot_path.fractions()
        paper = hf.apply([*PAPER_CENTRE, 0.0])
        inst = TaskInstance(
            task=self.name, position=0, demo=k, setup=setup, frames={"human": hf, "robot": rf, "object": of},
            objects=(ObjectSpec("paper", "paper", paper, setup.human_yaw - 0.5 * np.pi, fixed=True),),
            carries=(), placements={"paper": paper, "spot": spot},
            events=D.merge_events(hev, rev), human_duration=human_path.duration,
            robot_duration=robot_path.duration, task_point=D.step_of(rev["robot_write"]),
            shift_window=(0.0, rev["robot_above"], 1.0, 1.0), site="tool", held_offset=(0.0, 0.0, 0.0),
            success_params=("object",), style={"big_move": style.big, "overshoot_m": style.overshoot,
                                               "stroke_m": float(np.linalg.norm(stroke[1] - stroke[0]))},
        )
        return demonstration(human, robot, np.zeros(human.shape[0]), inst)

    def _check_paper(self, setup: D.Setup, of, k: int, margin: float = 0.01) -> None:
        """The signature must lie on the sheet (with ``margin`` [m])."""
        paper = setup.human_frame.apply([*PAPER_CENTRE, 0.0])
        rot = D.Placement(tuple(paper), setup.human_yaw - 0.5 * np.pi).frame
        local = rot.apply_inverse(of.apply(signature_local()))
        hx, hy = 0.5 * D.PAPER_SIZE[0] - margin, 0.5 * D.PAPER_SIZE[1] - margin
        if np.abs(local[:, 0]).max() > hx or np.abs(local[:, 1]).max() > hy:
            raise D.UnreachableSetupError(
                f"{setup.name}: the signature of spot {k} runs off the {D.PAPER_SIZE[0]} x {D.PAPER_SIZE[1]} m "
                "paper; move the signature spots (region/spacing) towards the paper centre"
            )

    def markers(self, demo: Demonstration) -> dict[str, np.ndarray]:
        return {"signature": signature_world(demo)}

    def predicates(self, demo: Demonstration) -> dict[str, Predicate]:
        reference = signature_world(demo)
        return {"signature": lambda ep: P.trace_matches(ep, reference, mean_tol=TRACE_MEAN_TOL,
                                                        max_tol=TRACE_MAX_TOL)}


def stroke_points(spot: np.ndarray, object_frame, length: float) -> np.ndarray:
    """The human's stroke: (2, 3) start (above the spot) and end, ``length`` [m] along the object x axis, in [m].

    Both lie :data:`POINT_HEIGHT` above the paper (``spot`` is on its surface).
    """
    x_axis = np.asarray(object_frame.A, dtype=np.float64)[:, 0].copy()
    x_axis[2] = 0.0
    x_axis /= np.linalg.norm(x_axis)
    start = np.asarray(spot, dtype=np.float64) + np.array([0.0, 0.0, POINT_HEIGHT])
    return np.stack([start, start + length * x_axis])


def human_gesture(neutral: np.ndarray, spot: np.ndarray, object_frame, style: D.Style,
                  rng: np.random.Generator, var: D.Variability):
    """The human's movement: reach, point at ``spot``, stroke along the signing line, lift.

    Via-points (min-jerk, the demonstration's own rhythm): the neutral hand
    ``neutral`` [m], a raised bulging via-point, 2.5 cm above the spot, the
    pointing stop :data:`POINT_HEIGHT` above it (``human_point``, 0.2 s dwell),
    the stroke's end :data:`STROKE_LENGTH` along the object frame's x axis
    (``human_stroke`` = leaving the spot, ``human_stroke_end`` = arriving at the
    end) and :data:`STROKE_LIFT` above it, where the recording ends.

    Returns:
        (the :class:`scenarios.generator.paths.MinJerkPath`, the (2, 3) stroke start and end in [m]).
    """
    up = np.array([0.0, 0.0, 1.0])
    stroke = stroke_points(spot, object_frame, float(rng.uniform(*STROKE_LENGTH)))
    E = stroke[0]
    length = float(np.hypot(*(E - neutral)[:2]))
    path = D.human_path([
        D.Via(neutral, stop=True, dwell=0.2),
        D.Via(D.bulge_point(neutral, E, 0.45, 0.03 + 0.5 * style.overshoot, style.bulge_for(length, var))),
        D.Via(E + up * 0.025),
        D.Via(E, stop=True, dwell=0.2, tag="human_point"),
        D.Via(stroke[1], stop=True, tag="human_stroke_end"),
        D.Via(stroke[1] + up * STROKE_LIFT, stop=True, tag="human_lift"),
    ], style.speed, rng, var, t_min=0.35)
    path.events["human_stroke"] = path.events["human_point_end"]
    return path, stroke


def robot_signing(neutral: np.ndarray, sig: np.ndarray, style: D.Style, rng: np.random.Generator,
                  var: D.Variability) -> D.ChainPath:
    """The robot's movement: from ``neutral`` above the signature's start, pen down, write ``sig``, lift.

    ``sig`` is the (K, 3) world pen-tip polyline, in [m]; events ``robot_above``,
    ``robot_pen_down``, ``robot_write``, ``robot_write_end``, ``robot_pen_up``.
    """
    up = np.array([0.0, 0.0, 1.0])
    write = D.PolylinePath(sig, sig_len_time(sig, style.robot_speed / D.Variability().robot_speed))
    write.events = {"robot_write": 0.0}
    approach = D.robot_path([
        D.Via(neutral, stop=True, dwell=0.2),
        D.Via(sig[0] + up * PEN_LIFT, stop=True, tag="robot_above"),
        D.Via(sig[0], stop=True, dwell=0.3, tag="robot_pen_down", time=0.8),
    ], style.robot_speed, rng, var)
    lift = D.MinJerkPath([D.Via(sig[-1], stop=True, tag="robot_write_end"),
                          D.Via(sig[-1] + up * PEN_LIFT, stop=True, tag="robot_pen_up", time=0.7)],
                         speed=style.robot_speed)
    return D.ChainPath([approach, write, lift])


def sig_len_time(sig: np.ndarray, speed_factor: float) -> float:
    """Writing time of a signature polyline at :data:`WRITE_SPEED` times ``speed_factor``, in [s]."""
    length = float(np.linalg.norm(np.diff(sig, axis=0), axis=1).sum())
    return length / (WRITE_SPEED * speed_factor)
