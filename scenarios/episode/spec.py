"""The spec of one episode: what to run, validated when built, and the seeds derived from it.

An :class:`EpisodeSpec` is the identity of an episode (task, position, demo,
protocol, method, sweep seed) and where its demonstrations come from (the
generator, a ``--data`` file, a ``--setups`` file of layouts, a ``--vary``
variability), and how much of the human movement the method sees
(``--observe``, ``--replan-hz``). It is checked once, when built; the
pipeline (:mod:`scenarios.episode.pipeline`) receives it whole.

Positions and demonstrations are numbered from 1, as in the thesis.

- Test 1: fit on all nine demonstrations, retrieve demonstration ``demo``.
- Test 2: fit on the other eight, predict the held-out demonstration ``demo``.
- Test 3 (beyond the thesis: generalisation to an unseen setup, Fig 2.1): fit
  on the demonstrations of every *other* position, predict demonstration
  ``demo`` of the held-out position.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from scenarios.data import source as datasource
from scenarios.generator.variability import Variability
from scenarios.layout.setups import load_setups
from scenarios.methods.spec import MethodSpec
from scenarios.tasks import Task, get_task
from tpinfer import TPInferError

#: The two tests of the thesis (section 6) and leave-one-position-out.
PROTOCOLS: tuple[str, ...] = ("test1", "test2", "test3")
#: The thesis' two tests: what a sweep runs unless asked for others.
THESIS_PROTOCOLS: tuple[str, ...] = ("test1", "test2")
#: The fastest replanning rate: the controller's rate (``sim.episode.Episode``'s ``control_hz``), in [Hz]; a new
#: plan cannot act sooner than the next control step.
MAX_REPLAN_HZ: float = 100.0


class EpisodeSpecError(TPInferError, ValueError):
    """A position, demonstration number, protocol, fraction or rate is out of range."""


def stable_seed(*parts: object) -> int:
    """A 63-bit seed from ``parts`` through SHA-256 and :class:`numpy.random.SeedSequence`.

    Stable across processes, platforms and Python versions (never ``hash()``).
    """
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    words = [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 32, 4)]
    state = np.random.SeedSequence(words).generate_state(2, dtype=np.uint32)
    return (int(state[0]) << 31) ^ int(state[1])


def demos_seed(seed: int, task: str, position: int) -> int:
    """Seed of the demonstrations of (task, position) in a sweep of seed ``seed``."""
    return stable_seed("demos", int(seed), task, int(position))


def episode_seed(seed: int, task: str, position: int, demo: int, protocol: str, method: str) -> int:
    """Seed of one episode (its physics and any random draw in it), from its identity."""
    return stable_seed("episode", int(seed), task, int(position), int(demo), protocol, method)


def variability_setting(vary: str) -> Variability:
    """The :class:`scenarios.generator.variability.Variability` of one ``--vary`` value ``"NAME=VALUE"``.

    Raises:
        EpisodeSpecError: not ``NAME=VALUE``, an unknown name or a value out of its range.
    """
    name, sep, value = str(vary).partition("=")
    names = [f.name for f in fields(Variability)]
    if not sep or name.strip() not in names:
        raise EpisodeSpecError(f"--vary {vary!r}: give NAME=VALUE with NAME one of {', '.join(names)} "
                               "(e.g. noise=0.003 for 3 mm marker noise)")
    try:
        number = float(value)
    except ValueError:
        raise EpisodeSpecError(f"--vary {vary!r}: {value!r} is not a number") from None
    try:
        return Variability(**{name.strip(): number})
    except TPInferError as exc:
        raise EpisodeSpecError(f"--vary {vary!r}: {exc}") from None


def check_observe(observe: float | None, replan_hz: float | None = None) -> float | None:
    """``observe`` as a float in (0, 1] (None stays None); ``replan_hz`` None or in (0, :data:`MAX_REPLAN_HZ`].

    Raises:
        EpisodeSpecError: a fraction outside (0, 1] or a replanning rate out of range.
    """
    if replan_hz is not None and not (isinstance(replan_hz, int | float) and math.isfinite(replan_hz)
                                      and 0 < replan_hz <= MAX_REPLAN_HZ):
        raise EpisodeSpecError(f"--replan-hz {replan_hz!r}: give a rate in (0, {MAX_REPLAN_HZ:g}] Hz (the "
                               "controller's rate), e.g. 5")
    if observe is None:
        return None
    try:
        f = float(observe)
    except (TypeError, ValueError):
        raise EpisodeSpecError(f"--observe {observe!r}: give a fraction in (0, 1], e.g. 0.7") from None
    if not (math.isfinite(f) and 0.0 < f <= 1.0):
        raise EpisodeSpecError(f"--observe {observe!r}: the observed fraction must lie in (0, 1] (1: the whole "
                               "movement, the thesis' protocol)")
    return f


def resolve_task(task: str | Task, setups: str | None = None, vary: str | None = None) -> Task:
    """A task instance from a name (or the instance itself); with ``setups`` (a JSON file of
    :func:`scenarios.layout.setups.load_setups`) the task on the user's layouts, positions 1..n of the
    file; with ``vary`` its generator's variability changed (:func:`variability_setting`)."""
    t = task if isinstance(task, Task) else get_task(str(task))
    if vary is not None:
        t = type(t)(**{**dict(t.settings()), "variability": variability_setting(vary)})
    if setups is None:
        return t
    return type(t)(**{**dict(t.settings()), "setups": load_setups(setups)})


def check_episode(task: Task, position: int, demo: int, protocol: str, data: str | None = None) -> None:
    """Raise :class:`EpisodeSpecError` unless position, demo and protocol are valid for ``task``
    (and, with ``data``, present in the data)."""
    if protocol not in PROTOCOLS:
        raise EpisodeSpecError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}")
    if data is not None:
        _check_data_episode(task, position, demo, protocol, data)
        return
    if not isinstance(position, int | np.integer) or not 1 <= int(position) <= task.n_positions:
        raise EpisodeSpecError(
            f"position {position!r} is out of range for task {task.name!r}: choose 1..{task.n_positions}"
        )
    if not isinstance(demo, int | np.integer) or not 1 <= int(demo) <= task.n_demos:
        raise EpisodeSpecError(
            f"demonstration {demo!r} is out of range for task {task.name!r}: choose 1..{task.n_demos}"
        )
    if protocol == "test3" and task.n_positions < 2:
        raise EpisodeSpecError(f"test3 leaves one position out and needs at least two; task {task.name!r} "
                               f"has {task.n_positions}")


def _check_data_episode(task: Task, position: int, demo: int, protocol: str, data: str) -> None:
    have = datasource.positions(data, task.name)
    if int(position) not in have:
        raise EpisodeSpecError(f"position {position!r} of task {task.name!r} is not in --data {data!r} "
                               f"(it has {', '.join(map(str, have)) or 'none'})")
    demos = datasource.position_demos(data, task.name, int(position))
    if int(demo) not in demos:
        raise EpisodeSpecError(f"demonstration {demo!r} of {task.name} position {position} is not in --data "
                               f"{data!r} (it has {', '.join(map(str, demos))})")
    if protocol == "test3" and len(have) < 2:
        raise EpisodeSpecError(f"test3 leaves one position out and needs at least two; --data {data!r} holds "
                               f"{task.name} position {have[0]} only")


#: Fields, beyond the identity, that tell episodes of different demonstration sources apart.
SOURCE_FIELDS: tuple[str, ...] = ("data", "setups", "vary", "observe", "replan_hz")


@dataclass(frozen=True, order=True)
class EpisodeSpec:
    """One episode: its identity and its demonstrations' source (positions and demos 1-based).

    Attributes:
        task: the task's name.
        position, demo: the setup and the test demonstration, from 1.
        protocol: one of :data:`PROTOCOLS`.
        method: a method spec (``tp-auto-rec``, ``tp-auto(frame_fit='match')``, ``module:Class``), kept in
            its canonical form (:class:`scenarios.methods.spec.MethodSpec`).
        seed: the sweep seed; the demonstrations' and the episode's own seeds derive from it.
        data: an npz data file or folder to take the demonstrations from, else None (the generator).
        setups: a JSON file of the user's table layouts, else None (the task's own).
        vary: ``"NAME=VALUE"``: the generator's variability with one field changed, else None.
        observe: the fraction of the human movement the method sees before it predicts, in (0, 1];
            None: the whole movement (the thesis' protocol).
        replan_hz: with ``observe`` < 1, the re-prediction rate while the human moves, in [Hz].

    Raises:
        EpisodeSpecError: a field of the wrong type or out of range (before anything runs).
    """

    task: str
    position: int
    demo: int
    protocol: str
    method: str
    seed: int
    data: str | None = None
    setups: str | None = None
    vary: str | None = None
    observe: float | None = None
    replan_hz: float | None = None

    def __post_init__(self) -> None:
        for name in ("position", "demo", "seed"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int | np.integer):
                raise EpisodeSpecError(f"episode: {name} must be an integer, got {val!r}")
            object.__setattr__(self, name, int(val))
        if self.protocol not in PROTOCOLS:
            raise EpisodeSpecError(f"unknown protocol {self.protocol!r}; choose one of {', '.join(PROTOCOLS)}")
        object.__setattr__(self, "method", str(MethodSpec.parse(self.method)))
        object.__setattr__(self, "observe", check_observe(self.observe, self.replan_hz))
        if self.vary is not None:
            variability_setting(self.vary)

    @property
    def online(self) -> bool:
        """Whether the robot starts while the human still moves (``observe`` < 1)."""
        return self.observe is not None and self.observe < 1.0

    @property
    def episode_seed(self) -> int:
        """The seed of the episode's own random draws (:func:`episode_seed`)."""
        return episode_seed(self.seed, self.task, self.position, self.demo, self.protocol, self.method)

    @property
    def key(self) -> tuple:
        """The resume key: identity, sweep seed and the demonstrations' source."""
        return (self.task, self.position, self.demo, self.protocol, self.method, self.seed,
                *(getattr(self, k) for k in SOURCE_FIELDS))

    def options(self) -> dict[str, Any]:
        """The source fields that are set (as keyword arguments)."""
        return {k: getattr(self, k) for k in SOURCE_FIELDS if getattr(self, k) is not None}


__all__ = ["MAX_REPLAN_HZ", "PROTOCOLS", "SOURCE_FIELDS", "THESIS_PROTOCOLS", "EpisodeSpec", "EpisodeSpecError",
           "check_episode", "check_observe", "demos_seed", "episode_seed", "resolve_task", "stable_seed",
           "variability_setting"]
