"""Plain data the simulator takes and returns (no tpinfer, no scenarios).

These small dataclasses are the whole interface between ``scenarios`` and
``sim``: a scene to build, a human movement to replay, a robot plan to track,
and the result of an episode. All positions are world coordinates in [m],
world z up, times in [s], angles in [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.constants import OBJECT_KINDS  # re-exported: sim.types.OBJECT_KINDS
from sim.errors import SimError


@dataclass(frozen=True)
class ObjectSpec:
    """One free object on the table.

    Args:
        name: unique name; the body (and its free joint) in the compiled model
            is called ``name`` and its sites ``name/<site>`` (e.g. ``cup_h/rim``).
        kind: one of :data:`OBJECT_KINDS`.
        pos: world position of the object's bottom centre, in [m] (z = the
            table top for an object standing on the table).
        yaw: rotation about world z, in [rad].
        inverted: stand the object upside down (tapered cups of the tower:
            wide end on the table).
        fixed: weld the object to the world (the paper sheet); never used for
            anything the robot must hold.
    """

    name: str
    kind: str
    pos: tuple[float, float, float]
    yaw: float = 0.0
    inverted: bool = False
    fixed: bool = False


@dataclass(frozen=True)
class HumanBody:
    """The replayed human's body as safety capsules: a torso and one arm ending in the replayed hand.

    Kinematic, never physical (``sim.human_body``): the shoulder sits at the seat, moved
    ``shoulder_half_width`` to the arm's side; the elbow comes from a two-link solution of the
    replayed hand point (or a recorded elbow marker, ``HumanReplay.elbow``); the torso leans
    toward the hand when the hand is beyond the arm's reach. Sizes are adult means, in [m]
    (upper arm 0.30 m shoulder-elbow, forearm 0.27 m elbow-wrist plus 0.09 m to the centre of
    the grip).

    Args:
        arm: ``"right"`` or ``"left"``: the side of the replayed hand.
        shoulder_half_width: lateral distance of the shoulder joint from the seat, in [m].
        upper_arm: shoulder-elbow length, in [m]; ``upper_arm_radius`` its capsule radius.
        forearm: elbow to the replayed hand point (the centre of the grip), in [m];
            ``forearm_radius`` its capsule radius.
        hand_radius: radius of the hand capsule, in [m]; it stands beside the hand point on the
            elbow's side, ``hand_offset`` away (the palm behind a held cup).
        torso_radius: radius of the torso capsule, in [m]; ``torso_length`` from the hip to the
            base of the neck, in [m].
        max_lean: largest horizontal shift of the shoulders toward a hand beyond reach, in [m].
    """

    arm: str = "right"
    shoulder_half_width: float = 0.19
    upper_arm: float = 0.30
    upper_arm_radius: float = 0.045
    forearm: float = 0.36
    forearm_radius: float = 0.04
    hand_radius: float = 0.035
    hand_offset: float = 0.05
    torso_radius: float = 0.15
    torso_length: float = 0.50
    max_lean: float = 0.35

    def __post_init__(self) -> None:
        if self.arm not in ("right", "left"):
            raise SimError(f"HumanBody.arm must be 'right' or 'left', got {self.arm!r}")
        for name in ("shoulder_half_width", "upper_arm", "upper_arm_radius", "forearm", "forearm_radius",
                     "hand_radius", "hand_offset", "torso_radius", "torso_length", "max_lean"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise SimError(f"HumanBody.{name} must be a finite length >= 0 in [m], got {v!r}")
        if min(self.upper_arm, self.forearm) <= 0:
            raise SimError("HumanBody.upper_arm and forearm must be > 0 m")


@dataclass(frozen=True)
class SceneSpec:
    """A setup of the table: where the robot sits and which objects stand where.

    Args:
        robot_base: world position of the Jaco base, in [m].
        robot_yaw: heading of the robot base about z, in [rad].
        objects: the free objects.
        human_seat: world position of the human's seat at shoulder height, in [m]: where the
            hand waits before and after a replay and where the body stands (``human_body``).
        human_yaw: heading the human faces, in [rad]; None: toward the table's centre.
        human_body: the human's torso and arm as safety capsules (:class:`HumanBody`), replayed
            with the hand; None: the hand alone (also when there is no ``human_seat``).
        tool: ``"pen"`` mounts a pen rigidly in the hand as a tool (signature
            task), else None. A mounted tool is part of the robot, not an
            object it holds.
        markers: optional reference polylines drawn into the scene and video,
            ``{name: (K, 3) array}`` (e.g. the true signature on the paper).
    """

    robot_base: tuple[float, float, float]
    robot_yaw: float
    objects: tuple[ObjectSpec, ...] = ()
    human_seat: tuple[float, float, float] | None = None
    tool: str | None = None
    markers: dict[str, np.ndarray] = field(default_factory=dict)
    human_yaw: float | None = None
    human_body: HumanBody | None = field(default_factory=HumanBody)


@dataclass(frozen=True)
class Carry:
    """The human holds object ``obj`` from ``t_grasp`` to ``t_release`` [s].

    While carried, the object's reference point (its centre for cups, the
    spout for the bottle) follows the replayed hand point.
    """

    obj: str
    t_grasp: float
    t_release: float


@dataclass(frozen=True)
class Handover:
    """The human offers a carried object and lets go only when the robot's grasp holds it (``sim.handover``).

    Args:
        obj: the object the human carries (a :class:`Carry` of the replay gives its grasp time;
            its ``t_release`` is ignored: the release rule decides).
        t_hold: replay time [s] at which the human holds the object out: the replay pauses
            there (the hand still, holding) until the human lets go, then goes on (the withdrawal).
        release_after_s: the declared release rule: the human lets go when all three fingers
            have touched the object, the gripper commanded closed, for this long, in [s].
        exchange_radius: the exchange zone, in [m]: while the robot's grasp point is this close
            to the human's grip, robot and human meet on purpose and the separation is not
            required (``sim.safety``); touching any human part still fails.
    """

    obj: str
    t_hold: float
    release_after_s: float = 0.3
    exchange_radius: float = 0.15

    def __post_init__(self) -> None:
        for name in ("t_hold", "release_after_s", "exchange_radius"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise SimError(f"Handover.{name} must be a finite number >= 0, got {v!r}")


@dataclass(frozen=True)
class HumanReplay:
    """A human movement replayed kinematically (a mocap hand).

    Args:
        times: (T,) increasing sample times from 0, in [s].
        points: (T, 3) the recorded point (cup centre while carrying, spout,
            fingertip) in world coordinates, in [m].
        carries: objects the hand carries and releases, in time order.
        tilt: optional (T,) tilt of a carried bottle about the horizontal axis
            perpendicular to the direction to ``pour_target`` (pouring), in [rad].
        pour_target: optional (3,) world point the bottle pours towards.
        elbow: optional (T, 3) recorded elbow marker in world coordinates, in [m]: the arm of
            ``SceneSpec.human_body`` points at it instead of the two-link solution (a row of NaN:
            not seen there, the two-link solution).
        grip_drop: how far below the replayed point the hand grips, in [m]: 0 holds a carried
            object from its side (the palm beside the point); > 0 from below (an object offered
            by its base: the palm under it, the forearm ending there).
        handover: the human offers an object to the robot (:class:`Handover`), or None.
    """

    times: np.ndarray
    points: np.ndarray
    carries: tuple[Carry, ...] = ()
    tilt: np.ndarray | None = None
    pour_target: tuple[float, float, float] | None = None
    elbow: np.ndarray | None = None
    grip_drop: float = 0.0
    handover: Handover | None = None


@dataclass(frozen=True)
class RobotPlan:
    """A robot movement to track with differential IK.

    Args:
        times: (T,) increasing times from the robot's start, in [s].
        points: (T, 3) world targets of the tracked point, in [m].
        gripper: (T,) gripper command in [0, 1]; >= 0.5 closes the fingers.
        site: which point ``points`` are: ``"pinch"`` (the hand's pinch site),
            ``"tool"`` (the tip of a mounted tool), or ``"held"`` (the centre of
            an object held in a top-down grasp: the pinch target is
            ``points + held_offset``; the simulator tracks for it the grasp
            point ``sim.scene.GRASP_SITE``, the pinch site moved 15 mm onto the
            symmetry plane of fingers 2-3, at the same height).
        held_offset: (3,) world offset from the held object's centre to the
            pinch site, in [m], used when ``site == "held"``.
        yaw: hand yaw policy: ``"face_base"`` turns the hand so finger 1 faces
            fingers 2-3 across the line from the robot base to the target, or a
            fixed yaw in [rad].
        compensate_in_hand: declared option: correct the placement from the
            held object's simulated pose in the hand (it shifts 1-6 mm at
            grasp). Never uses any true target position.
        open_aperture: declared pre-shape of the open hand: while the gripper
            command is open, the fingers go to the angle at which they leave a
            circle of this radius, in [m], about the grasp axis free
            (``sim.scene.finger_clearance``: the innermost finger part below
            2.5 cm above the grasp site), e.g. a cup's radius plus a margin,
            instead of opening fully (8.5 cm at ``sim.scene.FINGER_OPEN``).
            None (default): fully open. A property of the controller, the same
            for every plan of a task; it uses no target position.
        held_clearance: declared size of the held object: its lowest point below
            the tracked point, in [m] (a held cup's half height). While the
            gripper command is closed the controller keeps the tracked point at
            least this far above the table top, so the fingers never push the
            held object into the table (:func:`sim.control.held_floor`). None
            (default): no such guard. A property of the controller, the same for
            every plan of a task; it uses no target position.
    """

    times: np.ndarray
    points: np.ndarray
    gripper: np.ndarray
    site: str = "held"
    held_offset: tuple[float, float, float] = (0.0, 0.0, 0.02)
    yaw: str | float = "face_base"
    compensate_in_hand: bool = False
    open_aperture: float | None = None
    held_clearance: float | None = None


@dataclass
class EpisodeResult:
    """What an episode returns. A failed episode is a result, never a crash.

    Attributes:
        predicates: ``{name: bool}`` every physical predicate evaluated.
        success: all predicates true and no failure.
        failure: None, or a short reason ("unreachable target ...",
            "ik failure ...", "physics diverged at t=...").
        object_poses: final ``{name: (7,) [x y z qw qx qy qz]}``.
        ee_trajectory: (K, 3) executed tracked-point positions during the plan.
        ee_times: (K,) their times from the robot's start, in [s].
        sim_time_s: simulated time, in [s].
        wall_time_s: wall-clock time of the episode, in [s].
        physics_steps: number of ``mj_step`` calls.
        warnings: count of MuJoCo warnings raised during the episode.
        info: extras (tracking error, trace error, ...).
    """

    predicates: dict[str, bool] = field(default_factory=dict)
    success: bool = False
    failure: str | None = None
    object_poses: dict[str, np.ndarray] = field(default_factory=dict)
    ee_trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ee_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    physics_steps: int = 0
    warnings: int = 0
    info: dict[str, Any] = field(default_factory=dict)


def check_samples(owner: str, times: Any, points: Any) -> tuple[np.ndarray, np.ndarray]:
    """``times`` (T,) [s] and ``points`` (T, 3) [m] of a :class:`HumanReplay` or :class:`RobotPlan` as floats.

    Args:
        owner: the class name the messages name (``"HumanReplay"``, ``"RobotPlan"``).

    Raises:
        SimError: fewer than 2 times, points not (T, 3), NaN/inf, times not from >= 0 strictly increasing.
    """
    t = np.asarray(times, dtype=float)
    p = np.asarray(points, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise SimError(f"{owner}.times must be a 1-D array of >= 2 times in [s], got shape {t.shape}")
    if p.shape != (t.size, 3):
        raise SimError(f"{owner}.points must have shape ({t.size}, 3) to match times, got {p.shape}")
    if not (np.isfinite(t).all() and np.isfinite(p).all()):
        raise SimError(f"{owner}.times and points must be finite (no NaN or inf)")
    if t[0] < 0 or np.any(np.diff(t) <= 0):
        raise SimError(f"{owner}.times must start at >= 0 and increase strictly")
    return t, p


__all__ = [
    "OBJECT_KINDS", "Carry", "EpisodeResult", "Handover", "HumanBody", "HumanReplay", "ObjectSpec", "RobotPlan",
    "SceneSpec", "check_samples",
]
