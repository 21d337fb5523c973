"""The task interface: what every thesis task (one file in this package) defines.

A task is a few hooks (after dm_control composer): its setups, how it
generates demonstrations from a seed, how a demonstration becomes a scene, a
human replay and a robot plan for :mod:`sim`, its task point for the error
metric and its physical success predicates. Register a task with
:func:`register`; :func:`get_task` finds it by name.

This file is the contract between the task files and the evaluation code;
add hooks freely, rename only with care.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from sim.types import HumanReplay, RobotPlan, SceneSpec
from tpinfer import Demonstration, TPInferError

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
