"""The task interface: what every thesis task (one file in this package) defines.

A task is a few hooks (after dm_control composer): its setups, how it
generates demonstrations from a seed, how a demonstration becomes a scene, a
human replay and a robot plan for :mod:`sim`, its task point for the error
metric and its physical success predicates. Register a task with
:func:`register`; :func:`get_task` finds it by name.

This file is the contract between the task files and the evaluation code;
add hooks freely, rename only with care.

Demonstration conventions of the generated tasks (:class:`ViaPointTask`):

* ``demo.human`` and ``demo.robot`` are (200, 3) time-normalised; the human's
  movement lasts ``demo.duration`` [s], the robot's (which follows it, after
  the objects settled) ``demo.meta["robot_duration"]`` [s]. Normalised step i
  of the robot is at ``i / 199 * robot_duration`` from the robot's start.
* ``demo.meta`` is JSON-serialisable and holds: ``task``, ``position`` (1-based;
  0 for a user setup), ``demo`` (1..9), ``setup`` (:class:`scenarios.demos.Setup`
  as a dict), ``robot_duration``, ``events`` (fractions of the human movement
  for ``human_*`` keys, of the robot movement for ``robot_*`` keys:
  ``robot_grasp`` = the gripper closes, ``robot_release`` = it opens),
  ``carries`` (``[{"obj", "grasp", "release"}]`` fractions of the human movement),
  ``objects`` (start poses: ``[{"name", "kind", "pos", "yaw", "inverted", "fixed"}]``),
  ``placements`` (``{name: [x, y, z]}`` bottom centre where the human leaves
  each object, world [m]), ``task_point`` (step index), ``shift_window``
  (``[a0, a1, b0, b1]`` fractions of the robot movement, see
  :func:`scenarios.demos.smooth_window`), ``site`` and ``held_offset`` of the
  robot plan, ``style`` (``big_move``, ``overshoot_m``: this demonstration's
  draw of the human variability), and for Drink ``tilt`` (200 values, [rad])
  and ``pour_target``.
* After its recording ends the human replay withdraws the hand (0.8 s, up and
  back towards the human) so the hand leaves the workspace before the robot
  moves; that withdrawal is not part of ``demo.human``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from sim.types import Carry, HumanReplay, ObjectSpec, RobotPlan, SceneSpec
from tpinfer import Demonstration, NonFiniteError, ParameterError, ShapeError, TPInferError

#: A physical predicate: a function of the finished episode (``sim.episode.Episode``) -> bool.
Predicate = Callable[..., bool]

_REGISTRY: dict[str, type[Task]] = {}


class UnknownTaskError(TPInferError, KeyError):
    """No task of that name is registered."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def register(cls: type[Task]) -> type[Task]:
    """Class decorator: make a task available to :func:`get_task` under ``cls.name``."""
    _REGISTRY[cls.name] = cls
    return cls


def task_names() -> list[str]:
    """Names of all registered tasks, sorted."""
    from scenarios import tasks as _pkg  # noqa: F401  (imports every task file)

    return sorted(_REGISTRY)


def get_task(name: str) -> Task:
    """A new instance of the task ``name``, or :class:`UnknownTaskError`."""
    names = task_names()
    if name not in _REGISTRY:
        raise UnknownTaskError(f"unknown task {name!r}; choose one of {', '.join(names)}")
    return _REGISTRY[name]()


class Task(ABC):
    """Base class of a thesis task.

    Class attributes:
        name: CLI name (``"cuppile"``).
        n_positions: number of setups (positions), numbered from 1.
        n_demos: demonstrations per position (9 in the thesis).
        human_frames: frames of the human model (thesis: human + object).
        robot_frames: frames of the robot model (thesis: robot + object).
    """

    name: str = ""
    n_positions: int = 5
    n_demos: int = 9
    human_frames: tuple[str, ...] = ("human", "object")
    robot_frames: tuple[str, ...] = ("robot", "object")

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
    def robot_plan(self, robot: np.ndarray, gripper: np.ndarray, demo: Demonstration) -> RobotPlan:
        """A (T, 3) robot trajectory and (T,) gripper schedule as a plan, over the demo's duration."""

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
        setups: the default setups (positions 1..n_positions; ``n_positions = len(setups)``).
        cup_radius: radius [m] used for the validity shift (1.5 radii).
        tool: ``"pen"`` for a hand-mounted tool, else None.
        withdraw_s: duration of the replayed hand withdrawal after the recording, in [s].
        open_aperture: the controller's declared pre-shape of the open hand
            (``sim.types.RobotPlan.open_aperture``: clearance radius about the
            grasp axis, in [m]), the same for the oracle and every method; None
            opens the hand fully.
    """

    setups: tuple = ()
    cup_radius: float = 0.03
    tool: str | None = None
    withdraw_s: float = 0.8
    open_aperture: float | None = None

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
        from scenarios.demos import Variability

        if not isinstance(rng, np.random.Generator):
            raise ParameterError(f"{self.name}: rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
                                 f"got {type(rng).__name__}")
        var = Variability() if variability is None else variability
        places = self.draw_placements(setup, rng)
        demos = []
        for k, place in enumerate(places, start=1):
            d = self.make_demo(setup, place, k, rng, var)
            d.meta.update(task=self.name, position=int(position), demo=k, setup=setup.to_dict())
            demos.append(d)
        return demos

    def draw_placements(self, setup, rng: np.random.Generator) -> list:
        """The object frames of the ``n_demos`` demonstrations (:func:`scenarios.demos.placements`)."""
        from scenarios.demos import placements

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
        from scenarios.demos import Setup

        setup = Setup.from_dict(_meta(demo, "setup"))
        objects = tuple(
            ObjectSpec(o["name"], o["kind"], tuple(float(v) for v in o["pos"]), float(o.get("yaw", 0.0)),
                       bool(o.get("inverted", False)), bool(o.get("fixed", False)))
            for o in _meta(demo, "objects")
        )
        return SceneSpec(robot_base=setup.robot_base, robot_yaw=float(setup.robot_yaw), objects=objects,
                         human_seat=setup.human_seat, tool=self.tool, markers=self.markers(demo))

    def human_replay(self, demo: Demonstration) -> HumanReplay:
        from scenarios.demos import MinJerkPath, Setup, Via

        dur = float(demo.duration)
        times = np.linspace(0.0, dur, demo.steps)
        points = demo.human
        tilt = _meta(demo, "tilt", None)
        tilt = None if tilt is None else np.asarray(tilt, dtype=np.float64)
        if self.withdraw_s > 0:
            setup = Setup.from_dict(_meta(demo, "setup"))
            last = points[-1]
            back = setup.human_frame.A @ np.array([-0.12, 0.0, 0.0])
            away = last + back + np.array([0.0, 0.0, 0.12])
            path = MinJerkPath([Via(last, stop=True), Via(away, stop=True, time=self.withdraw_s)], speed=1.0)
            n = max(int(self.withdraw_s * 100), 2)
            tw = np.linspace(0.0, path.duration, n + 1)[1:]
            times = np.concatenate([times, dur + tw])
            points = np.vstack([points, path.sample(tw)])
            if tilt is not None:
                tilt = np.concatenate([tilt, np.full(n, tilt[-1])])
        carries = tuple(
            Carry(c["obj"], float(c["grasp"]) * dur, float(c["release"]) * dur) for c in _meta(demo, "carries")
        )
        pour = _meta(demo, "pour_target", None)
        return HumanReplay(times=times, points=points, carries=carries, tilt=tilt,
                           pour_target=None if pour is None else tuple(float(v) for v in pour))

    def robot_plan(self, robot: np.ndarray, gripper: np.ndarray, demo: Demonstration) -> RobotPlan:
        robot = np.asarray(robot, dtype=np.float64)
        gripper = np.asarray(gripper, dtype=np.float64).reshape(-1)
        if robot.ndim != 2 or robot.shape[1] != 3 or robot.shape[0] < 2:
            raise ShapeError(f"{self.name}: robot trajectory must be a (T, 3) array with T >= 2, got {robot.shape}")
        if gripper.shape != (robot.shape[0],):
            raise ShapeError(f"{self.name}: gripper must have shape ({robot.shape[0]},), got {gripper.shape}")
        if not (np.isfinite(robot).all() and np.isfinite(gripper).all()):
            raise NonFiniteError(f"{self.name}: robot trajectory and gripper must be finite (no NaN/inf); "
                                 "check the method's prediction")
        dur = float(_meta(demo, "robot_duration"))
        times = np.linspace(0.0, dur, robot.shape[0])
        return RobotPlan(times=times, points=robot, gripper=np.clip(gripper, 0.0, 1.0),
                         site=str(_meta(demo, "site", "held")),
                         held_offset=tuple(float(v) for v in _meta(demo, "held_offset", (0.0, 0.0, 0.02))),
                         open_aperture=self.open_aperture)

    def task_point(self, demo: Demonstration) -> int:
        return int(_meta(demo, "task_point"))

    # -- validity (issue 5) -----------------------------------------------
    def shifted_robot(self, demo: Demonstration, distance: float, rng: np.random.Generator | None = None,
                      *, direction=None) -> np.ndarray:
        """The demo's robot trajectory moved ``distance`` [m] horizontally around the task point.

        Random direction from ``rng`` unless ``direction`` (horizontal vector)
        is given, blended in and out smoothly over ``meta["shift_window"]``
        (:func:`scenarios.demos.shift_robot`).
        """
        from scenarios.demos import shift_robot

        shifted, _ = shift_robot(demo.robot, _meta(demo, "shift_window"), distance, rng, direction=direction)
        return shifted

    def shifted_plan(self, demo: Demonstration, distance: float, rng: np.random.Generator) -> RobotPlan:
        """:meth:`shifted_robot` as a plan (the shifted oracle, which must fail)."""
        return self.robot_plan(self.shifted_robot(demo, distance, rng), demo.gripper, demo)

    def oracle_plan(self, demo: Demonstration) -> RobotPlan:
        """The demonstration's own robot movement as a plan (the oracle, which must succeed)."""
        return self.robot_plan(demo.robot, demo.gripper, demo)


def _meta(demo: Demonstration, key: str, *default):
    try:
        return demo.meta[key]
    except KeyError:
        if default:
            return default[0]
        raise TPInferError(
            f"demonstration meta has no {key!r}: this task needs the meta written by its generator "
            "(or scenarios.dataset.load_demos of a file that stored it)"
        ) from None

