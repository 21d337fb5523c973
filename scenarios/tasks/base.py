"""The task interface: what every thesis task (one file in this package) defines.

A task is a few hooks (after dm_control composer): its setups, how it
generates demonstrations from a seed, how a demonstration becomes a scene, a
human replay and a robot plan for :mod:`sim`, its task point for the error
metric and its physical success predicates, and the facts a method may know
of its frames (:mod:`scenarios.tasks.facts`). Register a task with
:func:`register`; :func:`scenarios.tasks.get_task` finds it by name.

This file is the contract between the task files and the evaluation code;
add hooks freely, rename only with care.

Demonstration conventions of the generated tasks (:class:`ViaPointTask`):

* ``demo.human`` and ``demo.robot`` are (200, 3) time-normalised; the human's
  movement lasts ``demo.duration`` [s], the robot's (which follows it, after
  the objects settled) ``instance.robot_duration`` [s]. Normalised step i
  of the robot is at ``i / 199 * robot_duration`` from the robot's start.
* ``demo.meta["instance"]`` is the demonstration's
  :class:`scenarios.instance.TaskInstance` (typed and validated: seats, object
  start poses, frames, carries, events, durations, task point, the tracked
  site, the parameters success depends on); ``demo.meta`` also holds the
  labels ``task``, ``position`` (1-based; 0 for a user setup) and ``demo``.
* After its recording ends the human replay withdraws the hand (0.8 s, up and
  back towards the human) so the hand leaves the workspace before the robot
  moves; that withdrawal is not part of ``demo.human``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from scenarios.data import RecordingError, demonstration_from_recording
from scenarios.generator.paths import MinJerkPath, Via
from scenarios.generator.toolkit import Variability, placements
from scenarios.generator.variability import shift_robot
from scenarios.layout.feasibility import check_reach
from scenarios.layout.instance import TaskInstance, instance_of
from scenarios.layout.setups import CUP, DEFAULT_SETUPS
from scenarios.tasks.facts import TaskFacts
from sim.types import Carry, HumanReplay, RobotPlan, SceneSpec
from tpinfer import Demonstration, NonFiniteError, ParameterError, ShapeError, TPInferError

#: A physical predicate: a function of the finished episode (``sim.episode.Episode``) -> bool.
Predicate = Callable[..., bool]

REGISTRY: dict[str, type[Task]] = {}


class UnknownTaskError(TPInferError, KeyError):
    """No task of that name is registered."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def register(cls: type[Task]) -> type[Task]:
    """Class decorator: make a task available to :func:`get_task` under ``cls.name``."""
    REGISTRY[cls.name] = cls
    return cls


class Task(ABC):
    """Base class of a thesis task.

    Class attributes:
        name: CLI name (``"cuppile"``).
        n_positions: number of setups (positions), numbered from 1.
        n_demos: demonstrations per position (9 in the thesis).
        facts: what a method may know of the demonstrations' frames (:class:`scenarios.tasks.facts.TaskFacts`:
            seats, objects, start frames, rigid parts, symmetries; which are known at prediction time).
            A task states facts only, never a method's setting.
    """

    name: str = ""
    n_positions: int = 5
    n_demos: int = 9
    facts: TaskFacts = TaskFacts.default()

    def __init__(self, **settings: Any) -> None:
        """A task, with class attributes overridden per instance (``Cuppile(n_demos=3, yaw_spread=0.0)``).

        Raises:
            ParameterError: a setting that the task does not have.
        """
        for key, val in settings.items():
            if key.startswith("_") or key == "name" or not hasattr(type(self), key) or callable(
                    getattr(type(self), key)):
                raise ParameterError(f"{type(self).__name__}: unknown setting {key!r}; settings are the task's "
                                     "class attributes (e.g. n_demos, yaw_spread)")
            setattr(self, key, val)
        if "setups" in settings:  # a user's layouts: the positions are theirs
            self.setups = tuple(settings["setups"])
            self.n_positions = len(self.setups)

    def settings(self) -> tuple[tuple[str, Any], ...]:
        """The settings this instance overrides, sorted ``((name, value), ...)`` (a cache key with the class)."""
        return tuple(sorted(vars(self).items()))

    @abstractmethod
    def generate(self, position: int, rng: np.random.Generator) -> list[Demonstration]:
        """The ``n_demos`` demonstrations of setup ``position`` (1-based), drawn from ``rng``."""

    @abstractmethod
    def scene(self, demo: Demonstration) -> SceneSpec:
        """The scene of a demonstration: robot seat and the objects' start poses."""

    @abstractmethod
    def human_replay(self, demo: Demonstration) -> HumanReplay:
        """The demonstration's human movement over its real duration."""

    @abstractmethod
    def robot_plan(self, robot: np.ndarray, gripper: np.ndarray, demo: Demonstration, duration: float) -> RobotPlan:
        """A (T, 3) robot trajectory and (T,) gripper schedule as a plan over ``duration`` [s] in ``demo``'s scene.

        ``duration`` is the plan's own (predicted from the training data, :mod:`scenarios.episode.plan`),
        never the test demonstration's: only the oracle plays a demonstration over its own duration.
        """

    @abstractmethod
    def task_point(self, demo: Demonstration) -> int:
        """Step index (of the T normalised steps) of the task point for the error metric."""

    @abstractmethod
    def predicates(self, demo: Demonstration) -> dict[str, Predicate]:
        """Physical success predicates ``{name: fn(episode) -> bool}``; success = all true."""


class ViaPointTask(Task):
    """A task whose demonstrations come from :mod:`scenarios.demos` (via-points in task frames).

    Subclasses set ``setups``, ``cup_radius``, ``tool`` and implement
    :meth:`make_demo` (one demonstration) and :meth:`predicates`; scene, human
    replay, robot plan, task point and the shifted oracle follow from the
    demonstration's ``meta`` (schema in the module docstring).

    Class attributes:
        setups: the default setups (positions 1..n_positions; ``n_positions = len(setups)``);
            the five of :data:`scenarios.setups.DEFAULT_SETUPS` unless a task sets its own.
        cup_radius: radius [m] used for the validity shift (1.5 radii); the solid cup's by default.
        tool: ``"pen"`` for a hand-mounted tool, else None.
        withdraw_s: duration of the replayed hand withdrawal after the recording, in [s].
        open_aperture: the controller's declared pre-shape of the open hand
            (``sim.types.RobotPlan.open_aperture``: clearance radius about the
            grasp axis, in [m]), the same for the oracle and every method; None
            opens the hand fully.
        held_clearance: the robot's held object's lowest point below the tracked
            point, in [m] (``sim.types.RobotPlan.held_clearance``: the controller
            keeps the held object above the table top), the same for the oracle
            and every method; None: no such guard.
    """

    setups: tuple = DEFAULT_SETUPS
    cup_radius: float = CUP.radius
    #: The human variability of the generated demonstrations (``scenarios.recording.Variability``;
    #: None: the defaults); ``eval --vary NAME=V,..`` sweeps one of its fields.
    variability = None
    tool: str | None = None
    withdraw_s: float = 0.8
    open_aperture: float | None = None
    held_clearance: float | None = None

    def __init_subclass__(cls, **kwargs) -> None:
        """``n_positions`` follows from ``setups`` (one source of truth); a contradicting one is a bug."""
        super().__init_subclass__(**kwargs)
        if not cls.setups:
            return
        if "n_positions" in cls.__dict__ and cls.n_positions != len(cls.setups):
            raise ParameterError(f"{cls.__name__}: n_positions = {cls.n_positions} but {len(cls.setups)} setups; "
                                 "drop n_positions (it follows from setups)")
        cls.n_positions = len(cls.setups)

    # -- generation -------------------------------------------------------
    def generate(self, position: int, rng: np.random.Generator, variability=None) -> list[Demonstration]:
        """The demonstrations of default setup ``position`` (1-based)."""
        if not isinstance(position, (int, np.integer)) or not 1 <= position <= len(self.setups):
            raise ParameterError(
                f"{self.name}: position {position!r} does not exist; choose 1..{len(self.setups)}"
            )
        return self.generate_setup(self.setups[position - 1], rng, position=int(position),
                                   variability=variability)

    def generate_setup(self, setup, rng: np.random.Generator, *, position: int = 0,
                       variability=None) -> list[Demonstration]:
        """The ``n_demos`` demonstrations of any :class:`scenarios.demos.Setup` (a user's table layout).

        Raises:
            scenarios.demos.UnreachableSetupError: a target is out of reach or off the table.
        """
        if not isinstance(rng, np.random.Generator):
            raise ParameterError(f"{self.name}: rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
                                 f"got {type(rng).__name__}")
        var = (self.variability or Variability()) if variability is None else variability
        places = self.draw_placements(setup, rng)
        demos = []
        for k, place in enumerate(places, start=1):
            d = self.make_demo(setup, place, k, rng, var)
            inst = instance_of(d).replace(task=self.name, position=int(position), demo=k, setup=setup)
            d.meta.update(instance=inst, task=self.name, position=int(position), demo=k)
            demos.append(d)
        return demos

    def draw_placements(self, setup, rng: np.random.Generator) -> list:
        """The object frames of the ``n_demos`` demonstrations (:func:`scenarios.demos.placements`)."""
        return placements(setup, rng, yaw_offset=self.yaw_offset, yaw_spread=self.yaw_spread,
                          count=self.n_demos)

    #: Object frame yaw relative to the human frame, and its spread, in [rad].
    yaw_offset: float = 0.0
    yaw_spread: float = 0.0

    @abstractmethod
    def make_demo(self, setup, placement, k: int, rng: np.random.Generator, var) -> Demonstration:
        """Demonstration ``k`` (1-based) of ``setup`` with object frame ``placement``."""

    # -- simulation -------------------------------------------------------
    def markers(self, demo: Demonstration) -> dict[str, np.ndarray]:
        """Reference polylines drawn into the scene (none by default)."""
        return {}

    def scene(self, demo: Demonstration) -> SceneSpec:
        inst = instance_of(demo)
        return SceneSpec(robot_base=inst.setup.robot_base, robot_yaw=float(inst.setup.robot_yaw), objects=inst.objects,
                         human_seat=inst.setup.human_seat, human_yaw=float(inst.setup.human_yaw), tool=self.tool,
                         markers=self.markers(demo))

    def human_replay(self, demo: Demonstration) -> HumanReplay:
        inst = instance_of(demo)
        dur = float(demo.duration)
        times = np.linspace(0.0, dur, demo.steps)
        points = demo.human
        tilt = None if inst.tilt is None else np.asarray(inst.tilt, dtype=np.float64)
        elbow = demo.meta.get("human_elbow")  # a recording's elbow marker (scenarios.data), else None
        elbow = None if elbow is None else np.asarray(elbow, dtype=np.float64).reshape(-1, 3)
        if self.withdraw_s > 0:
            tw, away = withdrawal(points[-1], inst.setup, self.withdraw_s)
            times = np.concatenate([times, dur + tw])
            points = np.vstack([points, away])
            if tilt is not None:
                tilt = np.concatenate([tilt, np.full(len(tw), tilt[-1])])
            if elbow is not None:  # not recorded during the withdrawal: the two-link elbow there
                elbow = np.vstack([elbow, np.full((len(tw), 3), np.nan)])
        carries = tuple(Carry(c.obj, c.grasp * dur, c.release * dur) for c in inst.carries)
        return HumanReplay(times=times, points=points, carries=carries, tilt=tilt, pour_target=inst.pour_target,
                           elbow=elbow)

    def robot_plan(self, robot: np.ndarray, gripper: np.ndarray, demo: Demonstration, duration: float) -> RobotPlan:
        robot = np.asarray(robot, dtype=np.float64)
        gripper = np.asarray(gripper, dtype=np.float64).reshape(-1)
        if robot.ndim != 2 or robot.shape[1] != 3 or robot.shape[0] < 2:
            raise ShapeError(f"{self.name}: robot trajectory must be a (T, 3) array with T >= 2, got {robot.shape}")
        if gripper.shape != (robot.shape[0],):
            raise ShapeError(f"{self.name}: gripper must have shape ({robot.shape[0]},), got {gripper.shape}")
        if not (np.isfinite(robot).all() and np.isfinite(gripper).all()):
            raise NonFiniteError(f"{self.name}: robot trajectory and gripper must be finite (no NaN/inf); "
                                 "check the method's prediction")
        duration = float(duration)
        if not (np.isfinite(duration) and duration > 0):
            raise NonFiniteError(f"{self.name}: the plan's duration must be a finite number of seconds > 0, got "
                                 f"{duration!r}")
        inst = instance_of(demo)
        times = np.linspace(0.0, duration, robot.shape[0])
        return RobotPlan(times=times, points=robot, gripper=np.clip(gripper, 0.0, 1.0), site=inst.site,
                         held_offset=inst.held_offset, open_aperture=self.open_aperture,
                         held_clearance=self.held_clearance if inst.site == "held" else None)

    def task_point(self, demo: Demonstration) -> int:
        return instance_of(demo).task_point

    # -- validity ----------------------------------------------------------
    def shifted_robot(self, demo: Demonstration, distance: float, rng: np.random.Generator | None = None,
                      *, direction=None) -> np.ndarray:
        """The demo's robot trajectory moved ``distance`` [m] horizontally around the task point.

        Random direction from ``rng`` unless ``direction`` (horizontal vector)
        is given, blended in and out smoothly over the instance's
        ``shift_window`` (:func:`scenarios.recording.shift_robot`).
        """
        shifted, _ = shift_robot(demo.robot, instance_of(demo).shift_window, distance, rng, direction=direction)
        return shifted

    def oracle_plan(self, demo: Demonstration) -> RobotPlan:
        """The demonstration's own robot movement over its own duration (the oracle, which must succeed)."""
        return self.robot_plan(demo.robot, demo.gripper, demo, instance_of(demo).robot_duration)

    # -- recordings (scenarios.recordings, ``tpinfer-sim import``) ---------
    #: What the task takes from a recording (:class:`scenarios.recordings.RecordingSpec`: the scene's
    #: objects as recorded, the human's carries, the robot's object, the task-point and shift-window
    #: events, the tracked site, ...); None: the task cannot import recordings.
    recording = None

    def recording_spec(self):
        """:attr:`recording` with the task's inferred frames (its object frames but those placed at recorded
        objects), or None when the task cannot import recordings."""
        if self.recording is None:
            return None
        frames = tuple(f for f in self.facts.objects() if f not in dict(self.recording.object_frames))
        return replace(self.recording, task=self.name, frames=frames)

    def from_recording(self, rec) -> Demonstration:
        """A replayable demonstration of a :class:`scenarios.recordings.Recording` (T = 200 steps).

        The seats give the setup, the objects' first and last poses the start
        poses and placements, the events (fractions of each movement) the
        carries, the gripper schedule, the task point and the shift window
        (:func:`scenarios.recordings.demonstration_from_recording`), checked
        against the robot's reach like a generated demonstration.

        Raises:
            scenarios.recordings.RecordingError: the recording lacks what the task needs (names what to add).
            scenarios.feasibility.UnreachableSetupError: the robot movement is out of the Jaco's reach.
        """
        if rec.task != self.name:
            raise RecordingError(f"{rec.where}: a recording of {rec.task!r} cannot become a {self.name!r} "
                                 "demonstration")
        demo = demonstration_from_recording(self.recording_spec(), rec)
        check_reach(instance_of(demo).setup, demo.robot, f"the robot movement of {rec.where}")
        return demo


#: Where the human's hand rests after its part, in the human frame, in [m]: 20 cm behind the table edge
#: (toward the human), 20 cm above the table top.
HAND_REST = (-0.20, 0.0, 0.20)


def withdrawal(last: np.ndarray, setup, duration: float, rate_hz: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """The human hand's withdrawal after a recording: times (n,) from its end, in [s], and (n, 3) points.

    From ``last`` back to :data:`HAND_REST` in the human frame (over the human's
    own table edge, out of the shared workspace), on a min-jerk path of
    ``duration`` [s] sampled at ``rate_hz`` [Hz]. (A withdrawal of only 12 cm
    back left the resting hand within 4-8 mm of the robot's path in the setups
    where the human sits at the table's short end, positions 4 and 5.)
    """
    away = setup.human_frame.apply(HAND_REST)
    path = MinJerkPath([Via(last, stop=True), Via(away, stop=True, time=duration)], speed=1.0)
    n = max(int(duration * rate_hz), 2)
    tw = np.linspace(0.0, path.duration, n + 1)[1:]
    return tw, path.sample(tw)


def demonstration(human: np.ndarray, robot: np.ndarray, gripper: np.ndarray, instance: TaskInstance
                  ) -> Demonstration:
    """A generated demonstration: trajectories, the instance's frames and duration, the instance in meta."""
    return Demonstration(human, robot, dict(instance.frames), gripper, instance.human_duration,
                         {"instance": instance})
