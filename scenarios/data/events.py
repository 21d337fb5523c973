"""The event rule: event times of a recording, from the mapping where given, else detected on the tracks.

Speeds are measured on a track as ``|mean(q over (t, t + w]) - mean(q over
[t - w, t))| / w`` with ``w = SPEED_WINDOW_S`` (0.1 s), where ``q`` is the
running median of the points over ``SPEED_MEDIAN_S`` (0.04 s, at least two
samples) each side (:meth:`scenarios.data.take.Track.speed`). The mean keeps
~1 mm marker noise at a few mm/s; the median keeps one noisy sample (the last
of a take, say) from reading as a movement.

* *lift-off* of an object (``*_lift``): the first sample farther than
  ``LEAVE_DIST_M`` (1 cm) from its start position (the robust mean of its rest
  at the start, :meth:`~scenarios.data.take.Track.start_point`), backed off to
  the last sample before it whose speed is at most ``MOVE_SPEED`` (0.03 m/s).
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
* Drink's bottle *tilt*: the angle between the bottle's axis (its up axis as it
  stands upright at rest at the start: the robust mean orientation of that rest)
  and the vertical, per step, from its orientation (a rigid body or three markers).

An event that cannot be detected (an object that never moves, never comes to
rest, a pen that never touches) raises :class:`EventDetectionError` saying
which ``events.NAME`` to give in the mapping. :func:`event_fractions` and
:func:`check_durations` check the events against the movements and the time
the gripper needs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from scenarios.data.mapping import DemoEntry, MappingError
from scenarios.data.take import (
    SPEED_WINDOW_S,
    Recording,
    RecordingError,
    RecordingSpec,
    Track,
    start_bottom,
)
from sim.constants import GEOMETRY, GRIPPER_CLOSE_S

#: An object has left its start when it is farther than this from its start position, in [m].
LEAVE_DIST_M = 0.01
#: Lift-off: backed off to the last sample at most this fast, in [m/s].
MOVE_SPEED = 0.03
#: At rest: at most this fast, in [m/s].
REST_SPEED = 0.03
#: Resting "for good" lasts at least this long, to the end of the demonstration, in [s].
REST_DWELL_S = 0.3
#: The pen touches down when its tip is within this of the paper's top, in [m].
TOUCH_M = 0.005
#: Slack on the durations the gripper needs (closing, opening), in [s].
TIME_SLACK_S = 0.1


class EventDetectionError(RecordingError):
    """An event time cannot be detected from the tracks: give it in the mapping (``events.NAME``)."""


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
    """(len(times),) tilt [rad] of an object from the vertical: its up axis (as it rests at its start,
    :meth:`~scenarios.data.take.Track.up_axis`) against world z."""
    cos = np.clip((track.rot @ track.up_axis())[:, 2], -1.0, 1.0)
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
    try:
        book.get(grasp, lambda: rest_start_before(hand, t_lift()))
        if lift:
            t_lift()
        if release:
            book.get(release, lambda: rest_for_good(track, t_lift(), what, release, rec.where))
    except EventDetectionError as exc:
        raise _track_ends_early(rec, obj, exc) from None


def _track_ends_early(rec: Recording, obj: str, exc: EventDetectionError) -> EventDetectionError:
    """``exc``, said after the cause when the object's track ends before the demonstration does (by more
    than :data:`REST_DWELL_S`): its marker was lost, so the events after it are not in the take."""
    end = rec.objects[obj].end + rec.start_s
    if rec.end_s is None or rec.end_s - end <= REST_DWELL_S:
        return exc
    text = str(exc)
    reason = text[len(rec.where) + 2:] if text.startswith(rec.where + ": ") else text
    return EventDetectionError(f"{rec.where}: the track of object {obj!r} ends at {end:.2f} s, {rec.end_s - end:.2f} s "
                               f"before the demonstration does ({rec.end_s:.2f} s): track its marker to the end of "
                               f"the demonstration (or give its events in the mapping); within its track, {reason}")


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
        surface = start_bottom(rec, spec.touch_object)[2] + GEOMETRY[spec.object(spec.touch_object).kind].height
        book.get("robot_write", lambda: touch_down(rec.robot, surface, spec.touch_object, rec.where))
    return rec.with_events(*book.public())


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



__all__ = ["LEAVE_DIST_M", "MOVE_SPEED", "REST_DWELL_S", "REST_SPEED", "SPEED_WINDOW_S",
           "TIME_SLACK_S", "TOUCH_M", "EventDetectionError", "attach_events", "check_durations", "event_fractions",
           "lift_off", "rest_for_good", "rest_middle", "rest_start_before", "tilt_angles", "touch_down"]
