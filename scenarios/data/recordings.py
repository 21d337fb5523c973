"""Bring your own recordings: a mapping file, typed recordings, the event rule, and the import.

A motion-capture take (Motive CSV, :func:`scenarios.mocap.read_motive_csv`, or
C3D, :func:`scenarios.c3d_io.read_c3d`) becomes demonstrations a task can
replay physically in three steps:

1. :func:`load_mapping` reads the *mapping file* (TOML or JSON, documented in
   ``docs/recordings.md``) into a :class:`RecordingMapping`: the task, the
   hand markers, the seat and task frames, the objects, units, axes, the
   world transform and the list of demonstrations (file, time range,
   position, demo number, optional event times). A bad mapping raises
   :class:`MappingError` naming the key and what to write.
2. :func:`build_recording` cuts one demonstration out of a take into a typed
   :class:`Recording` (testbed world, metres, times in [s] from the
   demonstration's start): the human and robot tracks, the static frames
   (averaged over the demonstration), each object's bottom-centre track and
   the event times (from the mapping, else detected by the event rule below).
   What the task needs but the recording lacks raises :class:`RecordingError`
   naming the file, the demonstration and what to add.
3. ``task.from_recording(rec)`` (:meth:`scenarios.tasks.base.ViaPointTask.from_recording`,
   which calls :func:`demonstration_from_recording` with the task's
   :class:`RecordingSpec`) builds the :class:`scenarios.instance.TaskInstance`
   and the replayable :class:`tpinfer.Demonstration` (T = 200).

:func:`import_recordings` runs all three for a list of files;
``tpinfer-sim import`` writes the result with :func:`scenarios.dataset.save_demos`.

Event rule (when the mapping gives no time for an event)
---------------------------------------------------------
Speeds are measured on a track as ``|mean(p over (t, t + w]) - mean(p over
[t - w, t))| / w`` with ``w = SPEED_WINDOW_S`` (0.1 s), which keeps ~1 mm
marker noise at a few mm/s.

* *lift-off* of an object (``*_lift``): the first sample farther than
  ``LEAVE_DIST_M`` (1 cm) from its start position (the mean over its first
  ``POSE_WINDOW_S``), backed off to the last sample before it whose speed is at
  most ``MOVE_SPEED`` (0.03 m/s).
* *grasp* (``human_grasp``, ``robot_grasp``): the hand holds still at the object
  before it lifts: from the lift-off, back over the samples where the hand's
  speed is at most ``REST_SPEED`` (0.03 m/s) to the start of that rest (the
  lift-off itself when the hand did not rest).
* *release* (``human_release``, ``robot_release``): the object comes to rest for
  good: the sample after its last one faster than ``REST_SPEED`` (after the
  lift-off); it must then stay at rest for at least ``REST_DWELL_S`` (0.3 s).
* *pen down* (``robot_write``, Signature): the first sample where the robot's
  tracked point (the pen tip) is within ``TOUCH_M`` (5 mm) of the surface of
  the touched object (the paper's top).
* Drink's bottle *tilt*: the angle between the bottle's axis (its up axis at
  the start, where it stands upright) and the vertical, per step, from its
  orientation (a rigid body or three markers).

An event that cannot be detected (an object that never moves, never comes to
rest, a pen that never touches) raises :class:`EventDetectionError` saying
which ``events.NAME`` to give in the mapping.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.data.motive import UNITS as MOTIVE_UNITS
from scenarios.data.motive import MocapTake, mat_to_quat, mean_frame, quat_to_mat, tracked_span
from sim.constants import GEOMETRY, GRIPPER_CLOSE_S, TABLE_TOP_Z
from tpinfer import DEFAULT_STEPS, DataFileError, Demonstration, Frame, TPInferError

# --------------------------------------------------------------------------- thresholds of the event rule
#: An object has left its start when it is farther than this from its start position, in [m].
LEAVE_DIST_M = 0.01
#: Lift-off: backed off to the last sample at most this fast, in [m/s].
MOVE_SPEED = 0.03
#: At rest: at most this fast, in [m/s].
REST_SPEED = 0.03
#: Resting "for good" lasts at least this long, to the end of the demonstration, in [s].
REST_DWELL_S = 0.3
#: Half width of the window of the speed estimate, in [s].
SPEED_WINDOW_S = 0.1
#: Start and end poses are the mean over this long at the start / end of a track, in [s].
POSE_WINDOW_S = 0.1
#: The pen touches down when its tip is within this of the paper's top, in [m].
TOUCH_M = 0.005
#: An object whose bottom lies within this of the table top stands on the table (z snapped), in [m].
TABLE_SNAP_M = 0.02
#: Slack on the durations the gripper needs (closing, opening), in [s].
TIME_SLACK_S = 0.1

#: Where a point sits on an object, by name: height above its bottom as a fraction of its height.
AT_NAMES = {"bottom": 0.0, "centre": 0.5, "center": 0.5, "top": 1.0}
#: Length units of the mapping file and their factor to metres.
LENGTH_UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0}


class MappingError(TPInferError, ValueError):
    """The mapping file is malformed: the message names the key and what to write."""


class RecordingError(TPInferError, ValueError):
    """A recording misses what the task needs: the message names the file, the demonstration and what to add."""


class EventDetectionError(RecordingError):
    """An event time cannot be detected from the tracks: give it in the mapping (``events.NAME``)."""


# --------------------------------------------------------------------------- the mapping file
@dataclass(frozen=True)
class PoseSource:
    """Where a point or a pose comes from in a take: a rigid body, three markers and/or one marker.

    Three markers are an origin, a point on the +x axis and a point in the xy
    plane (on the +y side); one marker gives a position only. When several
    are given, the first the take has is used, in that order (so one mapping
    serves a session's Motive CSV export, with rigid bodies, and its C3D
    export, with markers only).
    """

    rigid_body: str | None = None
    markers: tuple[str, str, str] | None = None
    marker: str | None = None

    def __post_init__(self) -> None:
        if self.rigid_body is None and self.markers is None and self.marker is None:
            raise MappingError("give a rigid_body, markers (three) or a marker")
        if self.markers is not None:
            if len(self.markers) != 3 or len(set(self.markers)) != 3:
                raise MappingError(f"markers must name three different markers (origin, +x, xy plane), "
                                   f"got {list(self.markers)}")
            object.__setattr__(self, "markers", tuple(str(m) for m in self.markers))

    def resolve(self, take: MocapTake) -> tuple[str, Any] | None:
        """``("rigid_body", name)``, ``("markers", names)`` or ``("marker", name)``: the first the take has."""
        if self.rigid_body is not None and self.rigid_body in take.rigid_bodies:
            return ("rigid_body", self.rigid_body)
        if self.markers is not None and all(m in take.markers for m in self.markers):
            return ("markers", self.markers)
        if self.marker is not None and self.marker in take.markers:
            return ("marker", self.marker)
        return None

    def describe(self) -> str:
        """``rigid body 'x' / markers 'a', 'b', 'c' / marker 'x'`` (what is given)."""
        out = [] if self.rigid_body is None else [f"rigid body {self.rigid_body!r}"]
        if self.markers is not None:
            out.append("markers " + ", ".join(repr(m) for m in self.markers))
        if self.marker is not None:
            out.append(f"marker {self.marker!r}")
        return " or ".join(out)


@dataclass(frozen=True)
class ObjectMap:
    """An object of the task's scene in the take.

    Args:
        name: the object's name in the task's scene (``cup_h``).
        source: its rigid body, three markers or marker.
        at: where the tracked point sits on the object: ``"bottom"``, ``"centre"``,
            ``"top"`` or a height above the object's bottom along its axis, in [m].
        yaw: the object's yaw in the world, in [rad], for a single marker (no orientation).
    """

    name: str
    source: PoseSource
    at: str | float = "centre"
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.at, str):
            if self.at not in AT_NAMES:
                raise MappingError(f"objects.{self.name}.at: {self.at!r} is not one of "
                                   f"{', '.join(AT_NAMES)} or a height in [m]")
        elif not (isinstance(self.at, int | float) and math.isfinite(self.at)):
            raise MappingError(f"objects.{self.name}.at: expected bottom, centre, top or a height in [m], "
                               f"got {self.at!r}")

    def height_of_point(self, kind: str) -> float:
        """Height of the tracked point above the object's bottom, in [m] (from ``GEOMETRY[kind]``)."""
        if isinstance(self.at, str):
            return AT_NAMES[self.at] * GEOMETRY[kind].height
        return float(self.at)


@dataclass(frozen=True)
class DemoEntry:
    """One demonstration in a file: its time range and labels, all times in the file's time [s].

    Args:
        file: the take file, relative to the mapping file's folder (or absolute).
        time: (start, end) of the demonstration, in [s].
        position: setup number (1-based; 0 for a user setup).
        demo: demonstration number in its position (1-based).
        human_time, robot_time: optional (start, end) of the human's and the robot's parts;
            by default where the hand's marker is tracked inside ``time``.
        events: optional event times ``{name: t}`` [s] (overriding the event rule).
    """

    file: str
    time: tuple[float, float]
    position: int
    demo: int
    human_time: tuple[float, float] | None = None
    robot_time: tuple[float, float] | None = None
    events: Mapping[str, float] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``position P demo K``."""
        return f"position {self.position} demo {self.demo}"


@dataclass(frozen=True)
class RecordingMapping:
    """A mapping file, typed (see ``docs/recordings.md``).

    Args:
        task: the task's name.
        human, robot: the marker or rigid body of the human's and the robot's tracked point.
        frames: ``{frame name: PoseSource}`` (rigid bodies or three markers); ``human`` and
            ``robot`` are the seats.
        objects: ``{object name: ObjectMap}``.
        demos: the demonstrations.
        units: ``"mm"``, ``"cm"``, ``"m"`` or None (Motive: its Length Units; C3D: POINT:UNITS).
        up: the files' up axis, ``"y"`` or ``"z"``.
        world: maps the take's (Z-up, metre) coordinates to the testbed world.
        max_gap_s: longest marker gap interpolated, in [s].
        source: the mapping file (for messages; relative ``file`` entries resolve from its folder).
    """

    task: str
    human: str
    robot: str
    frames: Mapping[str, PoseSource]
    objects: Mapping[str, ObjectMap]
    demos: tuple[DemoEntry, ...]
    units: str | None = None
    up: str = "y"
    world: Frame = field(default_factory=lambda: Frame.identity(3))
    max_gap_s: float = 0.1
    source: str = "mapping"

    def __post_init__(self) -> None:
        if self.units is not None and self.units not in LENGTH_UNITS:
            raise MappingError(f"{self.source}: units = {self.units!r}; write units = \"mm\", \"cm\" or \"m\"")
        if self.up not in ("y", "z"):
            raise MappingError(f"{self.source}: up = {self.up!r}; write up = \"y\" (Motive's default) or \"z\"")
        if not (math.isfinite(self.max_gap_s) and self.max_gap_s >= 0):
            raise MappingError(f"{self.source}: max_gap_s must be a time >= 0 in [s], got {self.max_gap_s!r}")
        for seat in ("human", "robot"):
            if seat not in self.frames:
                raise MappingError(f"{self.source}: frames.{seat} is missing; map the {seat} seat's rigid body "
                                   f"(frames.{seat} = {{ rigid_body = \"...\" }}) or three markers")
        if not self.demos:
            raise MappingError(f"{self.source}: no demonstrations; add [[demos]] entries (file, time, position, demo)")
        keys = [(d.position, d.demo) for d in self.demos]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise MappingError(f"{self.source}: demos: (position, demo) {dup} appear more than once; "
                               "number each demonstration once")

    def demos_of(self, path: str | Path) -> list[DemoEntry]:
        """The demonstrations whose ``file`` is ``path`` (same resolved path, else the same file name)."""
        p = Path(path)
        base = Path(self.source).parent
        same = [d for d in self.demos if _same_file(base / d.file, p)]
        return same or [d for d in self.demos if Path(d.file).name == p.name]


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


class _Keys:
    """Reads one table of the mapping: typed values, and one error per unknown or wrong key."""

    def __init__(self, table: Any, where: str, allowed: Sequence[str], src: str) -> None:
        if not isinstance(table, Mapping):
            raise MappingError(f"{src}: {where or 'the file'} must be a table, got {type(table).__name__}")
        unknown = sorted(set(table) - set(allowed))
        if unknown:
            raise MappingError(f"{src}: unknown key {_key(where, unknown[0])!r}; "
                               f"{where or 'the top level'} takes {', '.join(allowed)}")
        self.t, self.where, self.src = table, where, src

    def fail(self, key: str, what: str) -> MappingError:
        return MappingError(f"{self.src}: key {_key(self.where, key)!r}: {what}")

    def str(self, key: str, default: Any = ..., *, what: str = "a name") -> Any:
        if key not in self.t:
            if default is ...:
                raise self.fail(key, f"missing; write {key} = \"...\" ({what})")
            return default
        val = self.t[key]
        if not isinstance(val, str) or not val:
            raise self.fail(key, f"expected a non-empty string ({what}), got {val!r}")
        return val

    def num(self, key: str, default: Any = ..., *, what: str = "a number") -> Any:
        if key not in self.t:
            if default is ...:
                raise self.fail(key, f"missing; write {key} = <{what}>")
            return default
        val = self.t[key]
        if isinstance(val, bool) or not isinstance(val, int | float) or not math.isfinite(val):
            raise self.fail(key, f"expected {what}, got {val!r}")
        return float(val)

    def int(self, key: str, *, low: int) -> int:
        val = self.t.get(key)
        if isinstance(val, bool) or not isinstance(val, int) or val < low:
            raise self.fail(key, f"expected an integer >= {low}, got {val!r}" if key in self.t else
                            f"missing; write {key} = <an integer >= {low}>")
        return int(val)

    def span(self, key: str, default: Any = ...) -> Any:
        if key not in self.t and default is not ...:
            return default
        val = self.t.get(key)
        ok = (isinstance(val, list | tuple) and len(val) == 2
              and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in val))
        if not ok or val[1] <= val[0]:
            raise self.fail(key, f"expected [start, end] in seconds with start < end, got {val!r}"
                            if key in self.t else "missing; write time = [start, end] in seconds")
        return (float(val[0]), float(val[1]))


def _key(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _pose_source(table: Any, where: str, src: str, *, marker_ok: bool) -> PoseSource:
    allowed = ("rigid_body", "markers", "marker") if marker_ok else ("rigid_body", "markers")
    extra = ("at", "yaw_deg") if marker_ok else ()
    k = _Keys(table, where, allowed + extra, src)
    markers = k.t.get("markers")
    if markers is not None and not (isinstance(markers, list) and all(isinstance(m, str) for m in markers)):
        raise k.fail("markers", f"expected three marker names [origin, +x, xy plane], got {markers!r}")
    try:
        return PoseSource(rigid_body=k.str("rigid_body", None), marker=k.str("marker", None) if marker_ok else None,
                          markers=None if markers is None else tuple(markers))
    except MappingError as exc:
        hint = "rigid_body = \"...\", markers = [origin, +x, xy plane]" + (" or marker = \"...\"" if marker_ok else "")
        raise MappingError(f"{src}: {where}: {exc}; write {hint}") from None


def _object_map(name: str, table: Any, src: str) -> ObjectMap:
    where = f"objects.{name}"
    source = _pose_source(table, where, src, marker_ok=True)
    k = _Keys(table, where, ("rigid_body", "markers", "marker", "at", "yaw_deg"), src)
    at = k.t.get("at", "centre")
    if isinstance(at, bool) or not isinstance(at, str | int | float):
        raise k.fail("at", f"expected bottom, centre, top or a height in [m], got {at!r}")
    try:
        return ObjectMap(name, source, at if isinstance(at, str) else float(at),
                         math.radians(k.num("yaw_deg", 0.0, what="a yaw in degrees")))
    except MappingError as exc:
        raise MappingError(f"{src}: {exc}") from None


def _demo_entry(i: int, table: Any, src: str) -> DemoEntry:
    where = f"demos[{i}]"
    k = _Keys(table, where, ("file", "time", "position", "demo", "human_time", "robot_time", "events"), src)
    events = k.t.get("events", {})
    ev = _Keys(events, f"{where}.events", list(events) if isinstance(events, Mapping) else [], src)
    return DemoEntry(file=k.str("file", what="the take file, .csv or .c3d"), time=k.span("time"),
                     position=k.int("position", low=0), demo=k.int("demo", low=1),
                     human_time=k.span("human_time", None), robot_time=k.span("robot_time", None),
                     events={name: ev.num(name, what="a time in seconds") for name in events})


def _world(table: Any, src: str) -> Frame:
    k = _Keys(table, "world", ("origin", "yaw_deg", "A", "b"), src)
    try:
        if "A" in k.t or "b" in k.t:
            if "origin" in k.t or "yaw_deg" in k.t:
                raise k.fail("A", "give either A and b, or origin and yaw_deg")
            return Frame(np.asarray(k.t.get("A", np.eye(3)), dtype=float), np.asarray(k.t.get("b", [0, 0, 0]),
                                                                                      dtype=float))
        return Frame.from_yaw(math.radians(k.num("yaw_deg", 0.0, what="degrees")),
                              np.asarray(k.t.get("origin", [0.0, 0.0, 0.0]), dtype=float))
    except MappingError:
        raise
    except (TPInferError, ValueError, TypeError) as exc:
        raise MappingError(f"{src}: world: {exc}; write origin = [x, y, z] (m) and yaw_deg, or A (3x3) "
                           "and b (3)") from None


def mapping_from_dict(d: Mapping[str, Any], source: str = "mapping") -> RecordingMapping:
    """A :class:`RecordingMapping` from the parsed file (``source`` names it in messages).

    Raises:
        MappingError: an unknown key, a missing or wrong value (the message names the key).
    """
    top = ("task", "units", "up", "max_gap_s", "world", "hands", "frames", "objects", "demos")
    k = _Keys(d, "", top, source)
    hands = _Keys(k.t.get("hands", {}), "hands", ("human", "robot"), source)
    frames = _Keys(k.t.get("frames", {}), "frames", list(k.t.get("frames", {}) or {}), source)
    objects = _Keys(k.t.get("objects", {}), "objects", list(k.t.get("objects", {}) or {}), source)
    demos = k.t.get("demos", [])
    if not isinstance(demos, list):
        raise k.fail("demos", "expected a list of demonstrations ([[demos]] tables)")
    return RecordingMapping(
        task=k.str("task", what="the task's name"),
        human=hands.str("human", what="the human hand's marker or rigid body"),
        robot=hands.str("robot", what="the robot-demonstration hand's marker or rigid body"),
        frames={n: _pose_source(v, f"frames.{n}", source, marker_ok=False) for n, v in frames.t.items()},
        objects={n: _object_map(n, v, source) for n, v in objects.t.items()},
        demos=tuple(_demo_entry(i, t, source) for i, t in enumerate(demos)),
        units=k.str("units", None, what="mm, cm or m"), up=k.str("up", "y", what="y or z"),
        world=_world(k.t.get("world", {}), source), max_gap_s=k.num("max_gap_s", 0.1, what="seconds"),
        source=source,
    )


def load_mapping(path: str | Path) -> RecordingMapping:
    """Read a mapping file: TOML (``.toml``, stdlib ``tomllib``) or JSON (``.json``).

    Raises:
        MappingError: not readable, not TOML/JSON, or a bad key (see :func:`mapping_from_dict`).
    """
    p = Path(path)
    if p.suffix.lower() not in (".toml", ".json"):
        raise MappingError(f"--mapping {str(p)!r}: give a .toml or .json mapping file (docs/recordings.md)")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MappingError(f"--mapping {str(p)!r}: cannot read ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise MappingError(f"{p}: not valid {p.suffix[1:].upper()} ({exc})") from None
    return mapping_from_dict(data, str(p))


# --------------------------------------------------------------------------- typed recordings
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

    def start_point(self) -> np.ndarray:
        """(3,) mean over the first :data:`POSE_WINDOW_S`, in [m]."""
        return self.mean_over(self.start, self.start + POSE_WINDOW_S)

    def end_point(self) -> np.ndarray:
        """(3,) mean over the last :data:`POSE_WINDOW_S`, in [m]."""
        return self.mean_over(self.end - POSE_WINDOW_S, self.end)

    def speed(self) -> np.ndarray:
        """(K,) speed [m/s] over windows of :data:`SPEED_WINDOW_S` before and after each sample (see module)."""
        dt = float(np.median(np.diff(self.times)))
        n = max(int(round(SPEED_WINDOW_S / dt)), 1)
        p = np.pad(self.points, ((n, n), (0, 0)), mode="edge")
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

    def __post_init__(self) -> None:
        for name in ("human", "robot"):
            if not isinstance(getattr(self, name), Track):
                raise RecordingError(f"Recording.{name} must be a Track")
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
        from dataclasses import replace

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
        self.mask = (take.times >= t0 - 1e-9) & (take.times <= t1 + 1e-9)
        if self.mask.sum() < 2:
            raise RecordingError(f"{self.where}: time = [{t0}, {t1}] s holds fewer than 2 frames of the file "
                                 f"(it spans {take.times[0]:.3f} to {take.times[-1]:.3f} s); fix demos.time")
        self.times = take.times[self.mask] - t0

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
        return Track(t, p[:, :3], _orthonormal(p[:, 3:].reshape(-1, 3, 3)))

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


def _orthonormal(R: np.ndarray) -> np.ndarray:
    """The nearest rotations to (K, 3, 3) matrices (interpolated rotations drift off orthogonality)."""
    u, _, vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= d[:, None]
    return u @ vt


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
    up0 = tr.rot[0].T @ np.array([0.0, 0.0, 1.0])  # the body's up axis, from its start (standing upright)
    return Track(tr.times, tr.points - h * (tr.rot @ up0), tr.rot)


def build_recording(take: MocapTake, mapping: RecordingMapping, entry: DemoEntry, spec: RecordingSpec,
                    source: str) -> Recording:
    """One demonstration of a take as a :class:`Recording` (events from the mapping, else detected).

    Raises:
        RecordingError: a hand, frame or object is missing, occluded for too long or for the whole
            demonstration; an event that cannot be detected (:class:`EventDetectionError`).
    """
    take = _world_take(take, mapping.world)
    cut = _Cutter(take, entry, mapping, source)
    human = cut.track(mapping.human, "the human hand", entry.human_time)
    robot = cut.track(mapping.robot, "the robot-demonstration hand", entry.robot_time)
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
    rec = Recording(source=str(source), task=spec.task, position=entry.position, demo=entry.demo,
                    start_s=entry.time[0], human=human, robot=robot, frames=frames, objects=objects,
                    oriented=oriented)
    return attach_events(rec, spec, entry)


# --------------------------------------------------------------------------- the event rule
def lift_off(track: Track, what: str, events: Sequence[str], where: str) -> float:
    """Time [s] the object of ``track`` starts moving away from its start (the rule in the module docstring).

    Raises:
        EventDetectionError: it never leaves its start by more than :data:`LEAVE_DIST_M` (``events`` are
            the ones to give in the mapping instead).
    """
    far = np.flatnonzero(np.linalg.norm(track.points - track.start_point(), axis=1) > LEAVE_DIST_M)
    if far.size == 0:
        give = " and ".join(f"events.{e}" for e in events)
        raise EventDetectionError(f"{where}: {what} never leaves its start position by more than "
                                  f"{100 * LEAVE_DIST_M:g} cm, so {events[0]} cannot be detected; give {give} "
                                  "(s, in the file's time) in the mapping, or check the object's marker")
    slow = np.flatnonzero(track.speed()[: far[0] + 1] <= MOVE_SPEED)
    return float(track.times[slow[-1] if slow.size else 0])


def rest_start_before(hand: Track, t: float) -> float:
    """Start [s] of the hand's rest (speed <= :data:`REST_SPEED`) that ends at time ``t``.

    The rest may end up to :data:`SPEED_WINDOW_S` before ``t`` (marker noise at
    the lift-off); ``t`` itself when the hand did not rest.
    """
    v = hand.speed()
    j = int(np.clip(np.searchsorted(hand.times, t, side="right") - 1, 0, hand.times.size - 1))
    i = j
    while i > 0 and v[i] > REST_SPEED and hand.times[i] > t - SPEED_WINDOW_S:
        i -= 1
    if v[i] > REST_SPEED:
        return float(t)
    while i > 0 and v[i - 1] <= REST_SPEED:
        i -= 1
    return float(min(hand.times[i], t))


def rest_middle(hand: Track, t: float) -> float:
    """Middle [s] of the hand's rest around time ``t`` (``t`` if it moves): where the robot places or grasps."""
    v = hand.speed()
    j = int(np.clip(np.searchsorted(hand.times, t), 0, hand.times.size - 1))
    if v[j] > REST_SPEED:
        return float(t)
    a = b = j
    while a > 0 and v[a - 1] <= REST_SPEED:
        a -= 1
    while b + 1 < v.size and v[b + 1] <= REST_SPEED:
        b += 1
    return float(0.5 * (hand.times[a] + hand.times[b]))


def rest_for_good(track: Track, after: float, what: str, event: str, where: str) -> float:
    """Time [s] after ``after`` from which the object stays at rest (speed <= :data:`REST_SPEED`) to the end.

    Raises:
        EventDetectionError: it does not rest for :data:`REST_DWELL_S` before the track ends.
    """
    v = track.speed()
    fast = np.flatnonzero((v > REST_SPEED) & (track.times >= after))
    i = fast[-1] + 1 if fast.size else int(np.searchsorted(track.times, after))
    if i >= track.times.size or track.end - track.times[i] < REST_DWELL_S:
        raise EventDetectionError(f"{where}: {what} does not come to rest for {REST_DWELL_S} s before the "
                                  f"demonstration ends, so {event} cannot be detected; give events.{event} (s, in "
                                  "the file's time) in the mapping, or extend the demonstration's time range")
    return float(track.times[i])


def touch_down(tool: Track, surface_z: float, what: str, where: str) -> float:
    """First time [s] the tool's point is within :data:`TOUCH_M` of a surface at height ``surface_z`` [m].

    Raises:
        EventDetectionError: it never comes that close.
    """
    near = np.flatnonzero(tool.points[:, 2] <= surface_z + TOUCH_M)
    if near.size == 0:
        raise EventDetectionError(f"{where}: the robot's tool point never comes within {1000 * TOUCH_M:g} mm of "
                                  f"the {what} (top at z = {surface_z:.3f} m; lowest {tool.points[:, 2].min():.3f} m), "
                                  "so robot_write cannot be detected; give events.robot_write in the mapping, or "
                                  "check the robot hand's point (the pen tip) and the world transform")
    return float(tool.times[near[0]])


def tilt_angles(track: Track, times: np.ndarray) -> np.ndarray:
    """(len(times),) tilt [rad] of an object from the vertical: its up axis (as at its start) against world z."""
    up0 = track.rot[0].T @ np.array([0.0, 0.0, 1.0])
    cos = np.clip((track.rot @ up0)[:, 2], -1.0, 1.0)
    return np.interp(times, track.times, np.arccos(cos))


class _EventBook:
    """Event times [s]: the mapping's when given, else detected once (lazily, so a given time skips its rule)."""

    def __init__(self, given: Mapping[str, float]) -> None:
        self.given = dict(given)
        self.times: dict[str, float] = {}
        self.origin: dict[str, str] = {}

    def get(self, name: str, detect) -> float:
        if name not in self.times:
            if name in self.given:
                self.times[name], self.origin[name] = float(self.given[name]), "mapping"
            else:
                self.times[name], self.origin[name] = float(detect()), "detected"
        return self.times[name]

    def public(self) -> tuple[dict[str, float], dict[str, str]]:
        keep = [k for k in self.times if not k.startswith("_")]
        return {k: self.times[k] for k in keep}, {k: self.origin[k] for k in keep}


def _object_events(book: _EventBook, rec: Recording, obj: str, hand: Track, grasp: str, lift: str | None,
                   release: str | None) -> None:
    """Grasp (the hand's rest before the lift-off), lift-off and release (rest for good) of one object."""
    track, what = rec.objects[obj], f"object {obj!r}"
    needs = [grasp, *(e for e in (lift, release) if e)]
    lift_key = lift or f"_{obj}_lift"
    t_lift = lambda: book.get(lift_key, lambda: lift_off(track, what, needs, rec.where))  # noqa: E731
    book.get(grasp, lambda: rest_start_before(hand, t_lift()))
    if lift:
        t_lift()
    if release:
        book.get(release, lambda: rest_for_good(track, t_lift(), what, release, rec.where))


def attach_events(rec: Recording, spec: RecordingSpec, entry: DemoEntry) -> Recording:
    """``rec`` with the task's events: the mapping's times (file time) where given, else the event rule's.

    Raises:
        MappingError: the mapping names an event the task does not have.
        EventDetectionError: an event that cannot be detected.
    """
    names = spec.event_names()
    unknown = sorted(set(entry.events) - set(names))
    if unknown:
        raise MappingError(f"{rec.where}: events.{unknown[0]}: {spec.task} has no event {unknown[0]!r}; "
                           f"its events are {', '.join(names) or 'none'}")
    book = _EventBook({k: v - entry.time[0] for k, v in entry.events.items()})
    for obj, g, r in spec.carry_events():
        _object_events(book, rec, obj, rec.human, g, None, r)
    if spec.robot_object is not None:
        _object_events(book, rec, spec.robot_object, rec.robot, "robot_grasp", "robot_lift",
                       "robot_release" if spec.robot_releases else None)
    if spec.touch_object is not None:
        surface = _start_bottom(rec, spec.touch_object)[2] + GEOMETRY[spec.object(spec.touch_object).kind].height
        book.get("robot_write", lambda: touch_down(rec.robot, surface, spec.touch_object, rec.where))
    return rec.with_events(*book.public())


# --------------------------------------------------------------------------- from a recording to a demonstration
def _snap(p: np.ndarray) -> np.ndarray:
    """A bottom-centre position with z put on the table top when within :data:`TABLE_SNAP_M` of it, in [m]."""
    q = np.array(p, dtype=np.float64)
    if abs(q[2] - TABLE_TOP_Z) <= TABLE_SNAP_M:
        q[2] = TABLE_TOP_Z
    return q


def _start_bottom(rec: Recording, name: str) -> np.ndarray:
    return _snap(rec.objects[name].start_point())


def _start_yaw(track: Track) -> float:
    m = track.times <= track.start + POSE_WINDOW_S + 1e-9
    R = track.rot[m].mean(axis=0)
    return float(np.arctan2(R[1, 0], R[0, 0]))


def event_fractions(spec: RecordingSpec, rec: Recording) -> dict[str, float]:
    """The events as fractions: ``human_*`` of the human movement, ``robot_*`` of the robot movement.

    Raises:
        RecordingError: an event outside its movement (beyond :data:`TIME_SLACK_S`), a release before its grasp.
    """
    out = {}
    for name, t in rec.events.items():
        part, who = (rec.human, "human") if name.startswith("human_") else (rec.robot, "robot")
        if not part.start - TIME_SLACK_S <= t <= part.end + TIME_SLACK_S:
            raise RecordingError(f"{rec.where}: {name} at t = {t + rec.start_s:.2f} s lies outside the {who} "
                                 f"movement ({part.start + rec.start_s:.2f} to {part.end + rec.start_s:.2f} s, file "
                                 f"time); fix events.{name} or demos.{who}_time in the mapping")
        out[name] = float(np.clip((t - part.start) / (part.end - part.start), 0.0, 1.0))
    pairs = [(g, r) for _, g, r in spec.carry_events()] + [("robot_grasp", "robot_lift"), ("robot_lift",
                                                                                          "robot_release")]
    for a, b in pairs:
        if a in out and b in out and not out[a] < out[b]:
            raise RecordingError(f"{rec.where}: {b} ({rec.events[b] + rec.start_s:.2f} s) does not come after {a} "
                                 f"({rec.events[a] + rec.start_s:.2f} s); fix events.{a} / events.{b} in the mapping")
    return out


def check_durations(spec: RecordingSpec, rec: Recording) -> None:
    """The robot part must leave the gripper its time and last long enough after the task point.

    Raises:
        RecordingError: the robot rests shorter than the gripper needs to close before it lifts, or the
            demonstration ends too soon after the task point (``spec.min_after_task_point_s``).
    """
    ev = rec.events
    if spec.robot_object is not None:
        held = ev["robot_lift"] - ev["robot_grasp"]
        if held < GRIPPER_CLOSE_S - TIME_SLACK_S:
            raise RecordingError(f"{rec.where}: the robot hand holds still at {spec.robot_object!r} for only "
                                 f"{held:.2f} s before lifting it; the gripper needs {GRIPPER_CLOSE_S} s to close: "
                                 "record a longer pause, or give events.robot_grasp earlier in the mapping")
    need = spec.min_after_task_point_s
    left = rec.robot.end - ev[spec.task_point_event]
    if left < need - TIME_SLACK_S:
        raise RecordingError(f"{rec.where}: the demonstration is shorter than {spec.task} needs: the robot movement "
                             f"ends {left:.2f} s after {spec.task_point_event} but needs {need:.2f} s after it; "
                             "extend demos.time (or demos.robot_time) to the end of the robot's movement")


def _task_frames(spec: RecordingSpec, rec: Recording, setup, placements: Mapping[str, Sequence[float]]
                 ) -> dict[str, Frame]:
    """Seats from the setup (table-top origins), the mapped task frames, and the frames at objects' placements."""
    frames = {"human": setup.human_frame, "robot": setup.robot_frame}
    frames.update({n: f for n, f in rec.frames.items() if n not in frames})
    for name, obj in spec.object_frames:
        if "object" not in frames:
            raise RecordingError(f"{rec.where}: frame {name!r} takes the object frame's orientation; map frames.object")
        frames[name] = Frame(frames["object"].A, np.asarray(placements[obj], dtype=np.float64))
    return frames


def _setup(rec: Recording):
    """A :class:`scenarios.setups.Setup` whose seat frames are the recorded seats (position and yaw)."""
    from scenarios.layout.setups import Setup

    hf, rf = rec.frames["human"], rec.frames["robot"]
    return Setup(f"{Path(rec.source).name} position {rec.position}", human_xy=(float(hf.b[0]), float(hf.b[1])),
                 human_yaw=hf.yaw(), robot_xy=(float(rf.b[0]), float(rf.b[1])), robot_yaw=rf.yaw())


def _pose_extras(spec: RecordingSpec, rec: Recording, steps: int) -> dict[str, Any]:
    """``tilt`` (per human step, [rad]) and ``pour_target`` ([m]) of a pouring task, else None."""
    out: dict[str, Any] = {"tilt": None, "pour_target": None}
    if spec.tilt_object is not None:
        obj = spec.tilt_object
        if obj not in rec.oriented:
            raise RecordingError(f"{rec.where}: {spec.task} replays the {obj}'s tilt, but objects.{obj} is a single "
                                 f"marker; map objects.{obj} as a rigid_body or three markers (origin, +x, xy plane)")
        out["tilt"] = tilt_angles(rec.objects[obj], np.linspace(rec.human.start, rec.human.end, steps))
    if spec.pour_target_object is not None:
        obj = spec.pour_target_object
        out["pour_target"] = _start_bottom(rec, obj) + np.array([0.0, 0.0, 0.5 * GEOMETRY[spec.object(obj).kind]
                                                                 .height])
    return out


def _robot_parts(spec: RecordingSpec, fr: Mapping[str, float], steps: int) -> dict[str, Any]:
    """Gripper schedule, task point, shift window and held offset of the robot part."""
    from scenarios.generator.variability import gripper_schedule, step_of
    from scenarios.layout.setups import CupGeometry, held_offset

    if spec.robot_object is None:
        grip, offset = np.zeros(steps), (0.0, 0.0, 0.0)
    else:
        grip = gripper_schedule(fr["robot_grasp"], fr.get("robot_release") if spec.robot_releases else None, steps)
        g = GEOMETRY[spec.object(spec.robot_object).kind]
        offset = held_offset(CupGeometry(g.radius_bottom, g.height)) if spec.site == "held" else (0.0, 0.0, 0.0)
    window = tuple(0.0 if e == "start" else 1.0 if e == "end" else fr[e] for e in spec.shift_events)
    return {"gripper": grip, "held_offset": offset, "shift_window": window,
            "task_point": step_of(fr["_task_point"], steps)}


def demonstration_from_recording(spec: RecordingSpec, rec: Recording, steps: int = DEFAULT_STEPS) -> Demonstration:
    """A replayable demonstration of ``rec``: trajectories on ``steps`` normalised steps and its task instance.

    Raises:
        RecordingError: an event outside its movement, a robot part too short for the task, or an
            instance that does not validate (the message names the file and the demonstration).
    """
    from scenarios.layout.instance import CarrySpan, InstanceError, TaskInstance
    from sim.types import ObjectSpec

    check_durations(spec, rec)
    fr = event_fractions(spec, rec)
    tp = rest_middle(rec.robot, rec.events[spec.task_point_event])
    fr["_task_point"] = (tp - rec.robot.start) / (rec.robot.end - rec.robot.start)
    setup = _setup(rec)
    placements = {o.name: _snap(rec.objects[o.name].end_point()) for o in spec.objects}
    objects = tuple(ObjectSpec(o.name, o.kind, tuple(_start_bottom(rec, o.name)), _start_yaw(rec.objects[o.name]),
                               o.inverted, o.fixed) for o in spec.objects)
    frames = _task_frames(spec, rec, setup, placements)
    for name, obj in spec.start_frames:
        frames[name] = Frame(setup.robot_frame.A, np.asarray(_start_bottom(rec, obj), dtype=np.float64))
    robot_parts = _robot_parts(spec, fr, steps)
    human = rec.human.sample(np.linspace(rec.human.start, rec.human.end, steps))
    robot = rec.robot.sample(np.linspace(rec.robot.start, rec.robot.end, steps))
    try:
        inst = TaskInstance(
            task=spec.task, position=rec.position, demo=rec.demo, setup=setup, frames=frames, objects=objects,
            carries=tuple(CarrySpan(o, fr[g], fr[r]) for o, g, r in spec.carry_events()), placements=placements,
            events={k: v for k, v in fr.items() if not k.startswith("_")},
            human_duration=rec.human.end - rec.human.start, robot_duration=rec.robot.end - rec.robot.start,
            task_point=robot_parts["task_point"], shift_window=robot_parts["shift_window"], site=spec.site,
            held_offset=robot_parts["held_offset"], success_params=("object",) if "object" in frames else (),
            style={"recorded": Path(rec.source).name}, **_pose_extras(spec, rec, steps))
    except InstanceError as exc:
        raise RecordingError(f"{rec.where}: {exc}") from None
    meta = {"instance": inst, "task": spec.task, "position": rec.position, "demo": rec.demo,
            "source": Path(rec.source).name, "event_origin": dict(rec.event_origin)}
    return Demonstration(human, robot, dict(frames), robot_parts["gripper"], inst.human_duration, meta)


# --------------------------------------------------------------------------- files
def check_take_file(path: str | Path) -> Path:
    """``path`` as a Path if it is an existing ``.csv`` or ``.c3d`` file.

    Raises:
        RecordingError: a file of another type, or one that does not exist.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".c3d"):
        raise RecordingError(f"{str(p)!r}: a file of type {suffix or '(none)'!r} cannot be imported; give Motive "
                             "CSV exports (.csv) or C3D files (.c3d)")
    if not p.is_file():
        raise RecordingError(f"{str(p)!r}: no such file")
    return p


def read_take(path: str | Path, mapping: RecordingMapping) -> MocapTake:
    """A Motive CSV (``.csv``) or C3D (``.c3d``) file as a take, in the mapping's units and axes.

    Raises:
        RecordingError: a file of another type, or one that does not exist.
        MappingError: the mapping's units contradict a Motive file's Length Units.
        tpinfer.DataFileError: the file is not a readable take of its type.
    """
    from scenarios.data.c3d import read_c3d
    from scenarios.data.motive import read_motive_csv

    p = check_take_file(path)
    if p.suffix.lower() == ".c3d":
        return read_c3d(p, up=mapping.up, units=mapping.units)
    take = read_motive_csv(p, up=mapping.up)
    header = take.info.get("Length Units", "Meters").lower()
    if mapping.units is not None and MOTIVE_UNITS.get(header) != LENGTH_UNITS[mapping.units]:
        raise MappingError(f"{mapping.source}: units = {mapping.units!r} but {p.name!r} says Length Units = "
                           f"{take.info.get('Length Units')!r}; remove units from the mapping (a Motive CSV "
                           "states its own) or export the take in those units")
    return take


def import_recordings(task, files: Sequence[str | Path], mapping: RecordingMapping) -> list[Demonstration]:
    """The demonstrations of ``files`` (by the mapping's ``[[demos]]`` entries), replayable by ``task``.

    Returns them sorted by (position, demo).

    Raises:
        MappingError: the mapping is for another task, or names no demonstration of a file.
        RecordingError: a file or a demonstration lacks what the task needs (the message says what to add).
    """
    if getattr(task, "recording", None) is None:
        raise RecordingError(f"task {task.name!r} cannot import recordings: it declares no recording spec "
                             "(ViaPointTask.recording, a scenarios.recordings.RecordingSpec)")
    if mapping.task != task.name:
        raise MappingError(f"{mapping.source}: task = {mapping.task!r}, but the command imports {task.name!r}; "
                           "import with the mapping's task or fix task in the mapping")
    if not files:
        raise RecordingError("no recording files given; name the Motive CSV or C3D files to import")
    spec = task.recording_spec()
    demos = []
    for f in files:
        check_take_file(f)
        entries = mapping.demos_of(f)
        if not entries:
            raise MappingError(f"{mapping.source}: no [[demos]] entry has file = {Path(f).name!r}; add one "
                               "(file, time, position, demo) for each demonstration in it")
        take = read_take(f, mapping)
        demos += [task.from_recording(build_recording(take, mapping, e, spec, str(f))) for e in entries]
    return sorted(demos, key=lambda d: (d.meta["position"], d.meta["demo"]))


__all__ = [
    "DemoEntry", "EventDetectionError", "LEAVE_DIST_M", "MOVE_SPEED", "MappingError", "ObjectMap", "POSE_WINDOW_S",
    "PoseSource", "REST_DWELL_S", "REST_SPEED", "RecordedObject", "Recording", "RecordingError", "RecordingMapping",
    "RecordingSpec", "SPEED_WINDOW_S", "TABLE_SNAP_M", "TOUCH_M", "Track", "attach_events", "build_recording",
    "check_durations", "check_take_file", "demonstration_from_recording", "event_fractions", "frame_from_markers",
    "import_recordings", "lift_off", "load_mapping", "mapping_from_dict", "read_take", "rest_for_good",
    "rest_middle", "rest_start_before", "tilt_angles", "touch_down",
]
