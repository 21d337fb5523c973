"""Human-robot safety: distances to every human part, contact, and speed-and-separation monitoring.

The human side is the body's safety capsules (hand, forearm, upper arm, torso:
:mod:`sim.human_body`, collision group :data:`SAFETY_GROUP`) and every collision
geom of an object the human holds now (the replayed human's carry weld is
active: the human is kinematic, ``sim.human``). The robot side is every
collision geom of the arm, hand and fingers (a mounted tool included) and of the
object the robot holds now (``Episode.robot_held``: held by finger contacts
only, never a weld). The
capsules make no physical contact (contype = conaffinity = 0): a kinematic
human has infinite mass and would shove the arm anywhere, and any touch fails
the episode anyway, so a contact is geometric: a signed distance <= 0
(:data:`CONTACT_DISTANCE`).

Separation is judged as speed-and-separation monitoring does it (ISO/TS 15066,
clause 5.5.4, eq. 1 with the robot's stopping distance for a constant
deceleration): at every sample and for every robot-human pair at distance
``d`` [m] with unit direction ``n`` from the robot's nearest point to the
human's,

    S_p = v_h (T_r + T_s) + v_r T_r + v_r T_s / 2 + C

where ``v_r`` is the robot geom's speed toward the human (``max(0, v . n)``),
``v_h`` the human part's speed toward the robot, ``T_r`` the reaction time,
``T_s`` the stopping time and ``C`` a margin (:class:`SeparationPolicy`). A
sample where ``d < S_p`` while that robot geom moves (faster than
``rest_speed``) is a breach; it is a violation unless the arm is at rest (its
links, the fingers' own opening and closing aside) within ``T_r + T_s`` of it,
which is what the protective distance is for: the robot must stop before the
human can reach it. A robot at rest may be
approached, as in the standard. Speeds are the displacements of the geoms'
centres over the last 0.1 s of samples (:data:`VELOCITY_WINDOW_S`), as a
tracker would smooth them.

:class:`HumanProximityMonitor` is an episode observer (``Episode.add_observer``,
at the control rate). Each sample it bounds every pair's distance from below by
the distance of the geoms' bounding spheres and asks ``mujoco.mj_geomDistance``
only for the pairs that could beat the running minimum or come within the
largest protective distance, so both are exact at the samples at little cost.
Distances are in [m]; :data:`DISTANCE_CUTOFF` caps them.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim.errors import SimError
from sim.human_body import PARTS, SAFETY_GROUP, body_name
from sim.scene import weld_name

#: Largest distance measured, in [m]: farther pairs count as this far.
DISTANCE_CUTOFF = 1.0
#: A signed distance at or below this is a contact, in [m].
CONTACT_DISTANCE = 0.0
#: Window of the geoms' velocity estimate, in [s] (:meth:`HumanProximityMonitor._velocities`).
VELOCITY_WINDOW_S = 0.1
#: Name of the contact predicate the episode adds to every task's predicates.
PREDICATE = "no_contact_with_human"
#: Name of the separation predicate (:class:`SeparationPolicy`).
SEPARATION_PREDICATE = "separation_kept"


@dataclass(frozen=True)
class SeparationPolicy:
    """Parameters of the protective separation distance (ISO/TS 15066 speed and separation monitoring).

    The defaults are a priori, not fitted to any result: ``reaction_time_s`` 0.1 s (a 100 Hz
    tracking and control loop with its latency), ``stopping_time_s`` 0.2 s (a light arm's
    category-2 stop from table-task speeds), ``margin_m`` 0.05 m (the intrusion distance of a
    tracked hand, ISO 13855's C for a 40 mm detection capability), ``rest_speed_mps`` 0.02 m/s.

    Args:
        reaction_time_s: T_r, in [s].
        stopping_time_s: T_s, in [s].
        margin_m: C, in [m].
        human_speed_mps: v_h as a constant, in [m/s] (ISO 13855's 1.6 for an untracked human);
            None: each human part's measured speed toward the robot.
        rest_speed_mps: a robot geom slower than this is at rest and may be approached, in [m/s].
    """

    reaction_time_s: float = 0.1
    stopping_time_s: float = 0.2
    margin_m: float = 0.05
    human_speed_mps: float | None = None
    rest_speed_mps: float = 0.02

    def __post_init__(self) -> None:
        for name in ("reaction_time_s", "stopping_time_s", "margin_m", "rest_speed_mps", "human_speed_mps"):
            v = getattr(self, name)
            if name == "human_speed_mps" and v is None:
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise SimError(f"SeparationPolicy.{name} must be a finite number >= 0, got {v!r}")

    def protective_distance(self, v_robot: Any, v_human: Any) -> Any:
        """S_p in [m] for the robot's speed toward the human and the human's toward the robot, in [m/s]
        (floats, or arrays that broadcast)."""
        vh = v_human if self.human_speed_mps is None else self.human_speed_mps
        tr, ts = self.reaction_time_s, self.stopping_time_s
        return vh * (tr + ts) + v_robot * tr + 0.5 * v_robot * ts + self.margin_m


@dataclass(frozen=True)
class Violation:
    """The first sample below the protective distance: time [s], human part, distance and S_p [m]."""

    time: float
    part: str
    distance: float
    required: float


def _collision_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    """Geoms of ``body`` that collide physically (contype or conaffinity non-zero)."""
    return [int(g) for g in np.flatnonzero(model.geom_bodyid == body)
            if model.geom_contype[g] or model.geom_conaffinity[g]]


def human_part_geoms(model: mujoco.MjModel) -> dict[int, str]:
    """``{geom id: part}`` of the human's safety capsules in a compiled scene."""
    out: dict[int, str] = {}
    for part in PARTS:
        try:
            b = model.body(body_name(part)).id
        except KeyError:
            continue
        for g in np.flatnonzero(model.geom_bodyid == b):
            if model.geom_group[g] == SAFETY_GROUP:
                out[int(g)] = part
    return out


class HumanProximityMonitor:
    """Running minimum distance, first contact and first separation violation over an episode (an observer).

    Args:
        ep: the :class:`sim.episode.Episode` (reads ``model``, ``data``,
            ``robot_geom_ids``, ``robot_held`` and the objects of ``ep.scene``).
        policy: the separation's parameters (:class:`SeparationPolicy`).

    Attributes:
        min_distance: smallest signed distance sampled so far, in [m] (capped at
            :data:`DISTANCE_CUTOFF`); ``min_time``: the simulated time of it, in [s];
            ``min_part``: the human part it was to (``"hand"``, ``"forearm"``, ``"upper_arm"``,
            ``"torso"`` or ``"object:<name>"`` for an object the human held).
        first_contact: simulated time of the first sample at or below
            :data:`CONTACT_DISTANCE`, in [s], or None; ``contact_part``: its part.
        violation: the first :class:`Violation` of the separation (a breach the robot did not stop
            for within ``T_r + T_s``; its time is the breach's), or None.
        min_margin: smallest ``d - S_p`` over the samples where a robot geom moved, in [m].
        count_from: samples before this simulated time [s] are not counted: the episode sets it to
            the robot's start. The robot resting in its home pose before its plan starts cannot be
            blamed for a human who brushes it while demonstrating (that is the demonstration's).
        exempt: names of objects that belong to neither side (a handed-over object, which both
            hold during the exchange); set by the task's episode.
        exchanging: while True (a handover's exchange, set by the episode) the separation is not
            required (robot and human meet on purpose); contact with a human part still counts.
    """

    def __init__(self, ep: Any, policy: SeparationPolicy | None = None) -> None:
        m = ep.model
        self.model, self.data = m, ep.data
        self.policy = policy or SeparationPolicy()
        self._parts = human_part_geoms(m)
        self._hand = sorted(self._parts)
        self._robot = sorted(g for g in ep.robot_geom_ids if m.geom_contype[g] or m.geom_conaffinity[g])
        fingers = set(getattr(ep, "finger_geom_ids", ()))
        self._arm = np.asarray([g for g in self._robot if g not in fingers], dtype=int)  # at rest: the arm stopped
        self._objects: dict[str, list[int]] = {}
        self._welds: dict[str, int] = {}
        for o in ep.scene.objects:
            self._objects[o.name] = _collision_geoms(m, m.body(o.name).id)
            if not o.fixed:
                self._welds[o.name] = int(m.equality(weld_name(o.name)).id)
        for name, geoms in self._objects.items():
            for g in geoms:
                self._parts.setdefault(g, f"object:{name}")
        self._ep = ep
        self._fromto = np.zeros(6)
        self._history: deque[tuple[float, np.ndarray]] = deque()  # (time [s], geom_xpos) of recent samples
        self.min_distance = DISTANCE_CUTOFF
        self.min_time: float | None = None
        self.min_part: str | None = None
        self.first_contact: float | None = None
        self.contact_part: str | None = None
        self.violation: Violation | None = None
        self._breach: Violation | None = None  # the first sample of a breach not yet judged
        self.min_margin = math.inf
        self.count_from = 0.0
        self.exempt: frozenset[str] = frozenset()
        self.exchanging = False
        self.near: list[tuple[float, float]] = []  # (distance [m], human speed toward the robot [m/s]) of near pairs
        self.lookahead_speed = 0.0  # a robot speed [m/s] whose protective distance the near pairs cover

    def human_geoms(self) -> list[int]:
        """The human side now: the safety capsules and the objects whose carry weld is active."""
        held = [g for name, eq in self._welds.items() if self.data.eq_active[eq] and name not in self.exempt
                for g in self._objects[name]]
        return self._hand + held

    def robot_geoms(self) -> list[int]:
        """The robot side now: arm, hand, fingers (tool) and the object the robot holds."""
        held = getattr(self._ep, "robot_held", None)
        extra = self._objects.get(held, []) if held is not None and held not in self.exempt else []
        return self._robot + extra

    def part(self, geom: int) -> str:
        """The human part a human-side geom belongs to."""
        return self._parts.get(int(geom), "hand")

    def distance_now(self) -> float:
        """Smallest signed distance between the two sides now, in [m] (capped at :data:`DISTANCE_CUTOFF`)."""
        return self._pairs(np.inf, None)[0]

    def _velocities(self) -> np.ndarray:
        """(ngeom, 3) velocities of every geom's centre, in [m/s]: the displacement over the last
        :data:`VELOCITY_WINDOW_S` of samples (a tracker's smoothing: the replayed mocap's noise would
        make single-step differences spike), zeros at the first sample."""
        t, pos = float(self.data.time), self.data.geom_xpos.copy()
        self._history.append((t, pos))
        while len(self._history) > 2 and t - self._history[1][0] >= VELOCITY_WINDOW_S - 1e-9:
            self._history.popleft()
        t0, p0 = self._history[0]
        if t - t0 <= 1e-9:
            return np.zeros_like(pos)
        return (pos - p0) / (t - t0)

    def _lower_bounds(self, hum: np.ndarray, rob: np.ndarray) -> np.ndarray:
        """(H, R) lower bounds of the pairs' distances, in [m]: a robot geom's bounding sphere against a human
        capsule's axis segment (its radius), else against the human geom's bounding sphere."""
        m, d = self.model, self.data
        c_r = d.geom_xpos[rob]  # (R, 3)
        c_h = d.geom_xpos[hum]  # (H, 3)
        half = np.where(m.geom_type[hum] == mujoco.mjtGeom.mjGEOM_CAPSULE, m.geom_size[hum, 1], 0.0)
        radius = np.where(half > 0, m.geom_size[hum, 0], m.geom_rbound[hum])
        axis = d.geom_xmat[hum].reshape(-1, 3, 3)[:, :, 2] * half[:, None]  # (H, 3), centre to an end
        rel = c_r[None, :, :] - c_h[:, None, :]  # (H, R, 3)
        along = np.einsum("hrk,hk->hr", rel, axis) / np.maximum(half * half, 1e-12)[:, None]
        t = np.clip(along, -1.0, 1.0) * (half > 0)[:, None]
        closest = rel - t[:, :, None] * axis[:, None, :]
        return np.linalg.norm(closest, axis=2) - radius[:, None] - m.geom_rbound[rob][None, :]

    def _pairs(self, beat: float, vel: np.ndarray | None) -> tuple[float, int, tuple[float, int, float, float]]:
        """The nearest pair below ``beat`` ``(distance, human geom)`` and, with ``vel``, the pair with the
        least ``d - S_p`` among moving robot geoms ``(margin, human geom, d, S_p)``; distances capped."""
        m, d = self.model, self.data
        hum, rob = np.asarray(self.human_geoms()), np.asarray(self.robot_geoms())
        best, best_g, worst = DISTANCE_CUTOFF, -1, (math.inf, -1, math.inf, 0.0)
        if hum.size == 0 or rob.size == 0:
            return best, best_g, worst
        lower = self._lower_bounds(hum, rob)
        limit = np.full(lower.shape, min(beat, DISTANCE_CUTOFF))
        if vel is not None:  # each pair's protective distance at most, the robot at least at the look-ahead speed
            s_h = np.linalg.norm(vel[hum], axis=1)[:, None]
            s_r = np.maximum(np.linalg.norm(vel[rob], axis=1), self.lookahead_speed)[None, :]
            sp = self.policy.protective_distance(s_r, s_h)
            limit = np.maximum(limit, np.minimum(sp, DISTANCE_CUTOFF))
            self.near = []
        rest2 = self.policy.rest_speed_mps ** 2
        ft = self._fromto
        for i, j in zip(*np.nonzero(lower < limit), strict=True):
            gh, gr = int(hum[i]), int(rob[j])
            dist = float(mujoco.mj_geomDistance(m, d, gh, gr, DISTANCE_CUTOFF, ft))
            if dist < best:
                best, best_g = dist, gh
            if vel is None:
                continue
            hx, hy, hz, rx, ry, rz = ft.tolist()
            n = (hx - rx, hy - ry, hz - rz)  # from the robot's nearest point to the human's
            nn = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            if nn <= 1e-9:  # touching: the direction between the geoms' centres
                n = tuple((d.geom_xpos[gh] - d.geom_xpos[gr]).tolist())
                nn = max(math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1e-9)
            vh, vr = vel[gh].tolist(), vel[gr].tolist()
            v_h = max(0.0, -(vh[0] * n[0] + vh[1] * n[1] + vh[2] * n[2]) / nn)
            self.near.append((dist, v_h))
            if vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2] <= rest2:
                continue
            sp_ij = self.policy.protective_distance(max(0.0, (vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2]) / nn), v_h)
            if dist - sp_ij < worst[0]:
                worst = (dist - sp_ij, gh, dist, sp_ij)
        return best, best_g, worst

    def __call__(self, ep: Any) -> None:
        """One sample (the observer call): update the minimum, the first contact and the separation."""
        vel = self._velocities()
        handover = getattr(ep, "handover", None)
        if handover is not None:  # a handover's exchange (sim.handover): the offered object, the zone
            self.exempt, self.exchanging = handover.exempt, handover.exchanging
        if self.data.time < self.count_from - 1e-9:
            return
        dist, g, (margin, gm, d_sep, sp) = self._pairs(self.min_distance, vel)
        t = float(self.data.time)
        if dist < self.min_distance:
            self.min_distance, self.min_time, self.min_part = dist, t, self.part(g)
        if dist <= CONTACT_DISTANCE and self.first_contact is None:
            self.first_contact, self.contact_part = t, self.part(g)
        if not self.exchanging:
            self.min_margin = min(self.min_margin, margin)
        self._judge(t, margin, Violation(t, self.part(gm), d_sep, sp) if margin < 0 else None, vel)

    def _judge(self, t: float, margin: float, breach: Violation | None, vel: np.ndarray) -> None:
        """A breach (a moving robot within the protective distance) becomes a violation unless the robot
        is at rest within ``T_r + T_s`` of it, as the protective distance assumes (ISO/TS 15066)."""
        if self.violation is not None:
            return
        arm = self._arm
        at_rest = arm.size == 0 or float(np.linalg.norm(vel[arm], axis=1).max()) <= self.policy.rest_speed_mps
        if self._breach is not None:
            if at_rest or self.exchanging:
                self._breach = None  # the robot stopped in time (or the exchange began): kept
            elif t - self._breach.time > self.policy.reaction_time_s + self.policy.stopping_time_s + 1e-9:
                self.violation = self._breach
        elif breach is not None and not self.exchanging:
            self._breach = breach

    @property
    def no_contact(self) -> bool:
        """Whether no sample found a contact between the robot and the human."""
        return self.first_contact is None

    @property
    def separation_kept(self) -> bool:
        """Whether no sample fell below the protective separation distance (contact included)."""
        return self.violation is None and self.first_contact is None

    def summary(self) -> dict[str, Any]:
        """The record's safety fields: least distance and its part, contact and separation, in [m] and [s]."""
        v = self.violation
        return {
            "min_human_robot_distance_m": self.min_distance,
            "closest_human_part": self.min_part,
            "human_contact_s": self.first_contact,
            "human_contact_part": self.contact_part,
            "separation_violation": None if v is None else {
                "time_s": v.time, "part": v.part, "distance_m": v.distance, "required_m": v.required},
            "min_separation_margin_m": None if not math.isfinite(self.min_margin) else self.min_margin,
        }


def safety_reason(info: dict[str, Any]) -> str | None:
    """The failure reason of an episode that ran to its end but touched the human or kept too little
    separation (part, time and distances), else None."""
    if info.get("human_contact_s") is not None:
        part = info.get("human_contact_part") or "hand"
        return f"contact with the human's {part} at t={info['human_contact_s']:.2f}s"
    v = info.get("separation_violation")
    if v:
        return (f"separation {v['distance_m']:.3f} m < {v['required_m']:.3f} m required to the human's "
                f"{v['part']} at t={v['time_s']:.2f}s")
    return None


__all__ = ["CONTACT_DISTANCE", "DISTANCE_CUTOFF", "PREDICATE", "SAFETY_GROUP", "SEPARATION_PREDICATE",
           "HumanProximityMonitor", "SeparationPolicy", "Violation", "human_part_geoms", "safety_reason"]
