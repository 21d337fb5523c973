"""Kinematic replay of the human: a mocap hand and a weld to the carried object.

The human is replayed, not simulated: the mocap body ``human_hand`` follows the
recorded point over its real duration; between a carry's grasp and release
times an equality weld (one per free object, inactive in the model) holds the
object's reference point (its centre, the spout for a bottle) at the hand
point, keeping the object's orientation at grasp (tilted by ``HumanReplay.tilt``
for pouring). After release the object settles under physics. The rest of the human (hand volume,
forearm, upper arm, torso) follows the hand point (:class:`sim.human_body.BodyDriver`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.errors import SimError
from sim.human_body import BodyDriver
from sim.scene import HUMAN_HAND, weld_name
from sim.types import HumanReplay, SceneSpec, check_samples


def reference_site(kind: str) -> str:
    """The site whose point follows the human hand when an object of ``kind`` is carried."""
    return "spout" if kind == "bottle" else "center"


def validate_replay(human: HumanReplay, scene: SceneSpec) -> None:
    """Raise :class:`SimError` when a replay is malformed (shapes, NaN, order, unknown objects)."""
    t, _ = check_samples("HumanReplay", human.times, human.points)
    if human.tilt is not None:
        tilt = np.asarray(human.tilt, dtype=float)
        if tilt.shape != t.shape or not np.all(np.isfinite(tilt)):
            raise SimError(f"HumanReplay.tilt must be finite with shape {t.shape}, got {tilt.shape}")
        if human.pour_target is None:
            raise SimError("HumanReplay.tilt needs a pour_target (the point the bottle pours towards)")
    if human.elbow is not None:
        elbow = np.asarray(human.elbow, dtype=float)
        rows = np.isfinite(elbow).all(axis=1) | np.isnan(elbow).all(axis=1) if elbow.ndim == 2 else None
        if elbow.shape != (t.size, 3) or not rows.all():
            raise SimError(f"HumanReplay.elbow must have shape ({t.size}, 3) in [m], each row finite or all NaN "
                           f"(not seen), got shape {elbow.shape}")
    if not (math.isfinite(float(human.grip_drop)) and float(human.grip_drop) >= 0):
        raise SimError(f"HumanReplay.grip_drop must be a length >= 0 in [m], got {human.grip_drop!r}")
    h = human.handover
    if h is not None:
        carry = next((c for c in human.carries if c.obj == h.obj), None)
        if carry is None:
            raise SimError(f"Handover.obj {h.obj!r} must be an object the replay carries (a Carry of it)")
        if not carry.t_grasp <= h.t_hold <= float(t[-1]):
            raise SimError(f"Handover.t_hold {h.t_hold} s must lie between the carry's grasp ({carry.t_grasp} s) "
                           f"and the replay's end ({float(t[-1])} s)")
    free = {o.name for o in scene.objects if not o.fixed}
    for c in human.carries:
        if c.obj not in free:
            raise SimError(f"Carry.obj {c.obj!r} is not a free object of the scene; free objects: {sorted(free)}")
        if not (math.isfinite(c.t_grasp) and math.isfinite(c.t_release) and c.t_grasp < c.t_release):
            raise SimError(f"Carry of {c.obj!r}: need finite t_grasp < t_release, got {c.t_grasp}, {c.t_release}")


class HumanPlayer:
    """Drives the mocap hand, the body and the carry welds of one replay, one control step at a time.

    The replay's clock advances one control period per :meth:`step`. With a
    :class:`~sim.types.Handover` it pauses at ``t_hold`` (the hand still, holding the object
    out) until :meth:`release` (the release rule, :mod:`sim.handover`), then goes on.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scene: SceneSpec, human: HumanReplay,
                 control_dt: float = 0.01) -> None:
        validate_replay(human, scene)
        self.model, self.data = model, data
        self.times = np.asarray(human.times, dtype=float)
        self.points = np.asarray(human.points, dtype=float)
        self.tilt = None if human.tilt is None else np.asarray(human.tilt, dtype=float)
        self.pour_target = None if human.pour_target is None else np.asarray(human.pour_target, dtype=float)
        self.mocap = model.body_mocapid[model.body(HUMAN_HAND).id]
        kinds = {o.name: o.kind for o in scene.objects}
        self.handover = human.handover
        self._events: list[tuple[float, int, int, int]] = []  # (time, 1 grasp / 0 release, eq id, site id)
        for c in human.carries:
            eq = model.equality(weld_name(c.obj)).id
            site = model.site(f"{c.obj}/{reference_site(kinds[c.obj])}").id
            self._events.append((c.t_grasp, 1, eq, site))
            if self.handover is None or c.obj != self.handover.obj:  # a handed-over object: the rule lets go
                self._events.append((c.t_release, 0, eq, site))
        self._events.sort(key=lambda e: (e[0], e[1]))
        self._next = 0
        self.duration = float(self.times[-1])
        self.body = BodyDriver(model, scene, self.times, self.points, human.elbow, human.grip_drop)
        self.dt = float(control_dt)
        self._n = math.ceil(self.duration / self.dt - 1e-9)  # control steps of the replay without pauses
        self._k = 0  # control steps taken
        self._paused = 0  # of which the replay stood still, holding the object out
        self.released_at: float | None = None  # replay time of the handover's release [s]
        #: the weld of the offered object (None: no handover)
        self.handover_eq = None if self.handover is None else int(model.equality(weld_name(self.handover.obj)).id)

    @property
    def holding_out(self) -> bool:
        """Whether the replay stands at its handover hold, the object not yet released."""
        h = self.handover
        return h is not None and self.released_at is None and (self._k - self._paused) * self.dt >= h.t_hold - 1e-9

    @property
    def finished(self) -> bool:
        """Whether the replay has played to its end (a pending handover never finishes)."""
        return self._k - self._paused >= self._n and not (self.handover is not None and self.released_at is None)

    def step(self) -> None:
        """Advance the replay one control period (standing still at a pending handover) and apply it."""
        self._k += 1
        h = self.handover
        if h is not None and self.released_at is None and (self._k - self._paused) * self.dt > h.t_hold + 1e-9:
            self._paused = self._k - math.ceil(h.t_hold / self.dt - 1e-9)
        t = (self._k - self._paused) * self.dt
        if h is not None and self.released_at is None:
            t = min(t, h.t_hold)
        self.apply(min(t, self.duration))

    def release(self) -> None:
        """The human lets go of the handed-over object now; the replay goes on from its hold."""
        if self.handover is None or self.released_at is not None:
            return
        self.released_at = min((self._k - self._paused) * self.dt, self.handover.t_hold)
        self.data.eq_active[self.handover_eq] = 0

    def hand_pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Mocap position [m] and quaternion at replay time ``t`` [s] (linear interpolation)."""
        pos = np.array([np.interp(t, self.times, self.points[:, k]) for k in range(3)])
        quat = np.array([1.0, 0.0, 0.0, 0.0])
        if self.tilt is not None and self.pour_target is not None:
            angle = float(np.interp(t, self.times, self.tilt))
            d = self.pour_target[:2] - pos[:2]
            n = float(np.hypot(d[0], d[1]))
            if n > 1e-9:
                axis = np.array([-d[1] / n, d[0] / n, 0.0])  # horizontal, perpendicular to the pour direction
                mujoco.mju_axisAngle2Quat(quat, axis, angle)
        return pos, quat

    def apply(self, t: float) -> None:
        """Set the hand pose for time ``t`` and fire the grasp/release events due by then."""
        pos, quat = self.hand_pose(t)
        d = self.data
        d.mocap_pos[self.mocap] = pos
        d.mocap_quat[self.mocap] = quat
        self.body.apply(d, t)
        while self._next < len(self._events) and self._events[self._next][0] <= t + 1e-12:
            _, grasp, eq, site = self._events[self._next]
            self._next += 1
            if grasp:
                self._attach(eq, site, pos, quat)
            else:
                d.eq_active[eq] = 0

    def _attach(self, eq: int, site: int, hand_pos: np.ndarray, hand_quat: np.ndarray) -> None:
        """Activate a weld that puts the object's reference site at the hand point, orientation as now."""
        m, d = self.model, self.data
        body = m.site_bodyid[site]
        # object body pose relative to the hand frame: rotation = hand^-1 * body, and the
        # translation puts the reference site (offset s in the body frame) at the hand origin.
        hq_inv = np.empty(4)
        mujoco.mju_negQuat(hq_inv, hand_quat)
        rel_q = np.empty(4)
        mujoco.mju_mulQuat(rel_q, hq_inv, d.xquat[body])
        s_world = np.empty(3)
        mujoco.mju_rotVecQuat(s_world, m.site_pos[site], d.xquat[body])
        rel_p = np.empty(3)
        mujoco.mju_rotVecQuat(rel_p, -s_world, hq_inv)
        # weld data: anchor (3), relpose pos (3), relpose quat (4), torquescale
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel_p
        m.eq_data[eq, 6:10] = rel_q
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1


__all__ = ["HumanPlayer", "reference_site", "validate_replay"]
