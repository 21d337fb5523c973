"""The plan of a sweep: every episode of tasks x positions x demos x protocols x methods x seeds, checked first."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios import episode as protocol
from scenarios.data.source import tasks_in
from scenarios.episode import EpisodeSpec
from scenarios.methods import MethodImportError, check_method
from scenarios.sweep import isolation
from scenarios.sweep import layouts as drawn


def plan_sweep(
    tasks: Sequence[str],
    methods: Sequence[str],
    protocols: Sequence[str] = protocol.THESIS_PROTOCOLS,
    positions: Sequence[int] | None = None,
    demos: Sequence[int] | None = None,
    seed: int | Sequence[int] = 0,
    *,
    data: str | None = None,
    setups: str | None = None,
    vary: Sequence[str] | None = None,
    observe: Sequence[float] | None = None,
    replan_hz: float | None = None,
    layouts: str | None = None,
    layouts_dir: str | Path | None = None,
    workers: int = 1,
    say: Callable[[str], None] | None = None,
) -> list[EpisodeSpec]:
    """Every episode of a sweep, in a fixed order (seed, task, position, demo, protocol, method).

    ``positions`` / ``demos`` default to all of each task (those of ``data``
    when given, those of the ``setups`` file when given); given, each task runs
    those it has (signature has one setup) and a number no task has is an
    error. ``seed`` may be a list (several demonstration seeds in one sweep);
    ``vary`` a list of ``"NAME=VALUE"`` (one variability of the generator per
    value: the robustness yardstick); ``observe`` a list of observed fractions
    in (0, 1] (``--observe``: online interaction, :mod:`scenarios.episode.online`). Every method is
    given in its canonical spec form (:func:`scenarios.methods.check_method`).
    Unknown tasks, methods or protocols raise a :class:`tpinfer.TPInferError`
    subclass before anything runs.

    ``layouts`` ``"draw:N"`` (``eval --layouts``; ``"default"`` or None: the
    task's own layouts): for every seed and task, N layouts drawn and kept by
    :func:`scenarios.sweep.layouts.drawn_layouts_file` (feasibility and the
    oracle, physics in ``workers`` processes; ``say`` hears one line a draw)
    into ``layouts_dir`` (reused when present), each episode given that file as
    its ``setups``: Test 3 fits on N - 1 drawn layouts and predicts on the
    one left out. Exclusive with ``setups`` and ``data``.
    """
    if not tasks or not methods or not protocols:
        raise protocol.EpisodeSpecError("a sweep needs at least one task, one method and one protocol")
    n_drawn = drawn.check_exclusive(layouts, setups, data)
    if n_drawn is not None:
        if layouts_dir is None:
            raise drawn.LayoutDrawError("--layouts draw:N needs a folder to keep the drawn layouts in (eval --out)")
    if data is not None and setups is not None:
        raise protocol.EpisodeSpecError("--data and --setups exclude each other: the demonstrations come from the data "
                                        "file (their layouts are the recorded ones), or from the generator on your "
                                        "layouts; give one")
    methods = [_checked_method(m) for m in unique(methods)]
    for p in protocols:
        if p not in protocol.PROTOCOLS:
            raise protocol.EpisodeSpecError(f"unknown protocol {p!r}; choose from {', '.join(protocol.PROTOCOLS)}")
    seeds = [int(seed)] if isinstance(seed, int | np.integer) else [int(s) for s in unique(seed)]
    varies = [None] if not vary else list(unique(vary))
    observes = [None] if not observe else [protocol.check_observe(f, replan_hz) for f in unique(observe)]
    for v in varies:
        if v is not None:
            protocol.variability_setting(v)  # a bad NAME=VALUE is an error before anything runs
    tasks_ = [protocol.resolve_task(name, setups) for name in unique(tasks)]
    if n_drawn is not None:
        own = [t.name for t in tasks_ if not drawn.drawable(t)]
        if own:
            raise drawn.LayoutDrawError(
                f"--layouts {layouts}: {', '.join(own)} plays on layouts of its own; drawn layouts are for the tasks "
                f"on the shared table ({', '.join(drawn.drawable_task_names())}): give those with --tasks")
    if data is not None:
        held = set(tasks_in(data))
        missing = [t.name for t in tasks_ if t.name not in held]
        if missing:
            raise protocol.EpisodeSpecError(f"--data {data!r} holds no demonstration of {', '.join(missing)} (it holds "
                                            f"{', '.join(sorted(held)) or 'none'}); drop --tasks or name those")
    grid = {t.name: _task_grid(t, seeds[0], data) if n_drawn is None else
            (list(range(1, n_drawn + 1)), list(range(1, t.n_demos + 1))) for t in tasks_}
    for what, given, i in (("position", positions, 0), ("demonstration", demos, 1)):
        for x in given or ():
            if not any(x in g[i] for g in grid.values()):
                have = ", ".join(f"{t} {_ranges(g[i])}" for t, g in grid.items())
                raise protocol.EpisodeSpecError(f"{what} {x} is out of range for every task asked ({have})")
    files = {(s, t.name): str(drawn.drawn_layouts_file(layouts_dir, t.name, s, n_drawn, workers=workers, say=say))
             for s in seeds for t in tasks_} if n_drawn is not None else {}
    specs = []
    for s, v in ((s, v) for v in varies for s in seeds):
        for task in tasks_:
            pos, dem = grid[task.name]
            setups_ = files.get((s, task.name), setups)
            for p in (pos if positions is None else [x for x in unique(positions) if x in pos]):
                for d in (dem if demos is None else [x for x in unique(demos) if x in dem]):
                    for proto in unique(protocols):
                        if proto == "test3" and len(pos) < 2:
                            continue  # leave-one-position-out needs two positions (signature has one)
                        specs.extend(EpisodeSpec(task.name, int(p), int(d), proto, m, s, data, setups_, v, f,
                                                 replan_hz if f is not None and f < 1.0 else None)
                                     for f in observes for m in methods)
    if setups is not None and data is None:
        for task in tasks_:  # a layout the task cannot be done on is an error before anything runs
            protocol.check_layouts(task, _positions_needed(task, specs), seeds[0])
    return specs


def _positions_needed(task: Any, specs: Sequence[EpisodeSpec]) -> list[int]:
    """The positions whose demonstrations the episodes of ``task`` use (all of them for Test 3)."""
    mine = [s for s in specs if s.task == task.name]
    if any(s.protocol == "test3" for s in mine):
        return list(range(1, task.n_positions + 1))
    return sorted({s.position for s in mine})


def _task_grid(task: Any, seed: int, data: str | None) -> tuple[list[int], list[int]]:
    """(positions, demonstration numbers) of a task: its own, or those in the data."""
    pos = protocol.all_positions(task, data)
    if data is None:
        return pos, list(range(1, task.n_demos + 1))
    return pos, sorted({k for p in pos for k in protocol.numbered_demos(task, p, seed, data)})


def _ranges(numbers: Sequence[int]) -> str:
    return f"{min(numbers)}..{max(numbers)}" if numbers else "none"


def _checked_method(spec: str) -> str:
    """:func:`scenarios.methods.check_method`, with a user module that exits on import as a typed error.

    Importing a ``module:Class`` method runs the user's module here; a
    ``sys.exit`` in it (or any ``BaseException`` but a Ctrl-C) becomes a
    :class:`scenarios.methods.MethodImportError` instead of ending the sweep.
    """
    try:
        return check_method(spec)
    except (Exception, KeyboardInterrupt):
        raise
    except BaseException as exc:
        raise MethodImportError(
            f"method {spec!r}: importing it raised {isolation.describe_base_exception(exc)}; "
            "a method's module must not exit when imported (guard scripts with if __name__ == '__main__':)"
        ) from None


def unique(items: Iterable) -> list:
    """``items`` without repeats, in their first order."""
    seen: list = []
    for x in items:
        if x not in seen:
            seen.append(x)
    return seen


__all__ = ["plan_sweep"]
