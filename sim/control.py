"""The parts of a plan's execution, each testable alone (no MuJoCo calls; ``Episode.execute`` joins them).

- :func:`held_floor`: the plan's points, lifted where a held object would go into the table;
- :func:`control_targets`: a validated plan resampled at the control rate,
  with its tracked-site positions and top-down rotations (the yaw policy);
- :func:`add_approach`: a straight approach move from the site to the first target;
- :class:`FingerController`: the finger servo targets (closed, fully open, or
  a pre-shape with the joints' friction dead band compensated);
- :class:`InHandCompensation`: the declared in-hand compensation (a low-pass
  estimate of the held object's offset in the hand);
- :class:`TrackingMonitor`: IK and tracking error bounds with a grace time,
  giving the failure reason and the error figures;
- :class:`PlanRecorder`: the executed trajectory and tool trace at the record rate.

Units: [m], [s], [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim.constants import TABLE_TOP_Z
from sim.robot import face_base_yaw, top_down_rotation

#: IK error (IK model's site vs. target) above which the IK counts as not following, in [m].
IK_ERROR_BOUND = 0.05
#: Physical tracking error (simulated site vs. target) that ends an episode, in [m].
TRACKING_ERROR_BOUND = 0.06
#: How long either error may stay above its bound before the episode fails, in [s].
ERROR_GRACE_S = 1.0
#: Speed of the approach from the current pinch pose to a plan's first point, in [m/s].
APPROACH_SPEED = 0.2
#: Distance from the plan's first point below which no approach move is inserted, in [m].
APPROACH_TOLERANCE = 0.005
#: Fewest control steps of an approach move.
APPROACH_MIN_STEPS = 30
#: Low-pass factor per control step of the in-hand offset estimate (:class:`InHandCompensation`).
COMPENSATION_ALPHA = 0.05
#: Finger-angle error over which the pre-shape's friction compensation fades in, in [rad].
PRESHAPE_BLEND = 0.01

#: Column scales turning the pinch frame into the mounted pen's frame (half a turn about x).
FLIP_YZ = np.array([1.0, -1.0, -1.0])


def held_floor(points: np.ndarray, gripper: np.ndarray, clearance: float | None,
               table_z: float = TABLE_TOP_Z) -> tuple[np.ndarray, float]:
    """The plan's (T, 3) points with z at least ``table_z + clearance`` where the gripper is closed.

    A controller's guard, the same for every plan of a task (``RobotPlan.held_clearance``): while
    the fingers hold an object, the object's lowest point, ``clearance`` [m] below the tracked
    point, is kept at or above the table top ``table_z`` [m] by raising the target; the fingers
    cannot push the held object into the table. It reads no target position: the floor is the
    table's height and the held object's declared size. Where a prediction dips the carry into the
    table (the product of Gaussians after the grasp, ``studies/test3_drawn_3132/carry_dip.py``) the
    hand holds its height instead; elsewhere the points are returned unchanged.

    Args:
        points: (T, 3) tracked-point targets, in [m].
        gripper: (T,) gripper command; >= 0.5 is closed.
        clearance: the held object's lowest point below the tracked point, in [m], or None (no guard).
        table_z: the table top's height, in [m].
    Returns:
        the points (a copy where any was raised) and the largest raise, in [m] (0.0: unchanged).
    """
    if clearance is None:
        return points, 0.0
    floor = table_z + float(clearance)
    low = (np.asarray(gripper) >= 0.5) & (points[:, 2] < floor)
    if not low.any():
        return points, 0.0
    lift = float((floor - points[low, 2]).max())
    out = points.copy()
    out[low, 2] = floor
    return out, lift


@dataclass(frozen=True)
class ControlTargets:
    """Targets of the tracked site at each control step of a plan.

    Attributes:
        times: (K,) plan times of the plan's own steps, in [s] (the approach has none).
        positions: (N, 3) site targets, in [m]; N = n_approach + K.
        rotations: (N, 3, 3) site rotation targets.
        closed: (N,) whether the gripper is commanded closed.
        n_approach: number of approach steps at the start.
    """

    times: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    closed: np.ndarray
    n_approach: int = 0

    def __len__(self) -> int:
        return len(self.positions)


def plan_rotations(yaw: str | float, base: np.ndarray, positions: np.ndarray, *, tool: bool) -> np.ndarray:
    """(N, 3, 3) top-down rotations of the tracked site for a yaw policy.

    Args:
        yaw: ``"face_base"`` (:func:`sim.robot.face_base_yaw`) or a fixed yaw, in [rad].
        base: (3,) robot base position, in [m].
        positions: (N, 3) site targets, in [m].
        tool: the site is a mounted pen's tip (its frame: the pinch frame turned half a turn about x).
    """
    yaws = face_base_yaw(base, positions) if yaw == "face_base" else np.full(len(positions), float(yaw))
    rots = [top_down_rotation(y) for y in yaws]
    if tool:
        rots = [r * FLIP_YZ for r in rots]
    return np.stack(rots).reshape(-1, 3, 3)


def control_targets(
    times: np.ndarray,
    points: np.ndarray,
    gripper: np.ndarray,
    control_dt: float,
    *,
    offset: np.ndarray,
    yaw: str | float,
    base: np.ndarray,
    tool: bool,
) -> ControlTargets:
    """A plan (validated ``times`` (T,) [s], ``points`` (T, 3) [m], ``gripper`` (T,)) at the control rate.

    The control steps are ``k * control_dt`` up to the plan's last time (the
    last step clamped onto it); points and gripper are interpolated linearly,
    ``gripper >= 0.5`` closes. The site targets are ``points + offset`` [m];
    their rotations follow ``yaw`` (:func:`plan_rotations`).
    """
    n = math.ceil(times[-1] / control_dt - 1e-9)
    tk = np.minimum(np.arange(n + 1) * control_dt, times[-1])
    pts = np.stack([np.interp(tk, times, points[:, j]) for j in range(3)], axis=1)
    closed = np.interp(tk, times, gripper) >= 0.5
    positions = pts + offset
    return ControlTargets(tk, positions, plan_rotations(yaw, base, positions, tool=tool), closed)


def add_approach(
    targets: ControlTargets,
    start: np.ndarray,
    control_dt: float,
    *,
    speed: float = APPROACH_SPEED,
    tolerance: float = APPROACH_TOLERANCE,
) -> ControlTargets:
    """``targets`` with a straight approach from ``start`` [m] to the first target prepended.

    None when the first target lies within ``tolerance`` [m] of ``start``;
    else at least :data:`APPROACH_MIN_STEPS` steps at about ``speed`` [m/s]
    with a smoothstep profile, keeping the first rotation and gripper command.
    """
    first = targets.positions[0]
    dist = float(np.linalg.norm(first - start))
    if dist <= tolerance:
        return targets
    n_app = max(APPROACH_MIN_STEPS, math.ceil(dist / speed / control_dt))
    s = np.arange(1, n_app + 1) / n_app
    s = s * s * (3 - 2 * s)
    app = start[None] + s[:, None] * (first - start)[None]
    return ControlTargets(
        times=targets.times,
        positions=np.concatenate([app, targets.positions]),
        rotations=np.concatenate([np.repeat(targets.rotations[:1], n_app, axis=0), targets.rotations]),
        closed=np.concatenate([np.full(n_app, targets.closed[0]), targets.closed]),
        n_approach=targets.n_approach + n_app,
    )


class FingerController:
    """Finger servo targets for a gripper command.

    Closed: ``close`` (beyond the joints' limit, so the fingers keep
    squeezing). Open without a pre-shape: ``open_full``. Open with a
    pre-shape angle: that angle, moved by the servo's friction dead band
    toward the side each finger must go, faded in over ``blend`` [rad] of
    finger error (a joint's friction over the servo gain would otherwise stop
    a finger up to the dead band short of the pre-shape).

    Args:
        close, open_full: servo targets of the closed and fully open hand, in [rad].
        preshape: the pre-shape angle, in [rad], or None (open fully).
        deadband: (F,) friction dead band of each finger servo, in [rad].
        blend: finger error over which the dead-band compensation fades in, in [rad].
    """

    def __init__(self, close: float, open_full: float, preshape: float | None, deadband: np.ndarray,
                 blend: float = PRESHAPE_BLEND) -> None:
        self.close, self.open_full, self.preshape = float(close), float(open_full), preshape
        self.deadband = np.asarray(deadband, dtype=float)
        self.blend = float(blend)

    @property
    def open_angle(self) -> float:
        """The open command's angle, in [rad] (the pre-shape, or fully open)."""
        return self.open_full if self.preshape is None else self.preshape

    def command(self, closed: bool, q_fingers: np.ndarray) -> np.ndarray | float:
        """Servo targets for the fingers now at ``q_fingers`` (F,) [rad]; a scalar for all fingers alike."""
        if closed:
            return self.close
        if self.preshape is None:
            return self.open_full
        err = self.preshape - q_fingers
        return self.preshape + self.deadband * np.clip(err / self.blend, -1, 1)


class InHandCompensation:
    """The declared in-hand compensation: a low-pass estimate of how far the held object sits off its plan.

    The estimate is the tracked site minus the held object's centre minus the
    plan's ``held_offset`` [m], filtered with ``alpha`` per control step;
    adding it to the site target moves the object onto the planned point.
    Uses no target position.
    """

    def __init__(self, alpha: float = COMPENSATION_ALPHA) -> None:
        self.alpha = float(alpha)
        #: the current estimate, in [m]
        self.offset = np.zeros(3)

    def update(self, site: np.ndarray, centre: np.ndarray, held_offset: np.ndarray) -> np.ndarray:
        """Fold one measurement (site and object centre positions [m]) in; returns the estimate [m]."""
        meas = site - centre - held_offset
        self.offset += self.alpha * (meas - self.offset)
        return self.offset

    def reset(self) -> None:
        """Forget the estimate (the object was released)."""
        self.offset[:] = 0.0


class TrackingMonitor:
    """IK and tracking error bounds with a grace: the failure reason of a plan that cannot be followed.

    An error counts as over its bound from the first step above it; more than
    ``grace_steps`` steps in a row over either bound fail the plan.

    Args:
        grace_steps: control steps an error may stay above its bound.
        ik_bound: bound of the IK error (IK model's site vs. target), in [m].
        tracking_bound: bound of the tracking error (simulated site vs. target), in [m].
    """

    def __init__(self, grace_steps: int, ik_bound: float = IK_ERROR_BOUND,
                 tracking_bound: float = TRACKING_ERROR_BOUND) -> None:
        self.grace_steps = int(grace_steps)
        self.ik_bound, self.tracking_bound = float(ik_bound), float(tracking_bound)
        self.ik_error_max = 0.0
        self.tracking_errors: list[float] = []
        self._over_ik = self._over_track = 0

    def update(self, ik_site: np.ndarray, site: np.ndarray, target: np.ndarray, t: float) -> str | None:
        """Check one step (IK site, simulated site and target positions [m], at time ``t`` [s]); a reason or None."""
        diff = ik_site - target
        e_ik = math.sqrt(diff @ diff)
        self.ik_error_max = max(self.ik_error_max, e_ik)
        diff = site - target
        e_tr = math.sqrt(diff @ diff)
        self.tracking_errors.append(e_tr)
        self._over_ik = self._over_ik + 1 if e_ik > self.ik_bound else 0
        self._over_track = self._over_track + 1 if e_tr > self.tracking_bound else 0
        if self._over_ik > self.grace_steps:
            return f"ik failure at t={t:.2f}s: IK error {100 * e_ik:.1f} cm"
        if self._over_track > self.grace_steps:
            return f"tracking error {100 * e_tr:.1f} cm at t={t:.2f}s"
        return None

    def summary(self, n_approach: int = 0) -> dict[str, float]:
        """``tracking_error_max_m`` and ``_rms_m`` (after the approach, when the plan got past it) and
        ``ik_error_max_m`` (all steps), in [m]."""
        out: dict[str, float] = {}
        te = self.tracking_errors
        if te:
            e = np.asarray(te[n_approach:] if len(te) > n_approach else te)
            out["tracking_error_max_m"] = float(e.max())
            out["tracking_error_rms_m"] = float(np.sqrt(np.mean(e**2)))
        out["ik_error_max_m"] = self.ik_error_max
        return out


@dataclass
class PlanRecorder:
    """The executed tracked point, tool trace and tool contact during plans, every ``every`` control steps.

    Attributes:
        every: record every this many control steps of a plan (after its approach).
        ee, ee_times: executed tracked-point positions [m] and their times from their plan's start [s].
        trace, contact: the tracked site's positions [m] and whether the tool touched the paper.
    """

    every: int
    ee: list[np.ndarray] = field(default_factory=list)
    ee_times: list[float] = field(default_factory=list)
    trace: list[np.ndarray] = field(default_factory=list)
    contact: list[bool] = field(default_factory=list)

    def due(self, k: int, n_approach: int) -> bool:
        """Whether control step ``k`` of a plan with ``n_approach`` approach steps is recorded."""
        return k >= n_approach and (k - n_approach) % self.every == 0

    def record(self, site: np.ndarray, held_offset: np.ndarray, t: float, contact: bool) -> None:
        """Store the site position ``site`` [m] (tracked point = site - ``held_offset``) at plan time ``t`` [s]."""
        self.ee.append(site - held_offset)
        self.ee_times.append(t)
        self.trace.append(site.copy())
        self.contact.append(bool(contact))


__all__ = [
    "APPROACH_MIN_STEPS",
    "APPROACH_SPEED",
    "APPROACH_TOLERANCE",
    "COMPENSATION_ALPHA",
    "ERROR_GRACE_S",
    "FLIP_YZ",
    "IK_ERROR_BOUND",
    "PRESHAPE_BLEND",
    "TRACKING_ERROR_BOUND",
    "ControlTargets",
    "FingerController",
    "InHandCompensation",
    "PlanRecorder",
    "TrackingMonitor",
    "held_floor",
    "add_approach",
    "control_targets",
    "plan_rotations",
]
