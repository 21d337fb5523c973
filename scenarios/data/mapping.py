"""The mapping file: which marker or rigid body of a take is what (``docs/recordings.md``).

:func:`load_mapping` reads a mapping file (TOML, read with the standard
library's ``tomllib``, or JSON with the same structure) into a typed
:class:`RecordingMapping`: the task, the hand markers, the seat and task
frames (:class:`PoseSource`), the scene's objects (:class:`ObjectMap`), units,
up axis, the world transform and the demonstrations (:class:`DemoEntry`: file,
time range, position, demo number, optional part times and event times).
A bad mapping raises :class:`MappingError` naming the key and what to write.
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

from scenarios.data.motive import MocapTake
from sim.constants import GEOMETRY
from tpinfer import Frame, TPInferError

#: Where a point sits on an object, by name: height above its bottom as a fraction of its height.
AT_NAMES = {"bottom": 0.0, "centre": 0.5, "center": 0.5, "top": 1.0}
#: Length units of the mapping file and their factor to metres.
LENGTH_UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0}


class MappingError(TPInferError, ValueError):
    """The mapping file is malformed: the message names the key and what to write."""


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
        human_elbow: the human's elbow marker, or None: with one, the replayed arm points at it
            (``sim.human_body``) instead of the two-link solution from the hand.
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
    human_elbow: str | None = None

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
    hands = _Keys(k.t.get("hands", {}), "hands", ("human", "robot", "human_elbow"), source)
    frames = _Keys(k.t.get("frames", {}), "frames", list(k.t.get("frames", {}) or {}), source)
    objects = _Keys(k.t.get("objects", {}), "objects", list(k.t.get("objects", {}) or {}), source)
    demos = k.t.get("demos", [])
    if not isinstance(demos, list):
        raise k.fail("demos", "expected a list of demonstrations ([[demos]] tables)")
    return RecordingMapping(
        task=k.str("task", what="the task's name"),
        human=hands.str("human", what="the human hand's marker or rigid body"),
        robot=hands.str("robot", what="the robot-demonstration hand's marker or rigid body"),
        human_elbow=hands.str("human_elbow", None, what="the human's elbow marker"),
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


__all__ = ["AT_NAMES", "DemoEntry", "LENGTH_UNITS", "MappingError", "ObjectMap", "PoseSource", "RecordingMapping",
           "load_mapping", "mapping_from_dict"]
