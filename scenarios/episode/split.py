"""An episode's demonstrations and their split by the protocol.

For a task setup (a *position*) the demonstrations are generated from a seed
derived from (sweep seed, task, position) only (:func:`scenarios.episode.spec.demos_seed`),
so every episode of that position sees the same demonstrations whichever
process runs it. With ``data`` (a file or folder of npz data files,
:mod:`scenarios.data.source`) they come from the file instead; positions and
demonstration numbers are the file's.

The split (:func:`episode_split`) gives the training set and the test
demonstration of one episode; :func:`known_frames` the frames of the test
demonstration a method is given: those the task's facts declare known
(:meth:`scenarios.tasks.facts.TaskFacts.known`), or all of them for a ceiling.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable

import numpy as np

from scenarios.data import source as datasource
from scenarios.episode.spec import PROTOCOLS, EpisodeSpecError, check_episode, demos_seed, resolve_task
from scenarios.tasks.base import Task
from tpinfer import Demonstration, Frame

#: Demonstration sets kept per process, most recent last: {(task class, settings, position, seed): demos}.
_DEMO_CACHE: OrderedDict[tuple, tuple[Demonstration, ...]] = OrderedDict()
_DEMO_CACHE_SIZE = 16


def _cached_demos(task: Task, position: int, seed: int) -> tuple[Demonstration, ...]:
    key = (type(task), repr(task.settings()), position, seed)
    if key in _DEMO_CACHE:
        _DEMO_CACHE.move_to_end(key)
        return _DEMO_CACHE[key]
    rng = np.random.default_rng(demos_seed(seed, task.name, position))
    demos = tuple(task.generate(position, rng))
    _DEMO_CACHE[key] = demos
    while len(_DEMO_CACHE) > _DEMO_CACHE_SIZE:
        _DEMO_CACHE.popitem(last=False)
    return demos


def clear_demo_cache() -> None:
    """Forget the demonstrations cached in this process."""
    _DEMO_CACHE.clear()


def numbered_demos(task: str | Task, position: int, seed: int, data: str | None = None) -> dict[int, Demonstration]:
    """``{demo number: demonstration}`` of a position: the generator's (numbered from 1) or the data's.

    Generated ones are drawn from ``default_rng(demos_seed(seed, task, position))`` and cached per
    process, keyed by the task's class *and its settings* (:meth:`scenarios.tasks.base.Task.settings`),
    the position and the seed.
    """
    t = resolve_task(task)
    if data is not None:
        found = datasource.position_demos(data, t.name, int(position))
        check_episode(t, position, min(found), PROTOCOLS[0], data)
        return found
    check_episode(t, position, 1, PROTOCOLS[0])
    return dict(enumerate(_cached_demos(t, int(position), int(seed)), start=1))


def demonstrations(task: str | Task, position: int, seed: int, data: str | None = None) -> list[Demonstration]:
    """The demonstrations of ``position`` (1-based) of ``task`` in a sweep of seed ``seed`` (:func:`numbered_demos`)."""
    return list(numbered_demos(task, position, seed, data).values())


def all_positions(task: Task, data: str | None = None) -> list[int]:
    """The positions of ``task`` (1..n_positions, or those in the data)."""
    if data is None:
        return list(range(1, task.n_positions + 1))
    return datasource.positions(data, task.name)


def split(demos: list[Demonstration] | dict[int, Demonstration], demo: int, protocol: str
          ) -> tuple[list[Demonstration], Demonstration]:
    """(training set, test demonstration) of demonstration ``demo`` (1-based) of one position under
    ``protocol`` (``test1`` or ``test2``; a list is numbered from 1, a dict by its keys).

    Test 3 needs the other positions too: :func:`episode_split`.
    """
    numbered = demos if isinstance(demos, dict) else dict(enumerate(demos, start=1))
    if demo not in numbered:
        raise EpisodeSpecError(f"demonstration {demo} is out of range: choose one of {', '.join(map(str, numbered))}")
    test = numbered[demo]
    if protocol == "test1":
        return list(numbered.values()), test
    if protocol == "test2":
        return [d for k, d in numbered.items() if k != demo], test
    raise EpisodeSpecError(f"split: protocol {protocol!r} is not test1 or test2 (test3: episode_split)")


def episode_split(task: Task, position: int, demo: int, protocol: str, seed: int, data: str | None = None
                  ) -> tuple[list[Demonstration], Demonstration]:
    """(training set, test demonstration) of one episode under any protocol.

    Test 3 trains on every demonstration of every other position (in position order).
    """
    numbered = numbered_demos(task, position, seed, data)
    if protocol != "test3":
        return split(numbered, demo, protocol)
    train = [d for p in all_positions(task, data) if p != int(position)
             for d in numbered_demos(task, p, seed, data).values()]
    return train, numbered[demo]


def known_frames(task: Task, test: Demonstration, *, true_frames: bool = False) -> dict[str, Frame]:
    """The frames of the test demonstration given to a method: those the task's facts declare known.

    With ``true_frames`` every frame of the test demonstration (a ceiling: what the method would do
    if it inferred the task frames exactly).
    """
    if true_frames:
        return dict(test.frames)
    return {n: test.frames[n] for n in task.facts.known() if n in test.frames}


def check_layouts(task: Task, positions: Iterable[int], seed: int) -> None:
    """Generate the demonstrations of ``positions`` once (they are cached): the reach, table and clearance
    checks of those layouts, before a sweep runs.

    Raises:
        scenarios.layout.feasibility.UnreachableSetupError: a layout on which the task cannot be done.
    """
    for p in positions:
        _cached_demos(task, int(p), int(seed))


def generate_task_demos(task: str | Task, positions: Iterable[int] | None = None, seed: int = 0
                        ) -> list[Demonstration]:
    """The demonstrations of ``task`` (a name or a Task) at ``positions`` (default all), for sweep seed ``seed``.

    The same demonstrations the evaluation uses (one generator per position, seeded from
    (seed, task, position)), so a file written from this and an episode of ``tpinfer-sim run`` agree.
    """
    t = resolve_task(task)
    pos = range(1, t.n_positions + 1) if positions is None else [int(p) for p in positions]
    return [d for p in pos for d in demonstrations(t, p, int(seed))]


__all__ = ["all_positions", "check_layouts", "clear_demo_cache", "demonstrations", "episode_split",
           "generate_task_demos", "known_frames", "numbered_demos", "split"]
