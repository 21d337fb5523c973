"""Typed recordings: tracks, one demonstration cut out of a take, and what a task takes from it.

* :class:`Track`: a tracked point over time (testbed world, metres, times in
  [s] from the demonstration's start), with its orientation where measured.
* :class:`Recording`: one demonstration of a take: the human's and the robot's
  tracks, the static frames, each object's bottom-centre track, the events.
* :class:`RecordedObject`, :class:`RecordingSpec`: what a task declares it
  takes from a recording (``ViaPointTask.recording``).
* :func:`cut_recording`: cuts one demonstration (a ``[[demos]]`` entry of the
  mapping) out of a :class:`~scenarios.data.motive.MocapTake` into a
  :class:`Recording` without events (:func:`scenarios.data.importer.build_recording`
  adds them).

What the task needs but the take lacks raises :class:`RecordingError` naming
the file, the demonstration and what to add.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.data.mapping import DemoEntry, ObjectMap, PoseSource, RecordingMapping
from scenarios.data.motive import MocapTake, mat_to_quat, mean_frame, quat_to_mat, tracked_span
from sim.constants import GEOMETRY, TABLE_TOP_Z
from tpinfer import DataFileError, Frame, TPInferError

#: Half width of the window of the speed estimate, in [s].
SPEED_WINDOW_S = 0.1
#: Half width of the running median the speed is measured on, in [s] (at least two samples each side:
#: one noisy sample, e.g. the last one of a take, does not make a resting object fast).
SPEED_MEDIAN_S = 0.04
#: A track rests at its start (end) while its running median stays within this of its first (last) value,
#: in [m]; the start (end) pose is the robust mean over that rest (:meth:`Track.rest_at`).
REST_RADIUS_M = 0.005
#: ... and its orientation within this angle of its first (last) one, in [rad] (5 mm at a bottle's 25 cm).
REST_ANGLE_RAD = 0.02
#: Robust mean: samples farther than this many times the median distance from the median are left out.
ROBUST_K = 3.0
#: An object whose bottom lies within this of the table top stands on the table (z snapped), in [m].
TABLE_SNAP_M = 0.02
#: The mapping's times may be rounded to this (a take covers ``demos.time`` up to it or a frame), in [s].
TIME_TOL_S = 0.01
#: Human and robot tracks closer than this (median) over most of their time are one movement, in [m].
SAME_TRACK_M = 0.01


class RecordingError(TPInferError, ValueError):
    """A recording misses what the task needs: the message names the file, the demonstration and what to add."""


def running_median(x: np.ndarray, half: int) -> np.ndarray:
    """(K, D) running median of ``x`` (K, D) over ``2 * half + 1`` samples, the window kept inside the track
    at its ends (so the first and last samples are medians of as many samples as the others)."""
    x = np.asarray(x, dtype=np.float64)
    w = 2 * half + 1
    if x.shape[0] <= w:
        return np.repeat(np.median(x, axis=0)[None], x.shape[0], axis=0)
    med = np.median(np.lib.stride_tricks.sliding_window_view(x, w, axis=0), axis=-1)
    return med[np.clip(np.arange(x.shape[0]) - half, 0, x.shape[0] - w)]


def robust_mean(x: np.ndarray) -> np.ndarray:
    """(D,) mean of the rows of ``x`` (K, D) within :data:`ROBUST_K` median distances (+1 um) of their median."""
    x = np.asarray(x, dtype=np.float64)
    d = np.linalg.norm(x - np.median(x, axis=0), axis=1)
    return x[d <= ROBUST_K * np.median(d) + 1e-6].mean(axis=0)


def nearest_rotation(R: np.ndarray) -> np.ndarray:
    """The rotations nearest to (..., 3, 3) matrices (SVD; a mean or interpolated rotation is off SO(3))."""
    u, _, vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= d[..., None]
    return u @ vt


def robust_mean_rotation(rot: np.ndarray) -> np.ndarray:
    """(3, 3) mean of rotations (K, 3, 3) within :data:`ROBUST_K` median angles (+1 urad) of their chordal mean."""
    rot = np.asarray(rot, dtype=np.float64)
    R0 = nearest_rotation(rot.mean(axis=0))
    ang = np.arccos(np.clip((np.trace(R0.T @ rot, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    return nearest_rotation(rot[ang <= ROBUST_K * np.median(ang) + 1e-6].mean(axis=0))


@dataclass(frozen=True, eq=False)
class Track:
    """A tracked point over time: ``times`` (K,) [s] from the demonstration's start, ``points`` (K, 3) [m],
    world; ``rot`` (K, 3, 3) its orientation where one is measured (else None)."""

    times: np.ndarray
    points: np.ndarray
    rot: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=np.float64)
        p = np.asarray(self.points, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or p.shape != (t.size, 3) or np.any(np.diff(t) <= 0):
            raise RecordingError(f"Track: need (K,) increasing times and (K, 3) points, K >= 2; got {t.shape}, "
                                 f"{p.shape}")
        if not (np.isfinite(t).all() and np.isfinite(p).all()):
            raise RecordingError("Track: times and points must be finite (gaps filled first)")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)
        if self.rot is not None:
            r = np.asarray(self.rot, dtype=np.float64)
            if r.shape != (t.size, 3, 3) or not np.isfinite(r).all():
                raise RecordingError(f"Track: rot must be finite ({t.size}, 3, 3), got {r.shape}")
            object.__setattr__(self, "rot", r)

    @property
    def start(self) -> float:
        """First time, in [s]."""
        return float(self.times[0])

    @property
    def end(self) -> float:
        """Last time, in [s]."""
        return float(self.times[-1])

    def mean_over(self, t0: float, t1: float) -> np.ndarray:
        """(3,) mean position over [t0, t1] [s] (the nearest sample when none lies inside)."""
        m = (self.times >= t0 - 1e-9) & (self.times <= t1 + 1e-9)
        if not m.any():
            m = np.zeros(self.times.size, bool)
            m[int(np.argmin(np.abs(self.times - 0.5 * (t0 + t1))))] = True
        return self.points[m].mean(axis=0)

    def rest_at(self, which: str) -> np.ndarray:
        """(K,) mask of the rest at the track's ``"start"`` (before it first moves) or at its ``"end"``.

        The rest runs from the first (last) sample while the running median of the
        points (:func:`running_median`, :meth:`median_half` samples each side) stays
        within :data:`REST_RADIUS_M` of its value there, and that of the orientation
        (where one is measured) within :data:`REST_ANGLE_RAD`. It holds at least
        that sample; one noisy sample neither ends it nor moves its reference.
        """
        if which not in ("start", "end"):
            raise RecordingError(f"Track.rest_at: which must be 'start' or 'end', got {which!r}")
        order = slice(None) if which == "start" else slice(None, None, -1)
        half = self.median_half()
        p = running_median(self.points[order], half)
        away = np.linalg.norm(p - p[0], axis=1) > REST_RADIUS_M
        if self.rot is not None:
            r = nearest_rotation(running_median(self.rot[order].reshape(-1, 9), half).reshape(-1, 3, 3))
            cos = (np.trace(r[0].T @ r, axis1=1, axis2=2) - 1.0) / 2.0
            away |= np.arccos(np.clip(cos, -1.0, 1.0)) > REST_ANGLE_RAD
        n = int(np.argmax(away)) if away.any() else away.size
        return (np.arange(away.size) < n)[order]

    def start_point(self) -> np.ndarray:
        """(3,) robust mean (:func:`robust_mean`) of the positions at rest at the start, in [m]."""
        return robust_mean(self.points[self.rest_at("start")])

    def end_point(self) -> np.ndarray:
        """(3,) robust mean of the positions at rest at the end, in [m]."""
        return robust_mean(self.points[self.rest_at("end")])

    def start_rotation(self) -> np.ndarray:
        """(3, 3) robust mean orientation (:func:`robust_mean_rotation`) at rest at the start.

        Raises:
            RecordingError: the track has no orientation.
        """
        if self.rot is None:
            raise RecordingError("Track.start_rotation: the track has no orientation (a single marker)")
        return robust_mean_rotation(self.rot[self.rest_at("start")])

    def up_axis(self) -> np.ndarray:
        """(3,) the body's axis that points up (world +z) at its start rest, in body coordinates.

        Raises:
            RecordingError: the track has no orientation.
        """
        return self.start_rotation().T @ np.array([0.0, 0.0, 1.0])

    def median_half(self) -> int:
        """Half width of the running median of :meth:`speed` and :meth:`rest_at`, in samples (at least 2)."""
        dt = float(np.median(np.diff(self.times)))
        return max(int(round(SPEED_MEDIAN_S / dt)), 2)

    def speed(self) -> np.ndarray:
        """(K,) speed [m/s] over windows of :data:`SPEED_WINDOW_S` before and after each sample (see
        :mod:`scenarios.data.events`), on the running median of the points (:data:`SPEED_MEDIAN_S`)."""
        dt = float(np.median(np.diff(self.times)))
        n = max(int(round(SPEED_WINDOW_S / dt)), 1)
        p = np.pad(running_median(self.points, self.median_half()), ((n, n), (0, 0)), mode="edge")
        c = np.vstack([np.zeros((1, 3)), np.cumsum(p, axis=0)])
        k = np.arange(self.times.size) + n  # index of sample i in p
        after = (c[k + n + 1] - c[k + 1]) / n
        before = (c[k] - c[k - n]) / n
        return np.linalg.norm(after - before, axis=1) / (n * dt)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """(len(t), 3) positions at times ``t`` [s] (linear interpolation)."""
        return np.stack([np.interp(t, self.times, self.points[:, d]) for d in range(3)], axis=1)


@dataclass(frozen=True, eq=False)
class Recording:
    """One demonstration of a take, typed: testbed world, metres, times in [s] from the demonstration's start.

    Attributes:
        source: the take file.
        task: the task's name.
        position, demo: the demonstration's labels (from the mapping).
        start_s: the demonstration's start in the file's time, in [s].
        human, robot: the human's and the robot's tracked points over their parts.
        frames: the static frames ``{name: Frame}`` (averaged over the demonstration).
        objects: ``{name: Track}`` of each object's bottom centre and orientation.
        oriented: the objects whose orientation is measured (a rigid body or three markers; the
            others stand upright at the mapping's yaw).
        events: ``{name: t}`` [s] from the demonstration's start.
        event_origin: ``{name: "mapping" | "detected"}``.
        end_s: the demonstration's end in the file's time, in [s] (None: unknown).
        human_elbow: the human's elbow marker over the human's part, or None (the mapping names none).
    """

    source: str
    task: str
    position: int
    demo: int
    start_s: float
    human: Track
    robot: Track
    frames: Mapping[str, Frame]
    objects: Mapping[str, Track]
    oriented: tuple[str, ...] = ()
    events: Mapping[str, float] = field(default_factory=dict)
    event_origin: Mapping[str, str] = field(default_factory=dict)
    end_s: float | None = None
    human_elbow: Track | None = None

    def __post_init__(self) -> None:
        for name in ("human", "robot"):
            if not isinstance(getattr(self, name), Track):
                raise RecordingError(f"Recording.{name} must be a Track")
        if self.human_elbow is not None and not isinstance(self.human_elbow, Track):
            raise RecordingError("Recording.human_elbow must be a Track or None")
        for name, fr in self.frames.items():
            if not isinstance(fr, Frame):
                raise RecordingError(f"Recording.frames[{name!r}] must be a tpinfer.Frame")
        for name, tr in self.objects.items():
            if not isinstance(tr, Track):
                raise RecordingError(f"Recording.objects[{name!r}] must be a Track")
        bad = {k: v for k, v in self.events.items() if not (isinstance(v, int | float) and math.isfinite(v))}
        if bad:
            raise RecordingError(f"Recording.events must be finite times in [s], got {bad}")

    @property
    def where(self) -> str:
        """``file 'x.c3d', position P demo K`` (for messages)."""
        return f"file {Path(self.source).name!r}, position {self.position} demo {self.demo}"

    def with_events(self, events: Mapping[str, float], origin: Mapping[str, str]) -> Recording:
        """A copy with these events (times in [s] from the demonstration's start)."""
        return replace(self, events=dict(events), event_origin=dict(origin))


# --------------------------------------------------------------------------- what a task needs from a recording
@dataclass(frozen=True)
class RecordedObject:
    """An object of a task's scene as it is recorded: its name in the scene, kind (``sim.constants.OBJECT_KINDS``),
    whether it stands inverted (the tower's tapered cups) and whether it is welded to the world (the paper)."""

    name: str
    kind: str
    inverted: bool = False
    fixed: bool = False

    def __post_init__(self) -> None:
        if self.kind not in GEOMETRY:
            raise RecordingError(f"RecordedObject {self.name!r}: kind {self.kind!r} is not one of "
                                 f"{', '.join(GEOMETRY)}")


@dataclass(frozen=True)
class RecordingSpec:
    """What a task takes from a recording (a task's ``ViaPointTask.recording``; ``recording_spec()`` adds its frames).

    Args:
        task: the task's name.
        objects: the scene's objects.
        frames: the task frames the task's models need (besides the seats).
        human_carries: objects the human carries, in order (events ``human_grasp``/``human_release``,
            numbered ``1, 2, ...`` when there are several).
        robot_object: the object the robot picks up (events ``robot_grasp``, ``robot_lift``,
            ``robot_release``), or None.
        robot_releases: whether the robot puts it down (``robot_release``; Drink keeps holding).
        touch_object: the object the robot's tool touches (``robot_write``: Signature's paper), or None.
        tilt_object: the carried object whose tilt is replayed (Drink's bottle), or None.
        pour_target_object: the object poured into (its centre is the pour target), or None.
        object_frames: ``((frame, object), ...)``: frames at an object's final bottom centre with the
            object frame's orientation (the tower's ``cup1``, ``cup2``).
        start_frames: ``((frame, object), ...)``: frames at an object's start bottom centre with the
            robot seat's orientation (the robot's own cup, ``robot_cup``: known to the robot).
        task_point_event: the event at the task point of the error metric.
        shift_events: four event names (or ``"start"``, ``"end"``) of the validity shift's window.
        site: the robot plan's tracked site (``"held"`` or ``"tool"``).
        min_after_task_point_s: how long the robot movement must go on after the task point, in [s].
    """

    task: str
    objects: tuple[RecordedObject, ...]
    frames: tuple[str, ...] = ("object",)
    human_carries: tuple[str, ...] = ()
    robot_object: str | None = None
    robot_releases: bool = True
    touch_object: str | None = None
    tilt_object: str | None = None
    pour_target_object: str | None = None
    object_frames: tuple[tuple[str, str], ...] = ()
    start_frames: tuple[tuple[str, str], ...] = ()
    task_point_event: str = "robot_release"
    shift_events: tuple[str, str, str, str] = ("robot_lift", "robot_release", "end", "end")
    site: str = "held"
    min_after_task_point_s: float = 0.0

    def __post_init__(self) -> None:
        names = [o.name for o in self.objects]
        refs = [*self.human_carries, self.robot_object, self.touch_object, self.tilt_object,
                self.pour_target_object, *(o for _, o in self.object_frames), *(o for _, o in self.start_frames)]
        missing = sorted({r for r in refs if r is not None and r not in names})
        if missing:
            raise RecordingError(f"{self.task}: recording spec names objects {missing} that are not among its "
                                 f"objects {names}")
        unknown = [e for e in (self.task_point_event, *self.shift_events)
                   if e not in ("start", "end") and e not in self.event_names()]
        if unknown:
            raise RecordingError(f"{self.task}: task_point_event/shift_events {unknown} are not among the "
                                 f"task's events {self.event_names()}")

    def carry_events(self) -> list[tuple[str, str, str]]:
        """``(object, grasp event, release event)`` of the human's carries."""
        one = len(self.human_carries) == 1
        return [(o, f"human_grasp{'' if one else i}", f"human_release{'' if one else i}")
                for i, o in enumerate(self.human_carries, start=1)]

    def event_names(self) -> list[str]:
        """Every event this task takes from a recording."""
        out = [e for _, g, r in self.carry_events() for e in (g, r)]
        if self.robot_object is not None:
            out += ["robot_grasp", "robot_lift"] + (["robot_release"] if self.robot_releases else [])
        if self.touch_object is not None:
            out.append("robot_write")
        return out

    def object(self, name: str) -> RecordedObject:
        """The recorded object ``name``."""
        return next(o for o in self.objects if o.name == name)


# --------------------------------------------------------------------------- from a take to a recording
def _world_take(take: MocapTake, world: Frame) -> MocapTake:
    """The take with the world transform applied to every marker and rigid body."""
    out = MocapTake(info=dict(take.info), times=take.times)
    out.markers = {n: world.apply(p) for n, p in take.markers.items()}
    for n, (pos, quat) in take.rigid_bodies.items():
        rot = np.full((len(quat), 3, 3), np.nan)
        ok = np.isfinite(quat).all(axis=1) & (np.linalg.norm(np.nan_to_num(quat), axis=1) > 1e-9)
        for i in np.flatnonzero(ok):
            rot[i] = world.A @ quat_to_mat(quat[i])
        out.rigid_bodies[n] = (world.apply(pos), rot)
    return out


def _rot_to_quat_rows(rot: np.ndarray) -> np.ndarray:
    q = np.full((len(rot), 4), np.nan)
    for i in np.flatnonzero(np.isfinite(rot).all(axis=(1, 2))):
        q[i] = mat_to_quat(rot[i])
    return q


def frame_from_markers(origin: np.ndarray, on_x: np.ndarray, in_xy: np.ndarray, what: str) -> tuple[np.ndarray,
                                                                                                    np.ndarray]:
    """Rotation (3, 3) and origin (3,) of three markers: origin, a point on +x, a point in the xy plane (+y side).

    Raises:
        RecordingError: the markers are (nearly) collinear or coincide.
    """
    ex = on_x - origin
    nx = float(np.linalg.norm(ex))
    ez = np.cross(ex, in_xy - origin)
    nz = float(np.linalg.norm(ez))
    if nx < 1e-6 or nz < 1e-6 * max(nx, 1e-6):
        raise RecordingError(f"{what}: its three markers are collinear or coincide; place the +x and the xy-plane "
                             "markers apart from the origin and off one line")
    ex, ez = ex / nx, ez / nz
    return np.stack([ex, np.cross(ez, ex), ez], axis=1), origin


class _Cutter:
    """Cuts the tracks of one demonstration out of a (world) take."""

    def __init__(self, take: MocapTake, entry: DemoEntry, mapping: RecordingMapping, source: str) -> None:
        self.take, self.entry, self.mapping = take, entry, mapping
        self.where = f"file {Path(source).name!r}, {entry.label}"
        t0, t1 = entry.time
        self.check_span(take.times, t0, t1)
        self.mask = (take.times >= t0 - 1e-9) & (take.times <= t1 + 1e-9)
        if self.mask.sum() < 2:
            raise RecordingError(f"{self.where}: time = [{t0}, {t1}] s holds fewer than 2 frames of the file "
                                 f"(it spans {take.times[0]:.3f} to {take.times[-1]:.3f} s); fix demos.time")
        self.times = take.times[self.mask] - t0

    def check_span(self, times: np.ndarray, t0: float, t1: float) -> None:
        """The take must cover ``demos.time`` [s] (up to a frame or :data:`TIME_TOL_S`): else it is truncated."""
        tol = max(float(np.median(np.diff(times))) if times.size > 1 else 0.0, TIME_TOL_S) + 1e-9
        first, last = float(times[0]), float(times[-1])
        if t1 > last + tol:
            raise RecordingError(f"{self.where}: the take ends at {last:.2f} s, before the demonstration does "
                                 f"(demos.time = [{t0:g}, {t1:g}] s): the file is truncated (export the whole take "
                                 f"again) or demos.time runs past the recording (end it by {last:.2f} s)")
        if t0 < first - tol:
            raise RecordingError(f"{self.where}: the take starts at {first:.2f} s, after the demonstration does "
                                 f"(demos.time = [{t0:g}, {t1:g}] s): the file lacks its beginning (export the whole "
                                 f"take again) or demos.time starts too early (start it at {first:.2f} s or later)")

    def raw(self, name: str, role: str) -> tuple[np.ndarray, np.ndarray | None]:
        """(K, 3) positions and (K, 3, 3) rotations (or None) of a marker or rigid body, inside the window."""
        if name in self.take.markers:
            return self.take.markers[name][self.mask], None
        if name in self.take.rigid_bodies:
            pos, rot = self.take.rigid_bodies[name]
            return pos[self.mask], rot[self.mask]
        have = sorted(self.take.markers) + sorted(self.take.rigid_bodies)
        raise RecordingError(f"{self.where}: no marker or rigid body {name!r} for {role}; the file has "
                             f"{', '.join(have) or 'none'} (fix the mapping)")

    def span(self, x: np.ndarray, name: str, sub: tuple[float, float] | None = None) -> tuple[np.ndarray, ...]:
        """Gap-filled (times, points[, ...]) of ``x`` (K, D) over its tracked span (inside ``sub`` [s, file time])."""
        keep = np.ones(len(self.times), bool)
        if sub is not None:
            rel = np.asarray(sub) - self.entry.time[0]
            keep = (self.times >= rel[0] - 1e-9) & (self.times <= rel[1] + 1e-9)
        xx = np.where(keep[:, None], x, np.nan)
        fix = "fill the gap in the capture software, or raise max_gap_s in the mapping"
        t0 = self.entry.time[0]
        try:  # in the file's time, so that the message names times the user can find in the file
            t, p = tracked_span(self.times + t0, xx, name, self.mapping.max_gap_s, self.where, fix=fix)
        except DataFileError as exc:
            raise RecordingError(str(exc)) from None
        return t - t0, p

    def resolve(self, src: PoseSource, role: str) -> tuple[str, Any]:
        """The rigid body, markers or marker of ``src`` that the take has (see :meth:`PoseSource.resolve`)."""
        found = src.resolve(self.take)
        if found is None:
            have = sorted(self.take.markers) + sorted(self.take.rigid_bodies)
            raise RecordingError(f"{self.where}: the file has no {src.describe()} for {role}; it has "
                                 f"{', '.join(have) or 'nothing'} (fix the mapping)")
        return found

    def track(self, name: str, role: str, sub: tuple[float, float] | None = None) -> Track:
        """The gap-filled track of a marker or rigid body (its orientation too, for a rigid body)."""
        pos, rot = self.raw(name, role)
        if rot is None:
            return Track(*self.span(pos, name, sub))
        both = np.hstack([pos, rot.reshape(-1, 9)])
        t, p = self.span(both, name, sub)
        return Track(t, p[:, :3], nearest_rotation(p[:, 3:].reshape(-1, 3, 3)))

    def marker_triple(self, names: tuple[str, str, str], role: str) -> Track:
        """The track of a three-marker pose (origin, +x, xy plane): origin positions and rotations."""
        raws = [self.raw(n, role)[0] for n in names]
        spans = [self.span(x, n) for x, n in zip(raws, names, strict=True)]
        t0, t1 = max(s[0][0] for s in spans), min(s[0][-1] for s in spans)
        t = self.times[(self.times >= t0 - 1e-9) & (self.times <= t1 + 1e-9)]
        pts = [np.stack([np.interp(t, ts, ps[:, d]) for d in range(3)], axis=1) for ts, ps in spans]
        rot = np.stack([frame_from_markers(a, b, c, f"{role} ({self.where})")[0] for a, b, c in zip(*pts,
                                                                                                    strict=True)])
        return Track(t, pts[0], rot)


def _static_frame(cut: _Cutter, name: str, src: PoseSource) -> Frame:
    """A frame averaged over the demonstration (rigid body or three markers), planar (yaw only)."""
    role = f"frame {name!r}"
    kind, which = cut.resolve(src, role)
    if kind == "rigid_body":
        pos, rot = cut.raw(which, role)
        try:
            return mean_frame(pos, _rot_to_quat_rows(rot), which, True, cut.where)
        except DataFileError:
            raise RecordingError(f"{cut.where}: rigid body {which!r} of frame {name!r} is occluded for the whole "
                                 "demonstration; track it, or map the frame to three markers") from None
    means = []
    for m in which:
        x = cut.raw(m, role)[0]
        ok = np.isfinite(x).all(axis=1)
        if not ok.any():
            raise RecordingError(f"{cut.where}: marker {m!r} of frame {name!r} is occluded for the whole "
                                 f"demonstration (t = {cut.entry.time[0]:g} to {cut.entry.time[1]:g} s); track it in "
                                 "at least one frame of the demonstration, or map the frame to other markers")
        means.append(x[ok].mean(axis=0))
    R, b = frame_from_markers(*means, f"frame {name!r} ({cut.where})")
    return Frame.from_yaw(float(np.arctan2(R[1, 0], R[0, 0])), b)


def _object_track(cut: _Cutter, om: ObjectMap, obj: RecordedObject) -> Track:
    """The bottom-centre track of an object: its tracked point moved down the object's axis by the point's height.

    A single marker gives no orientation: the object stays upright with the mapping's ``yaw_deg``.
    """
    role = f"object {om.name!r}"
    kind, which = cut.resolve(om.source, role)
    tr = cut.marker_triple(which, role) if kind == "markers" else cut.track(which, role)
    h = om.height_of_point(obj.kind)
    if tr.rot is None:
        c, s = math.cos(om.yaw), math.sin(om.yaw)
        yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return Track(tr.times, tr.points - np.array([0.0, 0.0, h]), np.repeat(yaw[None], len(tr.times), axis=0))
    return bottom_track(tr, h)


def bottom_track(tracked: Track, height: float) -> Track:
    """The bottom-centre track of an oriented object: its tracked point moved ``height`` [m] down the body's
    up axis (:meth:`Track.up_axis`: as it stands at rest at its start, upright).

    Raises:
        RecordingError: the track has no orientation.
    """
    up0 = tracked.up_axis()
    return Track(tracked.times, tracked.points - height * (tracked.rot @ up0), tracked.rot)


def cut_recording(take: MocapTake, mapping: RecordingMapping, entry: DemoEntry, spec: RecordingSpec,
                  source: str) -> Recording:
    """One demonstration of a take as a :class:`Recording` without events (the world transform applied).

    Raises:
        RecordingError: a hand, frame or object is missing, occluded for too long or for the whole
            demonstration.
    """
    take = _world_take(take, mapping.world)
    cut = _Cutter(take, entry, mapping, source)
    _check_parts_told_apart(mapping, entry, cut.where)
    human = cut.track(mapping.human, "the human hand", entry.human_time)
    elbow = None if mapping.human_elbow is None else cut.track(mapping.human_elbow, "the human's elbow",
                                                                entry.human_time)
    robot = cut.track(mapping.robot, "the robot-demonstration hand", entry.robot_time)
    _check_distinct_tracks(human, robot, mapping, cut.where, entry.time[0])
    missing = [f for f in spec.frames if f not in mapping.frames]
    if missing:
        raise RecordingError(f"{cut.where}: task {spec.task} needs frame(s) {missing}; add frames.{missing[0]} "
                             "(a rigid body or three markers) to the mapping")
    frames = {n: _static_frame(cut, n, s) for n, s in mapping.frames.items()}
    objects = {}
    for obj in spec.objects:
        if obj.name not in mapping.objects:
            raise RecordingError(f"{cut.where}: no start pose for object {obj.name!r} ({obj.kind}) of {spec.task}; "
                                 f"add objects.{obj.name} = {{ marker = \"...\", at = \"centre\" }} (or a rigid_body) "
                                 "to the mapping")
        objects[obj.name] = _object_track(cut, mapping.objects[obj.name], obj)
    oriented = tuple(n for n in objects if mapping.objects[n].source.resolve(take)[0] != "marker")
    return Recording(source=str(source), task=spec.task, position=entry.position, demo=entry.demo,
                     start_s=entry.time[0], human=human, robot=robot, frames=frames, objects=objects,
                     oriented=oriented, end_s=entry.time[1], human_elbow=elbow)


def _check_parts_told_apart(mapping: RecordingMapping, entry: DemoEntry, where: str) -> None:
    """One marker for both hands needs ``human_time`` and ``robot_time``, one after the other (else the
    human's and the robot's tracks would be one and the same)."""
    if mapping.human != mapping.robot:
        return
    same = f"hands.human and hands.robot are both {mapping.human!r}"
    if entry.human_time is None or entry.robot_time is None:
        lacks = [f"demos.{k}" for k, v in (("human_time", entry.human_time), ("robot_time", entry.robot_time))
                 if v is None]
        raise RecordingError(f"{where}: {same}, so the robot's part has no track of its own and "
                             f"{' and '.join(lacks)} {'is' if len(lacks) == 1 else 'are'} missing: the human's and the "
                             "robot's parts must be told apart, by demos.human_time and demos.robot_time ([start, "
                             "end] in s, the file's time) or by a second marker for the robot demonstration "
                             "(hands.robot)")
    if entry.human_time[1] > entry.robot_time[0] + 1e-9:
        raise RecordingError(f"{where}: {same}, but demos.human_time = {list(entry.human_time)} and "
                             f"demos.robot_time = {list(entry.robot_time)} overlap; with one marker the robot's part "
                             "must start after the human's ends")


def _check_distinct_tracks(human: Track, robot: Track, mapping: RecordingMapping, where: str, t0: float) -> None:
    """Human and robot tracks that are one movement over most of their time are refused (say how to part them)."""
    lo, hi = max(human.start, robot.start), min(human.end, robot.end)
    if hi - lo <= 0.5 * min(human.end - human.start, robot.end - robot.start):
        return
    t = human.times[(human.times >= lo) & (human.times <= hi)]
    if t.size < 2 or np.median(np.linalg.norm(human.sample(t) - robot.sample(t), axis=1)) > SAME_TRACK_M:
        return
    raise RecordingError(f"{where}: the human's track ({mapping.human!r}) and the robot's ({mapping.robot!r}) are "
                         f"the same movement from t = {lo + t0:.2f} to {hi + t0:.2f} s: the human's and the robot's "
                         "parts must be told apart, by demos.human_time and demos.robot_time ([start, end] in s, the "
                         "file's time) or by a marker of the robot demonstration tracked over its part only")


def snap_to_table(p: np.ndarray) -> np.ndarray:
    """A bottom-centre position with z put on the table top when within :data:`TABLE_SNAP_M` of it, in [m]."""
    q = np.array(p, dtype=np.float64)
    if abs(q[2] - TABLE_TOP_Z) <= TABLE_SNAP_M:
        q[2] = TABLE_TOP_Z
    return q


def start_bottom(rec: Recording, name: str) -> np.ndarray:
    """(3,) bottom centre of object ``name`` at its start, on the table top when near it (:func:`snap_to_table`)."""
    return snap_to_table(rec.objects[name].start_point())


__all__ = ["REST_ANGLE_RAD", "REST_RADIUS_M", "ROBUST_K", "SPEED_MEDIAN_S", "SPEED_WINDOW_S", "TABLE_SNAP_M",
           "RecordedObject", "Recording", "RecordingError", "RecordingSpec", "Track", "bottom_track", "cut_recording",
           "frame_from_markers", "nearest_rotation", "robust_mean", "robust_mean_rotation", "running_median",
           "snap_to_table", "start_bottom"]
