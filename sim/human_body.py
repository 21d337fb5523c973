"""The replayed human's body: hand, forearm, upper arm and torso as kinematic safety capsules.

The human is replayed, not simulated (:mod:`sim.human`): only the hand point is
recorded. The rest of the arm is reconstructed from it, as a motion-capture
pipeline does with a sparse marker set:

1. The shoulder sits at the seat (``SceneSpec.human_seat``, shoulder height),
   ``HumanBody.shoulder_half_width`` to the arm's side of the heading
   ``SceneSpec.human_yaw``.
2. When the hand is farther than the arm reaches (98 % of upper arm plus
   forearm), the shoulders lean horizontally toward it (at most
   ``HumanBody.max_lean``) just enough to reach: :func:`lean`.
3. The elbow is the two-link solution (:func:`two_link_elbow`): on the circle
   of points ``upper_arm`` from the shoulder and ``forearm`` from the hand, the
   one lowest and most to the outside (the natural "elbow down and out"); or a
   recorded elbow marker (``HumanReplay.elbow``) when the recording has one (the
   upper arm points at it; rows of NaN, where it was not seen, take the two-link
   solution).
4. The hand capsule stands beside the hand point on the elbow's side (the palm
   behind a held cup), the forearm from the elbow to the wrist (``WRIST_TO_GRIP``
   short of the hand point), the upper arm from the shoulder to the elbow, the
   torso from the hip up to the leaning shoulders.

Each part is a mocap body ``human/<part>`` (:data:`PARTS`) holding one capsule
in the safety group (``sim.safety.SAFETY_GROUP``, contype = conaffinity = 0: it
never touches anything physically; ``sim.safety`` measures distances to it).
Capsule lengths are fixed; a part's pose is set every control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.types import HumanBody, SceneSpec

#: The human's parts, hand first (the name after ``human/`` of each mocap body).
PARTS = ("hand", "forearm", "upper_arm", "torso")
#: Collision group of the safety capsules (also ``sim.safety.SAFETY_GROUP``).
SAFETY_GROUP = 3
#: Colour of the drawn capsules (skin, translucent).
SKIN_RGBA = (0.93, 0.76, 0.62, 0.45)
#: Fraction of the arm's full length the two-link solution may use (a straight arm is singular).
REACH_FRACTION = 0.98
#: Half height of the hand capsule's axis, in [m], centred 3 cm above the hand point (the palm).
HAND_HALF_LENGTH = 0.025
HAND_ABOVE = 0.03
#: From the wrist (the forearm capsule's end) to the hand point, in [m]: the palm covers the rest.
WRIST_TO_GRIP = 0.07
#: How far below the seat (shoulder height) the torso capsule's top end lies, in [m].
NECK_BELOW_SEAT = 0.05


def body_name(part: str) -> str:
    """Name of the mocap body of a human part (``"human/forearm"``)."""
    return f"human/{part}"


def heading(scene: SceneSpec) -> float:
    """The heading the human faces, in [rad]: ``scene.human_yaw``, else toward the table's centre."""
    if scene.human_yaw is not None:
        return float(scene.human_yaw)
    seat = np.asarray(scene.human_seat if scene.human_seat is not None else (0.0, 1.0, 0.0), dtype=float)
    return math.atan2(-seat[1], -seat[0])


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Rows of ``v`` scaled to unit length; rows shorter than 1e-9 become ``fallback`` (broadcast)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    fb = np.broadcast_to(fallback, v.shape)
    return np.where(n > 1e-9, v / np.maximum(n, 1e-12), fb)


def lean(shoulder: np.ndarray, hand: np.ndarray, reach: float, max_lean: float) -> np.ndarray:
    """Horizontal shift (N, 3) [m] of the shoulder toward ``hand`` that brings it within ``reach`` [m].

    ``shoulder`` and ``hand`` are (N, 3) in [m]. The shift ``s h`` (h the horizontal unit vector
    from the shoulder to the hand) solves ``|hand - shoulder - s h| = reach`` for the least
    ``s >= 0``, clipped to ``[0, max_lean]``; 0 where the hand is within reach.
    """
    d = hand - shoulder
    dxy = np.hypot(d[:, 0], d[:, 1])
    h = np.zeros_like(d)
    h[:, :2] = np.where(dxy[:, None] > 1e-9, d[:, :2] / np.maximum(dxy[:, None], 1e-12), 0.0)
    inside = np.maximum(reach * reach - d[:, 2] ** 2, 0.0)
    s = np.clip(dxy - np.sqrt(inside), 0.0, max_lean)
    return s[:, None] * h


def two_link_elbow(shoulder: np.ndarray, hand: np.ndarray, upper: float, fore: float,
                   swivel: np.ndarray) -> np.ndarray:
    """Elbow positions (N, 3) [m] of a two-link arm from ``shoulder`` to ``hand`` (both (N, 3) [m]).

    The elbow lies ``upper`` [m] from the shoulder and ``fore`` [m] from the hand (law of cosines:
    at ``x = (upper^2 - fore^2 + d^2) / 2d`` along the shoulder-hand axis and
    ``sqrt(upper^2 - x^2)`` off it), on the side of the axis that ``swivel`` ((N, 3) or (3,))
    points to. A hand beyond ``upper + fore`` gets a straight arm toward it; a hand closer than
    ``|upper - fore|`` a folded one.
    """
    axis = hand - shoulder
    d = np.clip(np.linalg.norm(axis, axis=1), abs(upper - fore) + 1e-6, upper + fore - 1e-6)
    a = _unit(axis, np.array([0.0, 0.0, -1.0]))
    x = (upper * upper - fore * fore + d * d) / (2.0 * d)
    r = np.sqrt(np.maximum(upper * upper - x * x, 0.0))
    w = np.broadcast_to(swivel, axis.shape)
    w_perp = w - np.sum(w * a, axis=1, keepdims=True) * a
    down = np.array([0.0, 0.0, -1.0])
    alt = down - np.sum(down * a, axis=1, keepdims=True) * a
    w_perp = _unit(np.where(np.linalg.norm(w_perp, axis=1, keepdims=True) > 1e-6, w_perp, alt),
                   np.array([1.0, 0.0, 0.0]))
    return shoulder + x[:, None] * a + r[:, None] * w_perp


@dataclass(frozen=True)
class BodyPoses:
    """Capsule segments of every part over N samples: ``ends[part]`` is ((N, 3) from, (N, 3) to) in [m]."""

    ends: dict[str, tuple[np.ndarray, np.ndarray]]


def body_segments(scene: SceneSpec, hand: np.ndarray, elbow: np.ndarray | None = None,
                  grip_drop: float = 0.0) -> BodyPoses:
    """The parts' capsule axes for hand points ``hand`` (N, 3) [m] (and recorded elbows, (N, 3)).

    With ``grip_drop`` > 0 [m] the hand holds from below (``sim.types.HumanReplay.grip_drop``): the
    arm ends that far under the hand point and the hand capsule lies there, along the forearm.
    Without ``scene.human_body`` (or a seat) only the hand part is posed, beside the hand point
    toward the seat (the world's -y when there is no seat either).
    """
    point = np.atleast_2d(np.asarray(hand, dtype=float))
    hand = point - np.array([0.0, 0.0, float(grip_drop)])
    body = scene.human_body if scene.human_seat is not None else None
    psi = heading(scene)
    fwd = np.array([math.cos(psi), math.sin(psi), 0.0])
    ends: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    if body is None:
        toward = (np.zeros(3) if scene.human_seat is None else np.asarray(scene.human_seat, dtype=float)) - hand
        toward[:, 2] = 0.0
        u = _unit(toward, np.array([0.0, -1.0, 0.0])) if scene.human_seat is not None else np.array([0.0, -1.0, 0.0])
        ends["hand"] = _hand_axis(hand, np.broadcast_to(u, hand.shape), 0.05)
        return BodyPoses(ends)
    seat = np.asarray(scene.human_seat, dtype=float)
    side = np.array([math.sin(psi), -math.cos(psi), 0.0]) * (1.0 if body.arm == "right" else -1.0)
    shoulder0 = np.broadcast_to(seat + body.shoulder_half_width * side, hand.shape)
    reach = REACH_FRACTION * (body.upper_arm + body.forearm)
    shift = lean(shoulder0, hand, reach, body.max_lean)
    shoulder = shoulder0 + shift
    swivel = _unit(np.array([0.0, 0.0, -1.0]) + 0.5 * side, side)
    el = two_link_elbow(shoulder, hand, body.upper_arm, body.forearm, swivel)
    if elbow is not None:  # a recorded elbow marker where it was seen (NaN rows: occluded, the two-link one)
        marker = np.atleast_2d(np.asarray(elbow, dtype=float))
        seen = np.isfinite(marker).all(axis=1)
        el[seen] = marker[seen]
    up_dir = _unit(el - shoulder, -fwd)
    fore_dir = _unit(hand - el, fwd)
    elbow_pt = shoulder + body.upper_arm * up_dir
    ends["upper_arm"] = (shoulder, elbow_pt)
    ends["forearm"] = (hand - body.forearm * fore_dir, hand - WRIST_TO_GRIP * fore_dir)
    back = -fore_dir.copy()
    back[:, 2] = 0.0
    back = _unit(back, -fwd)
    if grip_drop > 0:  # the palm under the offered object, along the forearm
        ends["hand"] = (hand + HAND_HALF_LENGTH * back, hand - HAND_HALF_LENGTH * back)
    else:
        ends["hand"] = _hand_axis(hand, back, body.hand_offset)
    hip = seat - np.array([0.0, 0.0, NECK_BELOW_SEAT + body.torso_length])
    top = hip + np.array([0.0, 0.0, body.torso_length]) + shift
    tdir = _unit(top - hip, np.array([0.0, 0.0, 1.0]))
    ends["torso"] = (np.broadcast_to(hip, hand.shape).copy(), hip + body.torso_length * tdir)
    return BodyPoses(ends)


def _hand_axis(hand: np.ndarray, toward: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """The hand capsule's vertical axis: ``offset`` [m] beside the hand point along ``toward``, the palm's height."""
    c = hand + offset * toward
    lo = c + np.array([0.0, 0.0, HAND_ABOVE - HAND_HALF_LENGTH])
    hi = c + np.array([0.0, 0.0, HAND_ABOVE + HAND_HALF_LENGTH])
    return lo, hi


def radius(scene: SceneSpec, part: str) -> float:
    """Capsule radius of ``part``, in [m] (the hand's default without a body)."""
    body = scene.human_body or HumanBody()
    return {"hand": body.hand_radius, "forearm": body.forearm_radius, "upper_arm": body.upper_arm_radius,
            "torso": body.torso_radius}[part]


def half_length(scene: SceneSpec, part: str) -> float:
    """Half length of ``part``'s capsule axis, in [m]."""
    body = scene.human_body or HumanBody()
    return {"hand": HAND_HALF_LENGTH, "forearm": 0.5 * (body.forearm - WRIST_TO_GRIP),
            "upper_arm": 0.5 * body.upper_arm,
            "torso": 0.5 * body.torso_length}[part]


def posed_parts(scene: SceneSpec) -> tuple[str, ...]:
    """The parts a scene has: all of :data:`PARTS` with a body and a seat, else the hand alone."""
    return PARTS if (scene.human_body is not None and scene.human_seat is not None) else ("hand",)


def segment_pose(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (midpoint) [m] and quaternion (w, x, y, z) turning z onto ``b - a``, for one segment."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    n = float(np.linalg.norm(d))
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    if n > 1e-9:
        mujoco.mju_quatZ2Vec(quat, d / n)
    return 0.5 * (np.asarray(a, dtype=float) + np.asarray(b, dtype=float)), quat


def add_body(spec: mujoco.MjSpec, scene: SceneSpec, park: np.ndarray) -> None:
    """Add the mocap body and capsule of every part of ``scene`` to ``spec``, posed for the hand at ``park``."""
    segs = body_segments(scene, park[None, :])
    for part in posed_parts(scene):
        a, b = segs.ends[part]
        pos, quat = segment_pose(a[0], b[0])
        body = spec.worldbody.add_body(name=body_name(part), mocap=True, pos=pos, quat=quat)
        body.add_geom(name=f"{body_name(part)}/volume", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      size=[radius(scene, part), half_length(scene, part), 0.0], contype=0, conaffinity=0,
                      group=SAFETY_GROUP, rgba=list(SKIN_RGBA), density=0.0)


class BodyDriver:
    """Poses the parts' mocap bodies along a replayed hand path (precomputed at the replay's samples).

    Args:
        model: the compiled scene (:func:`sim.scene.build_scene`).
        scene: its spec.
        times: (T,) replay times [s]; ``points``: (T, 3) hand points [m]; ``elbow``: (T, 3) or None;
        grip_drop: the hand's grip below the points, in [m] (:func:`body_segments`).
    """

    def __init__(self, model: mujoco.MjModel, scene: SceneSpec, times: np.ndarray, points: np.ndarray,
                 elbow: np.ndarray | None = None, grip_drop: float = 0.0) -> None:
        self.times = np.asarray(times, dtype=float)
        self.grip_drop = float(grip_drop)
        segs = body_segments(scene, np.asarray(points, dtype=float), elbow, self.grip_drop)
        self._parts = []
        for part in posed_parts(scene):
            a, b = segs.ends[part]
            mocap = int(model.body_mocapid[model.body(body_name(part)).id])
            self._parts.append((mocap, np.asarray(a), np.asarray(b)))

    def apply(self, data: mujoco.MjData, t: float) -> None:
        """Set every part's mocap pose for replay time ``t`` [s] (segment ends interpolated linearly)."""
        tt = self.times
        i = int(np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2))
        w = float(np.clip((t - tt[i]) / (tt[i + 1] - tt[i]), 0.0, 1.0))
        for mocap, a, b in self._parts:
            pa = a[i] + w * (a[i + 1] - a[i])
            pb = b[i] + w * (b[i + 1] - b[i])
            pos, quat = segment_pose(pa, pb)
            data.mocap_pos[mocap] = pos
            data.mocap_quat[mocap] = quat


__all__ = ["PARTS", "BodyDriver", "BodyPoses", "add_body", "body_name", "body_segments", "heading", "lean",
           "posed_parts", "two_link_elbow"]
