"""The task instance: a typed, validated description of one demonstration's world.

A :class:`TaskInstance` is what a task file produces for each demonstration
and what the simulator side consumes (through the task's hooks): the setup
(seat frames), each object's start pose, the task frames, the human's carries
and event times, the durations, the robot plan's tracked site, the task point
of the error metric, the validity shift's window and the names of the task
parameters that success depends on. It is built once, validated when built
(a wrong value raises :class:`InstanceError` naming the field), frozen, and
serialisable: :meth:`TaskInstance.to_dict` / :meth:`TaskInstance.from_dict`
round-trip it through JSON (the npz data file stores one per demonstration,
under :data:`SCHEMA`).

A demonstration carries its instance in ``demo.meta["instance"]``;
:func:`instance_of` returns it (and converts the meta of data files written
before the instance existed, format ``tpinfer-demos/1``).

Event times are fractions: ``human_*`` events of the human movement, ``robot_*``
events of the robot movement (``robot_grasp`` = the gripper closes,
``robot_release`` = it opens); carries are fractions of the human movement.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

import numpy as np

from scenarios.layout.setups import Setup
from sim.constants import OBJECT_KINDS
from sim.types import ObjectSpec
from tpinfer import Demonstration, Frame, TPInferError

#: Schema of :meth:`TaskInstance.to_dict` (stored in data files beside each demonstration).
SCHEMA = "tpinfer-instance/1"
#: Sites a robot plan may track (``sim.types.RobotPlan.site``).
SITES = ("held", "pinch", "tool")


class InstanceError(TPInferError, ValueError):
    """A task instance is malformed: a missing or wrong field (the message names it and what to fix)."""


def _vec(value: Any, n: int, where: str) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InstanceError(f"{where}: expected {n} numbers, got {value!r}") from None
    if arr.shape != (n,) or not np.isfinite(arr).all():
        raise InstanceError(f"{where}: expected {n} finite numbers, got {value!r}")
    return tuple(float(v) for v in arr)


def _fraction(value: Any, where: str) -> float:
    f = _vec(value, 1, where)[0]
    if not -1e-9 <= f <= 1.0 + 1e-9:
        raise InstanceError(f"{where}: a fraction of the movement must lie in [0, 1], got {f}")
    return f


def _positive(value: Any, where: str) -> float:
    f = _vec(value, 1, where)[0]
    if f <= 0:
        raise InstanceError(f"{where}: must be a positive number of seconds, got {f}")
    return f


def _object(o: Any) -> ObjectSpec:
    """A validated copy of an object's start pose (``sim.types.ObjectSpec``: name, kind, pos, yaw, inverted, fixed)."""
    if not isinstance(o, ObjectSpec):
        raise InstanceError("objects: expected sim.types.ObjectSpec items (name, kind, pos, yaw, inverted, fixed)")
    where = f"object {o.name!r}"
    if not isinstance(o.name, str) or not o.name:
        raise InstanceError(f"objects: every object needs a non-empty name, got {o.name!r}")
    if o.kind not in OBJECT_KINDS:
        raise InstanceError(f"{where}.kind: {o.kind!r} is not one of {', '.join(OBJECT_KINDS)}")
    return ObjectSpec(o.name, o.kind, _vec(o.pos, 3, f"{where}.pos"), _vec(o.yaw, 1, f"{where}.yaw")[0],
                      bool(o.inverted), bool(o.fixed))


@dataclass(frozen=True)
class CarrySpan:
    """The human carries object ``obj`` from ``grasp`` to ``release`` (fractions of the human movement)."""

    obj: str
    grasp: float
    release: float

    def __post_init__(self) -> None:
        where = f"carry of {self.obj!r}"
        g = _fraction(self.grasp, f"{where}.grasp")
        r = _fraction(self.release, f"{where}.release")
        if r < g:
            raise InstanceError(f"{where}: release ({r}) comes before grasp ({g})")
        object.__setattr__(self, "grasp", g)
        object.__setattr__(self, "release", r)


def _as_map(value: Mapping, where: str) -> dict:
    if not isinstance(value, Mapping):
        raise InstanceError(f"{where}: expected a mapping, got {type(value).__name__}")
    return dict(value)


@dataclass(frozen=True, eq=False)
class TaskInstance:
    """One demonstration's world, typed (see the module docstring).

    Attributes:
        task: the task's name.
        position: setup number, 1-based (0 for a user's setup).
        demo: demonstration number in its position, 1-based.
        setup: the table layout (seat frames, robot base).
        frames: the task frames ``{name: Frame}`` (``"human"``, ``"robot"``, ``"object"``, ...).
        objects: the free objects and their start poses (:class:`sim.types.ObjectSpec`: name, kind,
            bottom-centre position [m], yaw [rad], inverted, fixed; validated here).
        carries: the objects the human carries, with grasp / release fractions.
        placements: ``{name: (x, y, z)}`` bottom centre where each object ends up, world [m].
        events: ``{name: fraction}`` of the human (``human_*``) or robot (``robot_*``) movement.
        human_duration: real duration of the human movement, in [s].
        robot_duration: real duration of the robot movement, in [s].
        task_point: step index (of the T normalised steps) of the error metric's task point.
        shift_window: ``(a0, a1, b0, b1)`` fractions of the robot movement over which the
            validity shift blends in and out (:func:`scenarios.recording.smooth_window`).
        site: the tracked site of the robot plan (:data:`SITES`).
        held_offset: world offset from the tracked point (a held cup's centre) to the grasp site, in [m].
        success_params: names of the task frames whose values the task's success depends on.
        tilt: per-step tilt of the carried object, in [rad] (Drink's pouring), or None.
        pour_target: world point the human pours toward, in [m], or None.
        style: this demonstration's draw of the human variability (diagnostics).
    """

    task: str
    position: int
    demo: int
    setup: Setup
    frames: Mapping[str, Frame]
    objects: tuple[ObjectSpec, ...]
    carries: tuple[CarrySpan, ...]
    placements: Mapping[str, tuple[float, float, float]]
    events: Mapping[str, float]
    human_duration: float
    robot_duration: float
    task_point: int
    shift_window: tuple[float, float, float, float]
    site: str = "held"
    held_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    success_params: tuple[str, ...] = ("object",)
    tilt: tuple[float, ...] | None = None
    pour_target: tuple[float, float, float] | None = None
    style: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        put = lambda name, val: object.__setattr__(self, name, val)  # noqa: E731  (frozen dataclass)
        for name in ("position", "demo", "task_point"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int | np.integer) or int(val) < 0:
                raise InstanceError(f"task instance: {name} must be a non-negative integer, got {val!r}")
            put(name, int(val))
        if not isinstance(self.task, str) or not self.task:
            raise InstanceError(f"task instance: task must be a task name, got {self.task!r}")
        if not isinstance(self.setup, Setup):
            raise InstanceError("task instance: setup must be a scenarios.setups.Setup, "
                                f"got {type(self.setup).__name__}")
        self._check_frames(put)
        self._check_objects(put)
        put("placements", _as_map({str(k): _vec(v, 3, f"placements[{k!r}]")
                                       for k, v in _as_map(self.placements, "placements").items()}, "placements"))
        put("events", _as_map({str(k): _fraction(v, f"events[{k!r}]")
                                   for k, v in _as_map(self.events, "events").items()}, "events"))
        put("human_duration", _positive(self.human_duration, "human_duration"))
        put("robot_duration", _positive(self.robot_duration, "robot_duration"))
        put("shift_window", tuple(_fraction(v, "shift_window") for v in _vec(self.shift_window, 4, "shift_window")))
        if self.site not in SITES:
            raise InstanceError(f"task instance: site {self.site!r} is not one of {', '.join(SITES)}")
        put("held_offset", _vec(self.held_offset, 3, "held_offset"))
        if self.tilt is not None:
            put("tilt", _vec(self.tilt, np.size(self.tilt), "tilt"))
        if self.pour_target is not None:
            put("pour_target", _vec(self.pour_target, 3, "pour_target"))
        put("style", _as_map(self.style, "style"))

    def _check_frames(self, put) -> None:
        frames = _as_map(self.frames, "frames")
        for name, fr in frames.items():
            if not isinstance(fr, Frame):
                raise InstanceError(f"frames[{name!r}]: expected a tpinfer.Frame, got {type(fr).__name__}")
        put("frames", frames)
        params = tuple(str(p) for p in self.success_params)
        missing = [p for p in params if p not in frames]
        if missing:
            raise InstanceError(f"success_params {missing} are not among the frames ({', '.join(frames)}); "
                                "name the frames whose values the task's success depends on")
        put("success_params", params)

    def _check_objects(self, put) -> None:
        objs = tuple(_object(o) for o in self.objects)
        names = [o.name for o in objs]
        if len(set(names)) != len(names):
            raise InstanceError(f"objects: names must be unique, got {names}")
        put("objects", objs)
        carries = tuple(self.carries)
        for c in carries:
            if not isinstance(c, CarrySpan):
                raise InstanceError("carries: expected CarrySpan items (obj, grasp, release)")
            if c.obj not in names:
                raise InstanceError(f"carries: the human carries {c.obj!r}, which is not among the objects {names}")
        put("carries", carries)

    def __eq__(self, other: object) -> bool:
        """Equal when every field is (frames compared by value, through :meth:`to_dict`)."""
        return isinstance(other, TaskInstance) and self.to_dict() == other.to_dict()

    __hash__ = None  # mutable-by-value contents (frames, mappings): not hashable

    # ------------------------------------------------------------------ derived
    def replace(self, **changes: Any) -> TaskInstance:
        """A copy with ``changes`` (validated again)."""
        return replace(self, **changes)

    def object(self, name: str) -> ObjectSpec:
        """The object ``name``, or :class:`InstanceError` listing the ones present."""
        for o in self.objects:
            if o.name == name:
                return o
        raise InstanceError(f"no object {name!r} in this instance; it has {', '.join(o.name for o in self.objects)}")

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (with ``"schema": SCHEMA``); :meth:`from_dict` reads it back."""
        out: dict[str, Any] = {"schema": SCHEMA}
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name == "setup":
                val = val.to_dict()
            elif f.name == "frames":
                val = {k: {"A": fr.A.tolist(), "b": fr.b.tolist()} for k, fr in val.items()}
            elif f.name == "objects":
                val = [{"name": o.name, "kind": o.kind, "pos": list(o.pos), "yaw": o.yaw, "inverted": o.inverted,
                        "fixed": o.fixed} for o in val]
            elif f.name == "carries":
                val = [{"obj": c.obj, "grasp": c.grasp, "release": c.release} for c in val]
            elif isinstance(val, Mapping):
                val = {k: (list(v) if isinstance(v, tuple) else v) for k, v in val.items()}
            elif isinstance(val, tuple):
                val = list(val)
            out[f.name] = val
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TaskInstance:
        """Inverse of :meth:`to_dict`; a missing or malformed field raises :class:`InstanceError`."""
        if not isinstance(d, Mapping):
            raise InstanceError(f"task instance: expected a JSON object, got {type(d).__name__}")
        schema = d.get("schema", SCHEMA)
        if schema != SCHEMA:
            raise InstanceError(f"task instance schema {schema!r} is not {SCHEMA!r}; "
                                "upgrade tpinfer-sim to read this file")
        required = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]
        missing = [k for k in required if k not in d]
        if missing:
            raise InstanceError(f"task instance lacks {', '.join(missing)}")
        kw = {f.name: d[f.name] for f in fields(cls) if f.name in d}
        try:
            kw["setup"] = Setup.from_dict(kw["setup"])
            kw["frames"] = {k: Frame(v["A"], v["b"]) for k, v in dict(kw["frames"]).items()}
            kw["objects"] = tuple(ObjectSpec(**o) for o in kw["objects"])
            kw["carries"] = tuple(CarrySpan(**c) for c in kw["carries"])
        except InstanceError:
            raise
        except (TypeError, KeyError, ValueError, TPInferError) as exc:
            raise InstanceError(f"task instance: malformed setup, frames, objects or carries ({exc})") from None
        for key in ("success_params",):
            if key in kw:
                kw[key] = tuple(kw[key])
        return cls(**kw)

    @classmethod
    def from_legacy_meta(cls, meta: Mapping[str, Any], demo: Demonstration) -> TaskInstance:
        """The instance of a demonstration whose meta holds the keys of format ``tpinfer-demos/1``."""
        need = ("task", "setup", "objects", "carries", "placements", "events", "robot_duration", "task_point",
                "shift_window")
        missing = [k for k in need if k not in meta]
        if missing:
            raise InstanceError(
                f"demonstration {meta.get('demo', '?')} has no task instance and its meta lacks "
                f"{', '.join(missing)}: replaying it needs each object's start pose and the event times "
                "(write the file with `tpinfer-sim demos` or scenarios.dataset.save_demos of generated demonstrations)"
            )
        return cls(
            task=str(meta["task"]), position=int(meta.get("position", 0)), demo=int(meta.get("demo", 1)),
            setup=Setup.from_dict(meta["setup"]), frames=dict(demo.frames),
            objects=tuple(ObjectSpec(o["name"], o["kind"], o["pos"], o.get("yaw", 0.0), o.get("inverted", False),
                                      o.get("fixed", False)) for o in meta["objects"]),
            carries=tuple(CarrySpan(c["obj"], c["grasp"], c["release"]) for c in meta["carries"]),
            placements=meta["placements"], events=meta["events"],
            human_duration=demo.duration if demo.duration else meta["robot_duration"],
            robot_duration=meta["robot_duration"], task_point=int(meta["task_point"]),
            shift_window=meta["shift_window"], site=str(meta.get("site", "held")),
            held_offset=meta.get("held_offset", (0.0, 0.0, 0.02)), tilt=meta.get("tilt"),
            pour_target=meta.get("pour_target"), style=meta.get("style", {}),
        )


def instance_of(demo: Demonstration) -> TaskInstance:
    """The task instance of a demonstration (``demo.meta["instance"]``), or :class:`InstanceError`.

    A demonstration read from a file of format ``tpinfer-demos/1`` carries the
    instance's fields as meta keys; they are converted (and validated) here.
    """
    inst = demo.meta.get("instance")
    if isinstance(inst, TaskInstance):
        return inst
    if isinstance(inst, Mapping):
        return TaskInstance.from_dict(inst)
    if inst is not None:
        raise InstanceError(f"demo.meta['instance'] must be a TaskInstance, got {type(inst).__name__}")
    return TaskInstance.from_legacy_meta(demo.meta, demo)


def robot_duration(demo: Demonstration) -> float:
    """Real duration of the robot's movement in [s]: the instance's, else ``meta["robot_duration"]``,
    else the demonstration's duration, else 1 s."""
    inst = demo.meta.get("instance")
    if isinstance(inst, TaskInstance):
        return inst.robot_duration
    d = demo.meta.get("robot_duration", demo.duration)
    val = float(d) if d else 1.0
    return val if math.isfinite(val) and val > 0 else 1.0


__all__: Sequence[str] = ("SCHEMA", "SITES", "CarrySpan", "InstanceError", "ObjectSpec", "TaskInstance",
                          "instance_of", "robot_duration")
