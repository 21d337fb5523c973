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

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.data.c3d import C3D_UNITS, read_c3d
from scenarios.data.events import attach_events, check_durations, event_fractions, rest_middle, tilt_angles
from scenarios.data.mapping import AT_NAMES, LENGTH_UNITS, DemoEntry, MappingError, RecordingMapping, load_mapping
from scenarios.data.motive import UNITS as MOTIVE_UNITS
from scenarios.data.motive import Y_UP_TO_Z_UP, MocapTake, read_motive_csv
from scenarios.data.take import (
    TABLE_SNAP_M,
    Recording,
    RecordingError,
    RecordingSpec,
    Track,
    cut_recording,
    snap_to_table,
    start_bottom,
)
from scenarios.generator.variability import gripper_schedule, step_of
from scenarios.layout.feasibility import UnreachableSetupError, check_on_table
from scenarios.layout.instance import CarrySpan, InstanceError, TaskInstance
from scenarios.layout.setups import CupGeometry, Setup, held_offset
from sim.constants import GEOMETRY, TABLE_HALF_XY, TABLE_SIZE, TABLE_TOP_Z
from sim.types import ObjectSpec
from tpinfer import DEFAULT_STEPS, Demonstration, Frame

#: The seats' origins lie on the table top: at most this far above or below it, in [m].
SEAT_Z_TOL_M = 0.10
#: A seat's origin (on the table's edge) lies at most this far outside the table top, in [m].
SEAT_OFF_TABLE_M = 0.05
#: The two seats of one table lie at least this far apart, in [m] ...
SEAT_MIN_APART_M = 0.20
#: ... and at most this far (the table's diagonal, and twice :data:`SEAT_OFF_TABLE_M`), in [m].
SEAT_MAX_APART_M = math.hypot(*TABLE_SIZE) + 2 * SEAT_OFF_TABLE_M
#: Objects start and are placed at least this far inside the table's edges, in [m]: the generator's
#: margin (the default of :func:`scenarios.layout.feasibility.check_on_table`, which decides).
TABLE_MARGIN_M = 0.04
#: What to check when the scene is not where the table is.
WORLD_HINT = "check [world] in the mapping (origin in [m], the sign of yaw_deg, units)"


def build_recording(take: MocapTake, mapping: RecordingMapping, entry: DemoEntry, spec: RecordingSpec,
                    source: str) -> Recording:
    """One demonstration of a take as a :class:`~scenarios.data.take.Recording` (events from the mapping,
    else detected), checked at the door (:func:`check_scene`) before its events are.

    Raises:
        RecordingError: a hand, frame or object is missing, occluded for too long or for the whole
            demonstration; a scene that is not on the table (:func:`check_scene`); an event that cannot
            be detected (:class:`~scenarios.data.events.EventDetectionError`).
    """
    rec = cut_recording(take, mapping, entry, spec, source)
    check_scene(rec, spec, mapping, take)
    return attach_events(rec, spec, entry)


# --------------------------------------------------------------------------- the door: is the scene on the table?
def check_scene(rec: Recording, spec: RecordingSpec, mapping: RecordingMapping, take: MocapTake) -> None:
    """The recorded scene must be a table top in metres, Z up, on the testbed's 1.4 x 0.7 m table.

    In this order (the first says the likely cause of the later ones):

    1. the seats' origins lie on the table top (within :data:`SEAT_Z_TOL_M` of z = 0.75 m) and
       :data:`SEAT_MIN_APART_M` to :data:`SEAT_MAX_APART_M` apart (:func:`check_units_and_axes`);
    2. every object starts standing on the table top (its bottom within
       :data:`~scenarios.data.take.TABLE_SNAP_M`; :func:`check_objects_stand`);
    3. every object's start and placement lies on the table with the generator's margin, and the
       seats on its edges (:func:`check_on_the_table`).

    Raises:
        RecordingError: the first check that fails, naming the seat or object, how far off it is
            and what in the mapping to check.
    """
    check_units_and_axes(rec, mapping, take)
    check_objects_stand(rec, spec, mapping)
    check_on_the_table(rec, spec)


def _seats(rec: Recording) -> np.ndarray:
    """(2, 3) world origins of the human's and the robot's seat frames, in [m]."""
    return np.stack([np.asarray(rec.frames["human"].b, dtype=np.float64),
                     np.asarray(rec.frames["robot"].b, dtype=np.float64)])


def _seats_level_and_apart(p: np.ndarray) -> bool:
    d = float(np.linalg.norm(p[0, :2] - p[1, :2]))
    return abs(p[0, 2] - p[1, 2]) <= SEAT_Z_TOL_M and SEAT_MIN_APART_M <= d <= SEAT_MAX_APART_M


def _seats_fit(p: np.ndarray) -> bool:
    return _seats_level_and_apart(p) and bool(np.all(np.abs(p[:, 2] - TABLE_TOP_Z) <= SEAT_Z_TOL_M))


def _describe_seats(p: np.ndarray) -> str:
    return (f"z = {p[0, 2]:.3f} and {p[1, 2]:.3f} m, {np.linalg.norm(p[0, :2] - p[1, :2]):.3f} m apart")


def take_units(take: MocapTake) -> tuple[float, str, bool]:
    """(factor to metres, the file's name for its units, whether it is a C3D file) of a take as it was read."""
    if take.info.get("format") == "C3D":
        name = take.info.get("units", "")
        return C3D_UNITS.get(name.strip().lower(), 1.0), name, True
    name = take.info.get("Length Units", "Meters")
    return MOTIVE_UNITS.get(name.lower(), 1.0), name, False


def check_units_and_axes(rec: Recording, mapping: RecordingMapping, take: MocapTake) -> None:
    """The seats must lie on the table top (z = 0.75 m) and at a table's distance apart.

    Otherwise the message names the likely cause: the units (the seats would fit read in other
    units), the up axis (they would fit with the other ``up``), both, or the z of ``[world]``
    origin (they are level and apart as on a table, at another height).

    Raises:
        RecordingError: the seats do not lie as on a table.
    """
    seats = _seats(rec)
    if _seats_fit(seats):
        return
    raise RecordingError(f"{rec.where}: the scene is not a table top: the seats' origins lie at "
                         f"{_describe_seats(seats)}, but on the testbed's {TABLE_SIZE[0]} x {TABLE_SIZE[1]} m table "
                         f"they lie at z = {TABLE_TOP_Z} m (+-{SEAT_Z_TOL_M:g}), {SEAT_MIN_APART_M:.2f}-"
                         f"{SEAT_MAX_APART_M:.2f} m apart; {_likely_cause(seats, mapping, take)}")


def _likely_cause(seats: np.ndarray, mapping: RecordingMapping, take: MocapTake) -> str:
    """What in the mapping would put the seats on the table: the units, the up axis, both, or [world] z."""
    world = mapping.world
    q = world.inverse().apply(seats)  # the seats as read from the file (Z up, metres), before [world]
    f_used, used, is_c3d = take_units(take)
    swap = Y_UP_TO_Z_UP if mapping.up == "z" else Y_UP_TO_Z_UP.T  # as read with up -> as with the other up
    other = "y" if mapping.up == "z" else "z"
    tries = [((u, None), f / f_used * q) for u, f in LENGTH_UNITS.items() if not math.isclose(f, f_used)]
    tries.append(((None, other), q @ swap.T))
    tries += [((u, other), f / f_used * q @ swap.T) for u, f in LENGTH_UNITS.items() if not math.isclose(f, f_used)]
    for (units, up), qq in tries:
        p = world.apply(qq)
        if _seats_fit(p):
            return _cause(units, up, used, is_c3d, p, take.info.get("point_units", ""))
    if _seats_level_and_apart(seats):
        dz = TABLE_TOP_Z - float(seats[:, 2].mean())
        return (f"likely cause: the z of [world] origin: the seats are level and apart as on a table but {abs(dz):.3f}"
                f" m {'below' if dz > 0 else 'above'} its top; add {dz:+.3f} to the z of [world] origin (the "
                f"testbed's origin is on the floor under the table, its top at z = {TABLE_TOP_Z} m)")
    return (f"check units, up and [world] in the mapping (the testbed's table top is at z = {TABLE_TOP_Z} m, its "
            "origin on the floor under the table's centre, z up)")


def _cause(units: str | None, up: str | None, used: str, is_c3d: bool, p: np.ndarray, point_units: str) -> str:
    what = " and ".join(x for x in ("the units" if units else "", "the up axis" if up else "") if x)
    how = ", ".join(x for x in (f'read in "{units}" (not {used!r})' if units else "",
                                f'with up = "{up}"' if up else "") if x)
    fix = []
    if up:
        fix.append(f'write up = "{up}" in the mapping')
    if units and is_c3d:
        fix.append(f'write units = "{units}" in the mapping (the file\'s POINT:UNITS say {point_units!r})')
    elif units:
        fix.append(f"export the take again: its Length Units say {used!r}, its numbers are in {units}")
    return f"likely cause: {what}: {how}, the seats would lie at {_describe_seats(p)}; {' and '.join(fix)}"


def check_objects_stand(rec: Recording, spec: RecordingSpec, mapping: RecordingMapping | None = None) -> None:
    """Every object starts standing on the table top: its bottom within :data:`TABLE_SNAP_M` of z = 0.75 m.

    Raises:
        RecordingError: an object's bottom is off the table top (the message says by how much and, when
            another ``at`` of its mapping would put it there, which).
    """
    for o in spec.objects:
        z = float(rec.objects[o.name].start_point()[2])
        dz = z - TABLE_TOP_Z
        if abs(dz) <= TABLE_SNAP_M:
            continue
        hint = f"check objects.{o.name}.at (where its marker sits on it: bottom, centre, top or a height in [m])"
        om = None if mapping is None else mapping.objects.get(o.name)
        if om is not None:
            h, height = om.height_of_point(o.kind), GEOMETRY[o.kind].height
            fits = [a for a, f in AT_NAMES.items() if a != "center" and abs(z + h - f * height - TABLE_TOP_Z)
                    <= TABLE_SNAP_M and not math.isclose(f * height, h)]
            if fits:
                hint = f'at = "{fits[0]}" would stand it on the table: check objects.{o.name}.at'
        raise RecordingError(f"{rec.where}: object {o.name!r} starts with its bottom at z = {z:.3f} m, {abs(dz):.3f} m "
                             f"{'above' if dz > 0 else 'below'} the table top (z = {TABLE_TOP_Z} m; an object starts "
                             f"standing on it, within {TABLE_SNAP_M} m): {hint}, and the z of [world] origin")


def _how_far_off(p: np.ndarray) -> float:
    """How far the world point's (x, y) lies outside the table top, in [m] (0 on it)."""
    return math.hypot(max(abs(float(p[0])) - TABLE_HALF_XY[0], 0.0), max(abs(float(p[1])) - TABLE_HALF_XY[1], 0.0))


def check_on_the_table(rec: Recording, spec: RecordingSpec) -> None:
    """Every object's start and placement on the table with the generator's margin (:data:`TABLE_MARGIN_M`,
    :func:`scenarios.layout.feasibility.check_on_table`), and the seats on its edges (:data:`SEAT_OFF_TABLE_M`).

    Raises:
        RecordingError: naming the first object or seat off the table, how far off it is, how many more are,
            and to check ``[world]``.
    """
    setup = _setup(rec)
    off = []
    for o in spec.objects:
        for when, p in (("start", rec.objects[o.name].start_point()), ("placement", rec.objects[o.name].end_point())):
            try:
                check_on_table(p, f"object {o.name!r}", setup, margin=TABLE_MARGIN_M)
            except UnreachableSetupError:
                past = _how_far_off(p)
                inside = min(TABLE_HALF_XY[0] - abs(float(p[0])), TABLE_HALF_XY[1] - abs(float(p[1])))
                how = f"{past:.3f} m past the edge" if past > 0 else f"only {inside:.3f} m inside the edge"
                off.append((f"the {when} of object {o.name!r}", p, how))
    for name, p in zip(("human", "robot"), _seats(rec), strict=True):
        if _how_far_off(p) > SEAT_OFF_TABLE_M:
            off.append((f"the {name} seat's origin", p, f"{_how_far_off(p):.3f} m past the edge"))
    if off:
        what, p, how = off[0]
        more = f" ({len(off) - 1} more point(s) of the scene are off it too)" if len(off) > 1 else ""
        raise RecordingError(f"{rec.where}: {what} at ({p[0]:.3f}, {p[1]:.3f}) m is {how} of the testbed's "
                             f"{TABLE_SIZE[0]} x {TABLE_SIZE[1]} m table (centred on the world origin; objects stand "
                             f"at least {TABLE_MARGIN_M} m inside its edges, as the generator keeps them, the seats "
                             f"on its edges, at most {SEAT_OFF_TABLE_M} m outside){more}; {WORLD_HINT}")


def _start_yaw(track: Track) -> float:
    """Yaw [rad] of an object's robust mean orientation at rest at its start (:meth:`Track.start_rotation`)."""
    R = track.start_rotation()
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
    check_on_the_table(rec, spec)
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
    if rec.human_elbow is not None:  # the recorded elbow on the human's steps (sim.human_body points the arm at it)
        meta["human_elbow"] = rec.human_elbow.sample(np.linspace(rec.human.start, rec.human.end, steps))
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
__all__ = ["SEAT_MAX_APART_M", "SEAT_MIN_APART_M", "SEAT_OFF_TABLE_M", "SEAT_Z_TOL_M", "TABLE_MARGIN_M",
           "build_recording", "check_objects_stand", "check_on_the_table", "check_scene", "check_take_file",
           "check_units_and_axes", "demonstration_from_recording", "import_recordings", "load_mapping", "read_take",
           "take_units"]
