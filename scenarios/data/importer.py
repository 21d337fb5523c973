"""The import: take files to recordings to replayable demonstrations (``tpinfer-sim import``).

A motion-capture take (Motive CSV, :func:`scenarios.data.motive.read_motive_csv`,
or C3D, :func:`scenarios.data.c3d.read_c3d`) becomes demonstrations a task can
replay physically in three steps:

1. :func:`scenarios.data.mapping.load_mapping` reads the mapping file into a
   :class:`~scenarios.data.mapping.RecordingMapping`.
2. :func:`build_recording` cuts one demonstration out of a take into a typed
   :class:`~scenarios.data.take.Recording` (:func:`scenarios.data.take.cut_recording`)
   and attaches its events (:func:`scenarios.data.events.attach_events`: the
   mapping's times, else the event rule).
3. ``task.from_recording(rec)`` (``ViaPointTask.from_recording``, which calls
   :func:`demonstration_from_recording` with the task's
   :class:`~scenarios.data.take.RecordingSpec`) builds the
   :class:`scenarios.layout.instance.TaskInstance` and the replayable
   :class:`tpinfer.Demonstration` (T = 200).

:func:`import_recordings` runs all three for a list of files;
``tpinfer-sim import`` writes the result with :func:`scenarios.data.npz.save_demos`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.data.c3d import read_c3d
from scenarios.data.events import attach_events, check_durations, event_fractions, rest_middle, tilt_angles
from scenarios.data.mapping import LENGTH_UNITS, DemoEntry, MappingError, RecordingMapping, load_mapping
from scenarios.data.motive import UNITS as MOTIVE_UNITS
from scenarios.data.motive import MocapTake, read_motive_csv
from scenarios.data.take import (
    POSE_WINDOW_S,
    Recording,
    RecordingError,
    RecordingSpec,
    Track,
    cut_recording,
    snap_to_table,
    start_bottom,
)
from scenarios.generator.variability import gripper_schedule, step_of
from scenarios.layout.instance import CarrySpan, InstanceError, TaskInstance
from scenarios.layout.setups import CupGeometry, Setup, held_offset
from sim.constants import GEOMETRY
from sim.types import ObjectSpec
from tpinfer import DEFAULT_STEPS, Demonstration, Frame


def build_recording(take: MocapTake, mapping: RecordingMapping, entry: DemoEntry, spec: RecordingSpec,
                    source: str) -> Recording:
    """One demonstration of a take as a :class:`~scenarios.data.take.Recording` (events from the mapping,
    else detected).

    Raises:
        RecordingError: a hand, frame or object is missing, occluded for too long or for the whole
            demonstration; an event that cannot be detected (:class:`~scenarios.data.events.EventDetectionError`).
    """
    return attach_events(cut_recording(take, mapping, entry, spec, source), spec, entry)


def _start_yaw(track: Track) -> float:
    m = track.times <= track.start + POSE_WINDOW_S + 1e-9
    R = track.rot[m].mean(axis=0)
    return float(np.arctan2(R[1, 0], R[0, 0]))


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
    """A :class:`scenarios.layout.setups.Setup` whose seat frames are the recorded seats (position and yaw)."""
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
        out["pour_target"] = start_bottom(rec, obj) + np.array([0.0, 0.0, 0.5 * GEOMETRY[spec.object(obj).kind]
                                                                 .height])
    return out


def _robot_parts(spec: RecordingSpec, fr: Mapping[str, float], steps: int) -> dict[str, Any]:
    """Gripper schedule, task point, shift window and held offset of the robot part."""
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
    check_durations(spec, rec)
    fr = event_fractions(spec, rec)
    tp = rest_middle(rec.robot, rec.events[spec.task_point_event])
    fr["_task_point"] = (tp - rec.robot.start) / (rec.robot.end - rec.robot.start)
    setup = _setup(rec)
    placements = {o.name: snap_to_table(rec.objects[o.name].end_point()) for o in spec.objects}
    objects = tuple(ObjectSpec(o.name, o.kind, tuple(start_bottom(rec, o.name)), _start_yaw(rec.objects[o.name]),
                               o.inverted, o.fixed) for o in spec.objects)
    frames = _task_frames(spec, rec, setup, placements)
    for name, obj in spec.start_frames:
        frames[name] = Frame(setup.robot_frame.A, np.asarray(start_bottom(rec, obj), dtype=np.float64))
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
                             "(ViaPointTask.recording, a scenarios.data.RecordingSpec)")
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


#: ``load_mapping`` is re-exported: ``tpinfer-sim import`` needs it and :func:`import_recordings` from one place.
__all__ = ["build_recording", "check_take_file", "demonstration_from_recording", "import_recordings", "load_mapping",
           "read_take"]
