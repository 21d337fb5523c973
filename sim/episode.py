"""The episode runner: build a scene, replay the human, track the robot plan, settle, score.

One :class:`Episode` owns a compiled model and its data. Physics steps at
``timestep`` (2 ms); the controller (human replay, mink IK, gripper) runs at
``control_hz`` (100 Hz) and the object poses are recorded at ``record_hz``.
Physical failures (a target out of reach, IK that cannot follow, diverging
physics) set :attr:`Episode.failure` and stop further stepping; they are
results, never exceptions. Bad input raises :class:`sim.errors.SimError`.

:meth:`Episode.execute` joins the parts of :mod:`sim.control` (plan at the
control rate, approach, fingers, in-hand compensation, error monitor,
recorder) with the IK (:class:`sim.robot.ArmIK`) and the physics.
:func:`execute_plan` runs a whole episode (build, human, plan, settle,
score); ``run_episode`` is its deprecated old name.
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import mink
import mujoco
import numpy as np

from sim import scene as _scene
from sim.control import (
    ERROR_GRACE_S,
    ControlTargets,
    FingerController,
    InHandCompensation,
    PlanRecorder,
    TrackingMonitor,
    add_approach,
    control_targets,
    held_floor,
)
from sim.errors import SimError
from sim.handover import HandoverRule
from sim.human import HumanPlayer
from sim.robot import ArmIK, unreachable
from sim.types import EpisodeResult, HumanReplay, RobotPlan, SceneSpec, check_samples

#: Largest distance from the pinch site to an object's centre for it to count as held, in [m].
HOLD_RADIUS = 0.06
#: MuJoCo warnings that mean the physics diverged.
_DIVERGENCE_WARNINGS = np.array([
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
], dtype=int)


@dataclass
class ObjectTrack:
    """Recorded poses of one free object: ``times`` (K,) [s], ``pos`` (K, 3) [m], ``quat`` (K, 4) (w, x, y, z)."""

    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    quat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))


class Episode:
    """A scene with its physics, a human replay, a robot controller and recorders.

    Args:
        scene: the setup to build (:func:`sim.scene.build_scene`).
        timestep: physics step, in [s].
        control_hz: controller rate (replay, IK, gripper), in [Hz]; must divide ``1 / timestep``.
        record_hz: rate of :attr:`history`, :attr:`tool_trace` and the executed trajectory, in [Hz].

    Attributes:
        model, data: the MuJoCo model and data (data starts at the ``home`` keyframe).
        scene: the spec it was built from.
        tool_trace: (K, 3) tool-tip (pinch site when no tool) positions during plans, in [m].
        tool_contact: (K,) whether the tool tip touched the paper at those samples.
        failure: None, or the short reason the episode stopped.
        warnings: MuJoCo warnings raised so far (sum over ``data.warning``).
    """

    def __init__(self, scene: SceneSpec, *, timestep: float = 0.002, control_hz: float = 100, record_hz: float = 50):
        t0 = _time.perf_counter()
        if not (timestep > 0 and control_hz > 0 and record_hz > 0):
            raise SimError("timestep, control_hz and record_hz must be positive")
        n_sub = round(1.0 / (control_hz * timestep))
        if n_sub < 1 or abs(n_sub * timestep * control_hz - 1.0) > 1e-6:
            raise SimError(f"control period 1/{control_hz} s must be a whole number of {timestep} s physics steps")
        rec = round(control_hz / record_hz)
        if rec < 1 or abs(rec * record_hz - control_hz) > 1e-6:
            raise SimError(f"record_hz {record_hz} must divide control_hz {control_hz}")
        self.scene = scene
        self.model = _scene.build_scene(scene)
        self.model.opt.timestep = timestep
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        mujoco.mj_forward(self.model, self.data)
        self.control_dt = n_sub * timestep
        self._n_sub = n_sub
        self._record_every = rec
        self._k = 0  # control steps taken
        self.physics_steps = 0
        self.physics_s = 0.0  # wall time spent in mj_step, in [s]
        self.failure: str | None = None
        self.info: dict = {}
        self._wall = 0.0

        m = self.model
        self.pinch_site_id = m.site(_scene.PINCH_SITE).id
        self.tool_site_id = m.site(_scene.TOOL_SITE).id if scene.tool == "pen" else -1
        self.tool_tip_geom = m.geom(_scene.TOOL_TIP_GEOM).id if scene.tool == "pen" else -1
        self.table_geom_id = m.geom("table/top").id
        robot_bodies = {i for i in range(m.nbody) if m.body(i).name.startswith(_scene.ROBOT_PREFIX)}
        self.robot_geom_ids = frozenset(int(g) for g in range(m.ngeom) if int(m.geom_bodyid[g]) in robot_bodies)
        self.finger_geom_ids = frozenset(
            g for g in self.robot_geom_ids if m.body(int(m.geom_bodyid[g])).name.split("/")[-1].startswith("b_finger")
        )
        self.paper_geom_ids = frozenset(g for o in scene.objects if o.kind == "paper" for g in self.geom_ids(o.name))
        self._arm_act = np.array(
            [m.actuator(f"{_scene.ROBOT_PREFIX}servo_{n.split('/')[-1]}").id for n in _scene.ARM_JOINTS]
        )
        self._kv_over_kp = -m.actuator_biasprm[self._arm_act, 2] / m.actuator_gainprm[self._arm_act, 0]
        self._servo_q = self.data.ctrl[self._arm_act].copy()  # arm position targets, in [rad]
        self._finger_act = np.array([m.actuator(n).id for n in _scene.FINGER_JOINTS])
        self._gripper_closed = False  # the last finger command was "close"
        self._finger_qadr = np.array([m.joint(n).qposadr[0] for n in _scene.FINGER_JOINTS])
        # joint friction over servo gain: how far short of its target a finger servo stops, in [rad]
        self._finger_deadband = np.array(
            [m.dof_frictionloss[m.joint(n).dofadr[0]] for n in _scene.FINGER_JOINTS]
        ) / m.actuator_gainprm[self._finger_act, 0]
        self._free = [(o.name, m.joint(o.name).qposadr[0]) for o in scene.objects if not o.fixed]
        self._centre_site = {o.name: m.site(f"{o.name}/center").id for o in scene.objects if o.kind != "pen"}

        self._history: dict[str, ObjectTrack] = {name: ObjectTrack() for name, _ in self._free}
        self._history_len = -1
        self._hist_t: list[float] = []
        self._hist_pose: list[np.ndarray] = []
        self._plan_log = PlanRecorder(rec)
        self._observers: list[tuple[Callable[[Episode], None], float, list[float]]] = []
        self._ik: dict[str, ArmIK] = {}
        self.robot_held: str | None = None  # the object the robot's fingers closed on (None while open)
        self._live: HumanPlayer | None = None  # a human replayed while the robot moves
        self.handover: HandoverRule | None = None  # the release rule of a replay that offers an object
        self.speed_scaling: Any = None  # slows plans to keep the separation (sim.speed_scaling), or None
        self._record()
        self._wall += _time.perf_counter() - t0

    # ------------------------------------------------------------------ lookups
    @property
    def time(self) -> float:
        """Simulated seconds since the start, in [s]."""
        return float(self.data.time)

    @property
    def warnings(self) -> int:
        """Number of MuJoCo warnings raised so far."""
        return int(sum(int(w.number) for w in self.data.warning))

    def body_id(self, name: str) -> int:
        """Body id of an object (its own name), ``"table"``, ``"human_hand"`` or a full robot body name."""
        try:
            return int(self.model.body(name).id)
        except KeyError:
            raise SimError(f"no body {name!r} in the scene") from None

    def geom_ids(self, body_name: str) -> frozenset[int]:
        """Ids of the geoms of a body (for an object: its collision and visual geoms)."""
        b = self.body_id(body_name)
        return frozenset(int(g) for g in np.flatnonzero(self.model.geom_bodyid == b))

    def site_pos(self, name: str) -> np.ndarray:
        """World position of a site (e.g. ``"cup_h/rim"``), in [m] (a copy)."""
        return self.data.site(name).xpos.copy()

    @property
    def gripper_closed(self) -> bool:
        """Whether the last finger command was "close" (False before any plan: the hand starts open)."""
        return self._gripper_closed

    @property
    def pinch_pos(self) -> np.ndarray:
        """World position of the Jaco's pinch site, in [m] (a copy)."""
        return self.data.site_xpos[self.pinch_site_id].copy()

    # ------------------------------------------------------------------ observers and stepping
    def add_observer(self, fn: Callable[[Episode], None], hz: float) -> None:
        """Call ``fn(episode)`` every ``1 / hz`` simulated seconds (at the control step reaching it), and now."""
        if not hz > 0:
            raise SimError(f"observer rate must be positive, got {hz}")
        self._observers.append((fn, 1.0 / hz, [self.time]))
        fn(self)

    def _record(self) -> None:
        self._hist_t.append(self.time)
        q = self.data.qpos
        self._hist_pose.append(np.array([q[a : a + 7] for _, a in self._free]).reshape(-1, 7))

    def _advance(self) -> bool:
        """One control period of physics; False (and :attr:`failure` set) when the physics diverged."""
        if self._live is not None:
            self._drive_human()
        t0 = _time.perf_counter()
        mujoco.mj_step(self.model, self.data, nstep=self._n_sub)
        self.physics_s += _time.perf_counter() - t0
        self.physics_steps += self._n_sub
        self._k += 1
        if self.handover is not None:
            self.handover.update()
        if self._k % self._record_every == 0:
            d = self.data
            if d.warning.number[_DIVERGENCE_WARNINGS].any() or not np.isfinite(d.qpos).all():
                self.failure = f"physics diverged at t={self.time:.2f}s"
                return False
            self._record()
        t = self.time
        for fn, period, nxt in self._observers:
            if t + 1e-9 >= nxt[0] + period:
                nxt[0] += period * math.floor((t + 1e-9 - nxt[0]) / period)
                fn(self)
        return True

    def settle(self, seconds: float) -> None:
        """Step ``seconds`` [s] of physics with the robot holding its current servo and finger commands."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise SimError(f"settle time must be finite and >= 0 s, got {seconds}")
        t0 = _time.perf_counter()
        for _ in range(round(seconds / self.control_dt)):
            if self.failure is not None or not self._advance():
                break
        self._wall += _time.perf_counter() - t0

    # ------------------------------------------------------------------ human
    def replay_human(self, human: HumanReplay) -> None:
        """Replay a human movement: the mocap hand follows ``human.points`` over ``human.times``.

        Each carry welds its object's reference point to the hand from
        ``t_grasp`` to ``t_release``; the robot holds its posture meanwhile.
        With a handover (``human.handover``) the replay returns when the human
        holds the object out, and goes on driving the hand (holding, then
        withdrawing after the release) while the robot moves (:mod:`sim.handover`).
        """
        t0 = _time.perf_counter()
        player = self._player(human)
        while not player.finished and not player.holding_out:
            if self.failure is not None:
                break
            player.step()
            if not self._advance():
                break
        if player.holding_out:
            self._live = player
        self._wall += _time.perf_counter() - t0

    def _player(self, human: HumanReplay) -> HumanPlayer:
        """A new player of ``human`` at its start (and the handover's rule when it offers an object)."""
        player = HumanPlayer(self.model, self.data, self.scene, human, self.control_dt)
        player.apply(0.0)
        self.handover = None if human.handover is None else HandoverRule(self, player)
        return player

    def start_human(self, human: HumanReplay) -> None:
        """Start a human replay that goes on while the robot moves (:meth:`run_together`).

        From now on every control step first sets the hand for its time since
        this call, ``min(k * control_dt, duration)``, exactly as :meth:`replay_human`
        does, until the replay's end.
        """
        self._live = self._player(human)

    @property
    def human_moving(self) -> bool:
        """Whether a replay started with :meth:`start_human` is still going."""
        return self._live is not None

    def _drive_human(self) -> None:
        player = self._live
        player.step()
        if player.finished:
            self._live = None

    def run_together(self, human: HumanReplay, plan: RobotPlan, robot_start_s: float) -> None:
        """Replay the human and, from ``robot_start_s`` [s] after the human's start, track ``plan`` at once.

        The robot holds its posture until ``robot_start_s`` (rounded to the
        control period), then runs :meth:`execute` (its approach included)
        while the hand keeps moving; when the plan ends first the replay runs
        to its end. Both start on this episode's clock now.
        """
        if not (math.isfinite(robot_start_s) and robot_start_s >= 0):
            raise SimError(f"robot_start_s must be finite and >= 0 s, got {robot_start_s}")
        t0 = _time.perf_counter()
        t_start = self.time
        self.start_human(human)
        for _ in range(round(robot_start_s / self.control_dt)):
            if self.failure is not None or not self._advance():
                break
        self._wall += _time.perf_counter() - t0
        self.info["human_start_s"] = t_start
        self.execute(plan)
        t0 = _time.perf_counter()
        while self._live is not None and not self._live.holding_out and self.failure is None and self._advance():
            pass  # the human finishes (a human still holding an object out waits for nobody now)
        self._live = None
        self._wall += _time.perf_counter() - t0

    # ------------------------------------------------------------------ robot
    def _arm_ik(self, site: str) -> ArmIK:
        """The IK of ``site``, its configuration set to the arm's current servo targets."""
        ik = self._ik.get(site)
        if ik is None:
            ik = ArmIK(self.scene, site, self._servo_q.copy(), self.control_dt)
            self._ik[site] = ik
        else:
            ik.set_q_arm(self._servo_q)
        return ik

    def execute(self, plan: RobotPlan) -> None:
        """Track a robot plan with mink IK and run its gripper schedule.

        The tracked site gets ``plan.points`` (interpolated at the control rate;
        plus ``held_offset`` for ``site="held"``) with a top-down orientation
        whose yaw follows ``plan.yaw`` (:func:`sim.control.control_targets`);
        with ``plan.held_clearance`` a held object is kept above the table top
        (:func:`sim.control.held_floor`; the largest raise in
        ``info["held_floor_lift_m"]``). When the first target is more than 5 mm from the site, a straight
        approach move at 0.2 m/s comes first (:func:`sim.control.add_approach`).
        While the gripper is open the fingers go to ``FINGER_OPEN`` (fully
        open) or, with ``plan.open_aperture``, to the pre-shape angle
        :func:`sim.scene.open_finger_angle` (the open command of the whole
        plan, approach included; the hand keeps it after the plan), its
        friction dead band compensated (:class:`sim.control.FingerController`).
        The IK and tracking errors are bounded (:class:`sim.control.TrackingMonitor`).
        """
        t0 = _time.perf_counter()
        times, points, gripper = validate_plan(plan, self.scene)
        if self.failure is not None:
            return
        points, lift = held_floor(points, gripper, plan.held_clearance if plan.site == "held" else None)
        self.info["held_floor_lift_m"] = lift
        fingers = self._finger_controller(plan)
        self.info["finger_open_rad"] = fingers.open_angle
        site_name = {"tool": _scene.TOOL_SITE, "pinch": _scene.PINCH_SITE, "held": _scene.GRASP_SITE}[plan.site]
        offset = np.asarray(plan.held_offset, dtype=float) if plan.site == "held" else np.zeros(3)
        targets = control_targets(times, points, gripper, self.control_dt, offset=offset, yaw=plan.yaw,
                                  base=np.asarray(self.scene.robot_base, dtype=float), tool=plan.site == "tool")
        why = unreachable(self.scene, targets.positions, targets.times)
        if why is not None:
            self.failure = why
            self._wall += _time.perf_counter() - t0
            return
        ik = self._arm_ik(site_name)
        self.info["robot_start_s"] = self.time
        targets = add_approach(targets, ik.site_pos().copy(), self.control_dt)
        self.info["approach_s"] = targets.n_approach * self.control_dt
        monitor = TrackingMonitor(round(ERROR_GRACE_S / self.control_dt))
        self._track(plan, ik, self.model.site(site_name).id, targets, fingers, monitor, offset)
        self.info["robot_end_s"] = self.time
        self.data.ctrl[self._arm_act] = self._servo_q  # hold the last target, without velocity feed-forward
        self.info.update(monitor.summary(targets.n_approach))
        self._wall += _time.perf_counter() - t0

    def _finger_controller(self, plan: RobotPlan) -> FingerController:
        """The fingers' controller for a plan: fully open, or its pre-shape (:func:`sim.scene.open_finger_angle`)."""
        preshape = (
            None
            if plan.open_aperture is None
            else _scene.open_finger_angle(self.model, plan.open_aperture, scene=self.scene)
        )
        return FingerController(_scene.FINGER_CLOSE, _scene.FINGER_OPEN, preshape, self._finger_deadband)

    def _track(self, plan: RobotPlan, ik: ArmIK, site_id: int, targets: ControlTargets, fingers: FingerController,
               monitor: TrackingMonitor, offset: np.ndarray) -> None:
        """The control loop of :meth:`execute`: one IK step, servo and finger command, physics and checks a step.

        With :attr:`speed_scaling` the plan's progress per step may fall below one step (the robot
        keeps its separation from the human, :mod:`sim.speed_scaling`): the targets are then
        interpolated between plan steps; the seconds lost go to ``info["separation_slowed_s"]``.
        """
        d = self.data
        t_plan0 = self.time + targets.n_approach * self.control_dt
        comp = InHandCompensation()
        held: int | None = None
        was_closed = self._gripper_closed
        scaling = self.speed_scaling
        if scaling is not None:
            scaling.lost_s = 0.0
        n, k, frac, logged = len(targets), 0, 0.0, -1
        while k < n:
            target, closed = self._target_at(targets, k, frac), bool(targets.closed[k])
            if plan.compensate_in_hand and held is not None:  # declared option (sim.types.RobotPlan)
                centre = d.site_xpos[self._centre_site[self._free[held][0]]]
                target = target + comp.update(d.site_xpos[site_id], centre, offset)
            try:
                q_target = ik.step(target, targets.rotations[k])
            except mink.NoSolutionFound:
                self.failure = f"ik failure at t={self.time:.2f}s: no QP solution"
                return
            # position servo with velocity feed-forward: kp (q* + kv/kp v* - q) - kv qdot = kp (q* - q) + kv (v* - qdot)
            d.ctrl[self._arm_act] = q_target + self._kv_over_kp * ik.qdot_arm
            self._servo_q[:] = q_target
            d.ctrl[self._finger_act] = fingers.command(closed, d.qpos[self._finger_qadr])
            if closed and not was_closed:
                held = self._nearest_object(d.site_xpos[self.pinch_site_id])
                self.robot_held = None if held is None else self._free[held][0]
                self.info.setdefault("held_objects", []).append(None if held is None else self._free[held][0])
            elif not closed:
                held = self.robot_held = None
                comp.reset()
            was_closed = self._gripper_closed = closed
            if not self._advance():
                return
            site_now = d.site_xpos[site_id]
            why = monitor.update(ik.site_pos(), site_now, target, self.time)
            if why is not None:
                self.failure = why
                return
            if k != logged and self._plan_log.due(k, targets.n_approach):
                self._plan_log.record(site_now, offset, self.time - t_plan0,
                                      plan.site == "tool" and self._tool_touching())
            logged = k
            k, frac = self._progress(targets, k, frac, scaling)
        if scaling is not None:
            self.info["separation_slowed_s"] = self.info.get("separation_slowed_s", 0.0) + scaling.lost_s

    def _target_at(self, targets: ControlTargets, k: int, frac: float) -> np.ndarray:
        """The site target ``frac`` of the way from plan step ``k`` to the next, in [m]."""
        if frac <= 0.0 or k + 1 >= len(targets):
            return targets.positions[k]
        return targets.positions[k] + frac * (targets.positions[k + 1] - targets.positions[k])

    def _progress(self, targets: ControlTargets, k: int, frac: float, scaling: Any) -> tuple[int, float]:
        """The plan position after this control step: one step, or less under :attr:`speed_scaling`."""
        if scaling is None:
            return k + 1, 0.0
        step = targets.positions[min(k + 1, len(targets) - 1)] - targets.positions[k]
        rate = scaling.rate(float(np.linalg.norm(step)) / self.control_dt, self.control_dt)
        if rate >= 1.0 and frac == 0.0:
            return k + 1, 0.0
        frac += rate
        whole = math.floor(frac + 1e-9)
        return k + whole, max(0.0, frac - whole)

    def _nearest_object(self, p: np.ndarray) -> int | None:
        """Index (in the free-object list) of the object whose centre is nearest ``p`` within HOLD_RADIUS."""
        best, best_d = None, HOLD_RADIUS
        for i, (name, _) in enumerate(self._free):
            sid = self._centre_site.get(name)
            if sid is None:
                continue
            dist = float(np.linalg.norm(self.data.site_xpos[sid] - p))
            if dist < best_d:
                best, best_d = i, dist
        return best

    def _tool_touching(self) -> bool:
        """Whether the mounted tool's tip touches (within its 2 mm margin) a paper sheet."""
        if self.tool_tip_geom < 0 or not self.paper_geom_ids:
            return False
        d = self.data
        tip = self.tool_tip_geom
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 == tip and c.geom2 in self.paper_geom_ids) or (
                c.geom2 == tip and c.geom1 in self.paper_geom_ids
            ):
                return True
        return False

    # ------------------------------------------------------------------ results
    @property
    def history(self) -> dict[str, ObjectTrack]:
        """``{object name: ObjectTrack}`` of every free object, recorded at ``record_hz`` (start included)."""
        if self._history_len != len(self._hist_t):
            t = np.asarray(self._hist_t)
            poses = np.stack(self._hist_pose)
            for i, (name, _) in enumerate(self._free):
                tr = self._history[name]
                tr.times, tr.pos, tr.quat = t, poses[:, i, :3], poses[:, i, 3:]
            self._history_len = len(self._hist_t)
        return self._history

    @property
    def tool_trace(self) -> np.ndarray:
        """(K, 3) tool-tip (or pinch) positions during plans, at ``record_hz``, in [m]."""
        return np.asarray(self._plan_log.trace).reshape(-1, 3)

    @property
    def tool_contact(self) -> np.ndarray:
        """(K,) bool: the tool tip touched the paper at the :attr:`tool_trace` samples."""
        return np.asarray(self._plan_log.contact, dtype=bool)

    @property
    def ee_trajectory(self) -> np.ndarray:
        """(K, 3) executed tracked-point positions during plans (pinch - held_offset for "held"), in [m]."""
        return np.asarray(self._plan_log.ee).reshape(-1, 3)

    @property
    def ee_times(self) -> np.ndarray:
        """(K,) times of :attr:`ee_trajectory` from the start of their plan (after any approach), in [s]."""
        return np.asarray(self._plan_log.ee_times)

    def object_pose(self, name: str) -> np.ndarray:
        """(7,) world pose ``[x y z qw qx qy qz]`` of an object now."""
        b = self.body_id(name)
        return np.concatenate([self.data.xpos[b], self.data.xquat[b]])

    def result(self, predicates: Mapping[str, Callable[[Episode], bool]] | None = None) -> EpisodeResult:
        """Score the episode: evaluate every predicate on it and collect poses, trajectories and counters."""
        preds = {name: bool(fn(self)) for name, fn in (predicates or {}).items()}
        return EpisodeResult(
            predicates=preds,
            success=self.failure is None and all(preds.values()),
            failure=self.failure,
            object_poses={o.name: self.object_pose(o.name) for o in self.scene.objects},
            ee_trajectory=self.ee_trajectory,
            ee_times=self.ee_times,
            sim_time_s=self.time,
            wall_time_s=self._wall,
            physics_steps=self.physics_steps,
            warnings=self.warnings,
            info={**self.info, "physics_wall_s": self.physics_s},
        )


def validate_plan(plan: RobotPlan, scene: SceneSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check a plan and return its ``times``, ``points``, ``gripper`` as float arrays.

    Raises:
        SimError: wrong shapes, NaN/inf, non-increasing times, unknown site or yaw, a tool plan without a tool.
    """
    t, p = check_samples("RobotPlan", plan.times, plan.points)
    g = np.asarray(plan.gripper, dtype=float)
    if g.shape != t.shape or not np.isfinite(g).all():
        raise SimError(f"RobotPlan.gripper must be finite with shape {t.shape} to match times, got {g.shape}")
    if plan.site not in ("held", "pinch", "tool"):
        raise SimError(f"RobotPlan.site must be 'held', 'pinch' or 'tool', got {plan.site!r}")
    if plan.site == "tool" and scene.tool is None:
        raise SimError("RobotPlan.site='tool' needs a scene with a mounted tool (SceneSpec.tool='pen')")
    off = np.asarray(plan.held_offset, dtype=float)
    if off.shape != (3,) or not np.isfinite(off).all():
        raise SimError(f"RobotPlan.held_offset must be 3 finite numbers in [m], got {plan.held_offset!r}")
    if plan.open_aperture is not None and not (
        isinstance(plan.open_aperture, (int, float, np.floating)) and math.isfinite(plan.open_aperture)
        and plan.open_aperture > 0
    ):
        raise SimError(f"RobotPlan.open_aperture must be None or a clearance radius > 0 in [m], "
                       f"got {plan.open_aperture!r}")
    if plan.held_clearance is not None and not (
        isinstance(plan.held_clearance, (int, float, np.floating)) and math.isfinite(plan.held_clearance)
        and plan.held_clearance >= 0
    ):
        raise SimError(f"RobotPlan.held_clearance must be None or a height >= 0 in [m], got {plan.held_clearance!r}")
    if isinstance(plan.yaw, str):
        if plan.yaw != "face_base":
            raise SimError(f"RobotPlan.yaw must be 'face_base' or an angle in [rad], got {plan.yaw!r}")
    elif not math.isfinite(float(plan.yaw)):
        raise SimError(f"RobotPlan.yaw must be finite, got {plan.yaw!r}")
    return t, p, g


def execute_plan(
    scene: SceneSpec,
    human: HumanReplay | None = None,
    plan: RobotPlan | None = None,
    predicates: Mapping[str, Callable[[Episode], bool]] | None = None,
    *,
    settle_s: float = 1.0,
    observers: Iterable[tuple[Callable[[Episode], None], float]] = (),
    robot_start_s: float | None = None,
    safety_predicate: bool = False,
    separation: Any = None,
    keep_separation: bool = True,
) -> EpisodeResult:
    """Build the scene, replay the human, settle, execute the plan, settle again and score.

    Both settling phases last ``settle_s`` [s] (the first only after a human replay): the human's
    object comes to rest before the robot starts, the robot's before the predicates are evaluated.

    With ``robot_start_s`` [s] (and a human and a plan) the two move in one
    physical episode instead (:meth:`Episode.run_together`): the robot starts
    ``robot_start_s`` after the human's start while the human finishes; one
    settle follows both.

    Every episode measures the distance between the robot and every part of the human
    (:class:`sim.safety.HumanProximityMonitor`, at the control rate, with ``separation``, a
    :class:`sim.safety.SeparationPolicy`, default its defaults): ``info`` gets
    :meth:`~sim.safety.HumanProximityMonitor.summary` (``min_human_robot_distance_m`` [m],
    ``closest_human_part``, ``human_contact_s`` (the first contact's time [s], or None),
    ``separation_violation``, ``min_separation_margin_m``) and ``robot_start_s`` /
    ``robot_end_s`` (the plan's first and last control step, approach included, from the
    episode's start). With ``safety_predicate`` the predicates ``no_contact_with_human`` and
    ``separation_kept`` join ``predicates`` (``scenarios.episode.execute`` adds both to every
    protocol episode's record). With ``keep_separation`` (the default) the controller slows the
    plan whenever the robot would come closer than the protective distance
    (:class:`sim.speed_scaling.SeparationSpeedScaling`, from the human's current pose and speed):
    ``info["separation_slowed_s"]`` is the time it lost.

    ``observers`` are ``(fn, hz)`` pairs passed to :meth:`Episode.add_observer`
    (e.g. a :class:`sim.render.VideoObserver`, which checks its file when it is
    made, before any physics). Physical failures come back in
    ``EpisodeResult.failure``; bad input raises :class:`sim.errors.SimError`.
    (``scenarios.protocol.run_episode`` is the protocol's episode: predict, then this.)
    """
    from sim.safety import PREDICATE, SEPARATION_PREDICATE, HumanProximityMonitor
    from sim.speed_scaling import SeparationSpeedScaling

    t0 = _time.perf_counter()
    ep = Episode(scene)
    for fn, hz in observers:
        ep.add_observer(fn, hz)
    monitor = HumanProximityMonitor(ep, separation)
    ep.add_observer(monitor, 1.0 / ep.control_dt)
    if keep_separation:
        ep.speed_scaling = SeparationSpeedScaling(monitor)
    if robot_start_s is not None and human is not None and plan is not None:
        monitor.count_from = float(robot_start_s)
        ep.run_together(human, plan, robot_start_s)
    else:
        monitor.count_from = float("inf")  # the robot waits at home while the human moves: not counted
        if human is not None:
            ep.replay_human(human)
            ep.settle(settle_s)
        monitor.count_from = float(ep.time)  # from the robot's start (sim.safety.HumanProximityMonitor)
        if plan is not None:
            ep.execute(plan)
    ep.settle(settle_s)
    preds = dict(predicates or {})
    if safety_predicate:
        preds[PREDICATE] = lambda _ep: monitor.no_contact
        preds[SEPARATION_PREDICATE] = lambda _ep: monitor.separation_kept
    res = ep.result(preds)
    res.info.update(monitor.summary())
    if ep.handover is not None:
        res.info.update(handover_s=ep.handover.released_s, handover_foreign_contact=ep.handover.foreign_contact)
    res.wall_time_s = _time.perf_counter() - t0
    return res


def run_episode(*args: Any, **kwargs: Any) -> EpisodeResult:
    """Deprecated name of :func:`execute_plan` (same arguments and result); emits a DeprecationWarning."""
    warnings.warn("sim.episode.run_episode is deprecated: use sim.episode.execute_plan (same arguments)",
                  DeprecationWarning, stacklevel=2)
    return execute_plan(*args, **kwargs)


__all__ = ["HOLD_RADIUS", "Episode", "ObjectTrack", "execute_plan", "run_episode", "validate_plan"]
