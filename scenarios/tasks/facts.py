"""What a task states about its frames: facts that every method reads the same way.

A task never names a method. It declares, in one :class:`TaskFacts`, what a
method may know about the frames of its demonstrations (DESIGN.md, "What a
verdict must satisfy"):

* **seats** (``role="seat"``): where the human and the robot sit (``"human"``,
  ``"robot"``); known at prediction time.
* **objects** (``role="object"``): the task parameters the human's movement
  shows (where the cup was put); inferred, never given to a method.
* **starts** (``role="start"``): where an agent's own object starts (the
  robot's cup, ``"robot_cup"``); known at prediction time (the robot knows
  where its own cup stands), different between layouts.
* **parts** (``role="part"``): a frame rigidly linked to an object frame
  (Tower's two cups, ``of="object"``): it adds no task parameter of its own.
* **symmetry** (``yaw_symmetric=True``): the object looks the same at every yaw
  about the vertical (a round cup), so its frame's yaw is not a task parameter
  and follows the frame ``yaw_ref`` by the task's convention (Cuppile's cup
  frame takes the human seat's yaw plus a spread the movement cannot show).

How a built-in method reads these facts is the method's, and the same on every
task (:func:`scenarios.methods.registry.fact_params`); a user's method is given
them in ``fit(demos, facts=...)`` when its ``fit`` takes ``facts``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tpinfer import ParameterError

#: The kinds of frame a task may declare.
ROLES: tuple[str, ...] = ("seat", "object", "start", "part")
#: Who a seat or a start belongs to.
PARTIES: tuple[str, ...] = ("human", "robot")


@dataclass(frozen=True)
class FrameFact:
    """One frame of a task's demonstrations, as a method may know it.

    Attributes:
        name: the frame's key in every demonstration's ``frames``.
        role: one of :data:`ROLES`.
        party: for a seat or a start, whose (``"human"`` or ``"robot"``); None for objects and parts.
        of: for a part, the object frame it is rigidly linked to; None otherwise.
        yaw_symmetric: for an object, whether what stands there looks the same at every yaw about
            the vertical (its frame's yaw is then no task parameter).
        yaw_ref: with ``yaw_symmetric``, the frame whose yaw the object frame's follows by the
            task's convention (a seat).
    """

    name: str
    role: str
    party: str | None = None
    of: str | None = None
    yaw_symmetric: bool = False
    yaw_ref: str | None = None

    def __post_init__(self) -> None:
        where = f"frame fact {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"frame fact: name must be a non-empty string, got {self.name!r}")
        if self.role not in ROLES:
            raise ParameterError(f"{where}: role must be one of {', '.join(ROLES)}, got {self.role!r}")
        if (self.role in ("seat", "start")) != (self.party in PARTIES):
            raise ParameterError(f"{where}: a seat or a start names its party ({' or '.join(PARTIES)}); "
                                 f"an object or a part does not (got party={self.party!r})")
        if (self.role == "part") != (self.of is not None):
            raise ParameterError(f"{where}: a part names the object frame it is linked to (of=...), "
                                 "nothing else does")
        if self.yaw_symmetric != (self.yaw_ref is not None) or (self.yaw_symmetric and self.role != "object"):
            raise ParameterError(f"{where}: yaw_symmetric (an object frame only) comes with yaw_ref, the frame "
                                 "whose yaw it follows by the task's convention")

    @property
    def known(self) -> bool:
        """Whether the frame is given to a method at prediction time (seats and starts)."""
        return self.role in ("seat", "start")


def seat(party: str) -> FrameFact:
    """The seat of ``party`` (``"human"`` / ``"robot"``), a frame of that name."""
    return FrameFact(party, "seat", party=party)


def obj(name: str = "object", *, yaw_symmetric: bool = False, yaw_ref: str | None = None) -> FrameFact:
    """An object frame (a task parameter), optionally yaw-symmetric (following ``yaw_ref``'s yaw)."""
    return FrameFact(name, "object", yaw_symmetric=yaw_symmetric, yaw_ref=yaw_ref)


def start(name: str, party: str) -> FrameFact:
    """Where ``party``'s own object starts (known at prediction time)."""
    return FrameFact(name, "start", party=party)


def part(name: str, of: str) -> FrameFact:
    """A frame rigidly linked to the object frame ``of``."""
    return FrameFact(name, "part", of=of)


@dataclass(frozen=True)
class TaskFacts:
    """Every frame of a task's demonstrations with its role (module docstring); validated when built.

    Attributes:
        frames: the :class:`FrameFact` of each frame: one seat per party, at least one object.
    """

    frames: tuple[FrameFact, ...]

    def __post_init__(self) -> None:
        frames = tuple(self.frames)
        object.__setattr__(self, "frames", frames)
        names = [f.name for f in frames]
        if len(set(names)) != len(names):
            raise ParameterError(f"task facts: frame names must be unique, got {names}")
        for party in PARTIES:
            if sum(f.role == "seat" and f.party == party for f in frames) != 1:
                raise ParameterError(f"task facts: declare exactly one seat of the {party} (seat({party!r}))")
        objects = {f.name for f in frames if f.role == "object"}
        if not objects:
            raise ParameterError("task facts: declare at least one object frame (the task parameter)")
        for f in frames:
            if f.role == "part" and f.of not in objects:
                raise ParameterError(f"task facts: part {f.name!r} is linked to {f.of!r}, which is not an object "
                                     f"frame ({', '.join(sorted(objects))})")
            if f.yaw_ref is not None and f.yaw_ref not in names:
                raise ParameterError(f"task facts: {f.name!r} follows the yaw of {f.yaw_ref!r}, which is not a "
                                     "declared frame")

    @classmethod
    def default(cls) -> TaskFacts:
        """The thesis' frames: the two seats and one object frame ``"object"``."""
        return cls((seat("human"), seat("robot"), obj("object")))

    def names(self) -> tuple[str, ...]:
        """Every declared frame name, in declaration order."""
        return tuple(f.name for f in self.frames)

    def seat(self, party: str) -> str:
        """The frame name of ``party``'s seat."""
        return next(f.name for f in self.frames if f.role == "seat" and f.party == party)

    def objects(self) -> tuple[str, ...]:
        """The object frames (the task parameters), in declaration order."""
        return tuple(f.name for f in self.frames if f.role == "object")

    def starts(self, party: str | None = None) -> tuple[str, ...]:
        """The start frames (of ``party``, or of both)."""
        return tuple(f.name for f in self.frames if f.role == "start" and party in (None, f.party))

    def parts(self) -> tuple[str, ...]:
        """The part frames (rigidly linked to an object frame)."""
        return tuple(f.name for f in self.frames if f.role == "part")

    def known(self) -> tuple[str, ...]:
        """The frames given to a method at prediction time: the seats and the starts."""
        return tuple(f.name for f in self.frames if f.known)

    def yaw_symmetric(self) -> dict[str, str]:
        """``{object frame: the frame whose yaw it follows}`` of the yaw-symmetric objects."""
        return {f.name: str(f.yaw_ref) for f in self.frames if f.yaw_symmetric}

    def to_json(self) -> list[dict[str, Any]]:
        """The facts as a JSON list (one object a frame)."""
        return [{k: v for k, v in vars(f).items() if v not in (None, False)} for f in self.frames]


__all__ = ["PARTIES", "ROLES", "FrameFact", "TaskFacts", "obj", "part", "seat", "start"]
