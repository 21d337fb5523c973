"""Drawn table layouts that can judge a method: candidates of the layout sampler kept by feasibility and physics.

A candidate (:func:`scenarios.layout.sampler.draw_setup`, from its own seed
``stable_seed("layout candidate", seed, task, index)``) becomes the next
layout, position ``k + 1`` after the ``k`` kept so far, only if

1. the task's nine demonstrations of that position generate on it
   (:func:`scenarios.episode.check_layouts`: reach, table edges, clearance;
   :class:`scenarios.layout.feasibility.UnreachableSetupError` refuses it), and
2. on each of the nine the oracle (the demonstration's own robot movement)
   succeeds and the oracle moved 1.5 cup radii fails
   (:func:`scenarios.sweep.validate.check_one`, in worker processes), the
   check of ``tpinfer-sim validate``: a layout on which a wrong placement
   would still succeed cannot judge a method.

The demonstrations checked are exactly those an ``eval`` of the same seed
plays on the written file (same task, position, sweep seed, layout), so a
kept layout's episodes are valid, not only its geometry. All nine are
checked (the verdict rule is per demonstration); a candidate's check stops
at its first invalid demonstration. Candidates are drawn until ``n`` are
kept or ``max_tries`` were tried (:class:`LayoutDrawError`, with the counts
of the refusals by reason). One seed, the same layouts: candidates are drawn
from their own seeds in order and physics is deterministic.

``eval --layouts draw:N`` (:func:`drawn_layouts_file`) writes the layouts of
(sweep seed, task) to ``OUT/layouts/<task>_seed<S>_draw<N>.json`` and reuses
the file when present, so a resumed sweep plans the same episodes.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import re
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scenarios import episode as protocol
from scenarios.layout.sampler import DEFAULT_DISTRIBUTION, LayoutDistribution, draw_setup
from scenarios.layout.setups import DEFAULT_SETUPS, Setup, load_setups
from scenarios.sweep import validate
from scenarios.sweep.isolation import blas_env, pin_blas
from scenarios.tasks import Task, task_names
from tpinfer import TPInferError

#: Most layouts one draw may ask for (each kept one costs 18 physical episodes, 10-30 s of one core).
MAX_LAYOUTS = 100
#: The folder of ``eval --out`` that holds the drawn layouts' files.
LAYOUTS_FOLDER = "layouts"
#: Refusal reasons of a candidate, in the order the counts are printed.
REASONS: tuple[str, ...] = ("off the table", "beyond the human's reach", "beyond the Jaco's reach",
                            "a carried cup's path is blocked", "infeasible (other)", "oracle fails",
                            "shifted oracle succeeds")
_FEASIBILITY_WORDS = (("is off the", "off the table"), ("from the human's table edge", "beyond the human's reach"),
                      ("from the Jaco base", "beyond the Jaco's reach"),
                      ("passes through", "a carried cup's path is blocked"))
_DRAW = re.compile(r"^\s*draw\s*:\s*(.*?)\s*$")


class LayoutDrawError(TPInferError, ValueError):
    """A ``--layouts`` value is invalid, a task has no drawable layouts, or too few candidates were kept."""


def max_tries_for(n: int) -> int:
    """The default cap on candidates for ``n`` kept layouts: ``20 + 10 n``."""
    return 20 + 10 * int(n)


def parse_layouts(text: str | None) -> int | None:
    """``--layouts``: ``"default"`` (or None) -> None, ``"draw:N"`` -> N (1 <= N <= :data:`MAX_LAYOUTS`).

    Raises:
        LayoutDrawError: anything else (names what to give).
    """
    if text is None or str(text).strip() == "default":
        return None
    m = _DRAW.match(str(text))
    hint = f"give default (the task's own layouts) or draw:N with N in 1..{MAX_LAYOUTS}, e.g. draw:5"
    if m is None:
        raise LayoutDrawError(f"--layouts {text!r}: {hint}")
    try:
        n = int(m.group(1))
    except ValueError:
        raise LayoutDrawError(f"--layouts {text!r}: {m.group(1)!r} is not a whole number; {hint}") from None
    if not 1 <= n <= MAX_LAYOUTS:
        raise LayoutDrawError(f"--layouts {text!r}: {n} layouts; {hint}")
    return n


def check_exclusive(layouts: str | None, setups: str | None, data: str | None) -> int | None:
    """:func:`parse_layouts` of ``layouts``; drawn layouts with ``setups`` or ``data`` is a :class:`LayoutDrawError`."""
    n = parse_layouts(layouts)
    if n is not None:
        for flag, given in (("--setups", setups), ("--data", data)):
            if given is not None:
                raise LayoutDrawError(f"--layouts {layouts} and {flag} are exclusive: drawn layouts replace the "
                                      f"task's own, {flag} gives other demonstrations; choose one")
    return n


def drawable(task: Task) -> bool:
    """Whether ``task`` plays on the shared table layouts the sampler draws (its own setups are the defaults).

    A task with layouts of its own (signature: one position, the paper in front of the human) keeps them.
    """
    return tuple(getattr(type(task), "setups", ())) == DEFAULT_SETUPS


def drawable_task_names() -> list[str]:
    """The registered tasks whose layouts can be drawn (:func:`drawable`)."""
    return [n for n in task_names() if drawable(protocol.resolve_task(n))]


def candidate_seed(seed: int, task: str, index: int) -> int:
    """The seed of candidate ``index`` (from 1) of ``task``'s layouts for sweep seed ``seed``."""
    return protocol.stable_seed("layout candidate", int(seed), task, int(index))


@dataclass(frozen=True)
class Candidate:
    """One candidate layout and what became of it.

    Attributes:
        index: its number among the candidates, from 1.
        setup: the layout, named ``"<task> seed <S> drawn <position> (candidate <index>)"``.
        position: the position it was checked as (the kept ones' count + 1).
        reason: None when kept, else one of :data:`REASONS`.
        detail: the feasibility error or the invalid demonstration, in one line.
        demos_checked: demonstrations whose oracle and shifted oracle ran.
        physics_s: wall time of the physical checks, in [s] (0 when feasibility refused it).
    """

    index: int
    setup: Setup
    position: int
    reason: str | None
    detail: str = ""
    demos_checked: int = 0
    physics_s: float = 0.0

    @property
    def kept(self) -> bool:
        return self.reason is None


@dataclass
class DrawResult:
    """The kept layouts of one draw and every candidate tried."""

    task: str
    seed: int
    n: int
    candidates: list[Candidate] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def setups(self) -> tuple[Setup, ...]:
        return tuple(c.setup for c in self.candidates if c.kept)

    @property
    def tried(self) -> int:
        return len(self.candidates)

    @property
    def refused(self) -> Counter:
        """Refused candidates counted by reason (:data:`REASONS` order)."""
        counts = Counter(c.reason for c in self.candidates if not c.kept)
        return Counter({r: counts[r] for r in REASONS if counts[r]})

    def refusal_text(self) -> str:
        r = self.refused
        return ", ".join(f"{n} {why}" for why, n in r.items()) or "none"

    def summary(self) -> str:
        """One line: tried, kept, the refusals by reason, the time."""
        return (f"{self.task} seed {self.seed}: {len(self.setups)} of {self.n} layouts kept from {self.tried} "
                f"candidates; refused {self.tried - len(self.setups)} ({self.refusal_text()}); "
                f"{self.wall_s:.0f} s")

    def to_json(self) -> dict:
        return {"task": self.task, "seed": self.seed, "n": self.n, "tried": self.tried,
                "kept": len(self.setups), "refused": dict(self.refused), "wall_s": self.wall_s,
                "candidates": [{"index": c.index, "position": c.position, "kept": c.kept, "reason": c.reason,
                                "detail": c.detail, "demos_checked": c.demos_checked, "physics_s": c.physics_s,
                                "setup": c.setup.to_dict()} for c in self.candidates]}


def feasibility_reason(exc: BaseException) -> str:
    """The :data:`REASONS` entry of a feasibility error (from the check that raised it)."""
    text = str(exc)
    return next((why for words, why in _FEASIBILITY_WORDS if words in text), "infeasible (other)")


def draw_layouts(task: str | Task, n: int, seed: int = 0, *, workers: int = 1, max_tries: int | None = None,
                 dist: LayoutDistribution = DEFAULT_DISTRIBUTION, oracle_demos: int | None = None,
                 progress: Callable[[Candidate], None] | None = None) -> DrawResult:
    """``n`` layouts of ``task`` for sweep seed ``seed``, each kept by feasibility and physics (module docstring).

    Args:
        workers: processes for the physical checks (1: in this process).
        max_tries: most candidates (default :func:`max_tries_for`).
        oracle_demos: check only the first this many demonstrations of a candidate (tests; None: all, the
            verdict rule).
        progress: called with every candidate once it is decided.

    Raises:
        LayoutDrawError: ``n`` out of 1..:data:`MAX_LAYOUTS`, a task with layouts of its own, or fewer than
            ``n`` kept in ``max_tries`` candidates (the message counts the refusals by reason).
    """
    base = protocol.resolve_task(task)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= int(n) <= MAX_LAYOUTS:
        raise LayoutDrawError(f"layouts draw: {n!r} layouts; ask for 1..{MAX_LAYOUTS}")
    if not drawable(base):
        raise LayoutDrawError(f"task {base.name!r} plays on layouts of its own ({len(base.setups)} position(s)); "
                              f"layouts are drawn for the tasks on the shared table: "
                              f"{', '.join(drawable_task_names())}")
    n, seed = int(n), int(seed)
    cap = max_tries_for(n) if max_tries is None else int(max_tries)
    if cap < 1:
        raise LayoutDrawError(f"layouts draw: max_tries {max_tries!r}; give at least 1")
    out = DrawResult(base.name, seed, n)
    t0 = time.perf_counter()
    kept: list[Setup] = []
    with tempfile.TemporaryDirectory(prefix="tpinfer-layouts-") as tmp, _Pool(workers) as pool:
        for index in range(1, cap + 1):
            position = len(kept) + 1
            rng = np.random.default_rng(candidate_seed(seed, base.name, index))
            setup = draw_setup(rng, dist, name=f"{base.name} seed {seed} drawn {position} (candidate {index})")
            cand = _judge(base, [*kept, setup], position, index, seed, Path(tmp), pool, oracle_demos)
            out.candidates.append(cand)
            if cand.kept:
                kept.append(setup)
            if progress is not None:
                progress(cand)
            if len(kept) == n:
                break
    out.wall_s = time.perf_counter() - t0
    if len(kept) < n:
        err = LayoutDrawError(f"{base.name} seed {seed}: only {len(kept)} of {n} layouts kept in {cap} candidates "
                              f"(refused: {out.refusal_text()}); ask for fewer layouts or allow more candidates "
                              "(tpinfer-sim layouts draw --max-tries)")
        err.result = out  # what was tried, for a caller that reports it
        raise err
    return out


class _InProcess:
    """A stand-in for a process pool: runs each check here when it is asked for its result."""

    def submit(self, fn, *args):
        return _Deferred(fn, args)


class _Deferred:
    def __init__(self, fn, args) -> None:
        self.fn, self.args = fn, args

    def result(self):
        return self.fn(*self.args)

    def cancel(self) -> bool:
        return True


class _Pool:
    """``workers`` spawned processes (BLAS pinned) for the whole draw, or :class:`_InProcess` for one."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, int(workers or 1))
        self._env = self._ex = None

    def __enter__(self):
        if self.workers == 1:
            return _InProcess()
        self._env = blas_env()
        self._env.__enter__()
        self._ex = ProcessPoolExecutor(max_workers=self.workers, initializer=pin_blas,
                                       mp_context=multiprocessing.get_context("spawn"))
        return self._ex

    def __exit__(self, *exc) -> None:
        if self._ex is not None:
            self._ex.shutdown(wait=True, cancel_futures=True)
            self._env.__exit__(*exc)


def _judge(base: Task, setups: list[Setup], position: int, index: int, seed: int, tmp: Path, pool,
           oracle_demos: int | None) -> Candidate:
    """Feasibility of ``setups[-1]`` as ``position``, then the oracle and the shifted oracle of its demonstrations."""
    setup = setups[-1]
    task = type(base)(**{**dict(base.settings()), "setups": tuple(setups)})
    try:
        protocol.check_layouts(task, [position], seed)
    except TPInferError as exc:  # UnreachableSetupError: reach, table edges, clearance
        return Candidate(index, setup, position, feasibility_reason(exc), " ".join(str(exc).split()))
    path = tmp / f"candidate{index}.json"
    write_layouts(path, setups)
    demos = list(range(1, task.n_demos + 1))[:oracle_demos]
    jobs = [validate.ValidityJob(base.name, position, k, seed, setups=str(path)) for k in demos]
    t0 = time.perf_counter()
    futures = [pool.submit(validate.check_one, job) for job in jobs]
    checked, reason, detail = 0, None, ""
    for fut in futures:
        res = fut.result()
        checked += 1
        if not res["valid"]:
            reason = "oracle fails" if not res["oracle"]["success"] else "shifted oracle succeeds"
            detail = f"demonstration {res['demo']}: {validate.why(res)}"
            for rest in futures:
                rest.cancel()
            break
    return Candidate(index, setup, position, reason, detail, checked, time.perf_counter() - t0)


def write_layouts(path: str | Path, setups: Sequence[Setup]) -> Path:
    """Write ``setups`` as a ``--setups`` file (a JSON list of :meth:`Setup.to_dict`), atomically."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps([s.to_dict() for s in setups], indent=1) + "\n")
    os.replace(tmp, path)
    return path


def drawn_file(folder: str | Path, task: str, seed: int, n: int) -> Path:
    """Where ``eval --layouts draw:N`` keeps the layouts of (task, seed): ``<folder>/<task>_seed<S>_draw<N>.json``."""
    return Path(folder) / f"{task}_seed{int(seed)}_draw{int(n)}.json"


def drawn_layouts_file(folder: str | Path, task: str, seed: int, n: int, *, workers: int = 1,
                       say: Callable[[str], None] | None = None) -> Path:
    """The file of ``n`` drawn layouts of (task, sweep seed) in ``folder``: reused when present, else drawn.

    A drawn file comes with ``<name>.draw.json`` beside it (every candidate, why it was refused, the times).

    Raises:
        LayoutDrawError: too few candidates kept, or a file present that does not hold ``n`` layouts.
        scenarios.layout.setups.SetupFileError: a file present that is not a setups file.
    """
    path = drawn_file(folder, task, seed, n)
    if path.exists():
        have = load_setups(str(path))
        if len(have) != n:
            raise LayoutDrawError(f"{path} holds {len(have)} layouts, not {n}: remove it to draw them again")
        return path
    result = draw_layouts(task, n, seed, workers=workers)
    path.parent.mkdir(parents=True, exist_ok=True)
    log = path.with_name(path.stem + ".draw.json")
    log.write_text(json.dumps(result.to_json(), indent=1) + "\n")
    write_layouts(path, result.setups)
    if say is not None:
        say(f"{result.summary()} -> {path}")
    return path


__all__ = ["LAYOUTS_FOLDER", "MAX_LAYOUTS", "REASONS", "Candidate", "DrawResult", "LayoutDrawError",
           "candidate_seed", "check_exclusive", "draw_layouts", "drawable", "drawable_task_names", "drawn_file",
           "drawn_layouts_file", "feasibility_reason", "max_tries_for", "parse_layouts", "write_layouts"]
