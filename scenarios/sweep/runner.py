"""The sweep runner: tasks x positions x demos x protocols x methods, in parallel, resumable.

Results are appended to ``DIR/results.jsonl`` one episode per line as they
finish (one ``write`` of the whole line, then ``flush`` and ``os.fsync``), so
a killed sweep loses at most the episodes in flight and leaves at most one
torn last line, which :func:`load_results` ignores. Started again with the
same arguments, the sweep skips every episode already in the file (the key
is the episode identity and the sweep seed).

Each episode's seeds are derived from the sweep seed and its identity
(:func:`scenarios.protocol.episode_seed`), so the same arguments give the
same results on one or many workers and in any order (wall times aside).

Every episode runs in a supervised child process (:mod:`scenarios.isolation`),
on every executor: a method that raises, calls ``sys.exit``, kills its
process or hangs past the episode timeout gives that episode a failure
record (written like any result, so a restart skips it) and the sweep goes
on. Backends: ``local`` (one child process of the ``spawn`` context per
worker slot, replaced when it dies or times out; BLAS pinned to one thread)
and ``ray`` (each episode a Ray task that runs it in its Ray worker's own
resident child, on ``ray.init()``'s cluster: a local one, or ``RAY_ADDRESS``).

One sweep at a time writes a folder: :class:`FolderLock` (``DIR/.sweep.lock``)
is held for the whole sweep, ``--fresh`` and the torn-line repair included.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import closing, contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.episode import protocol as protocol
from scenarios.episode.record import jsonable
from scenarios.methods import MethodImportError, check_method
from scenarios.sweep import isolation as isolation
from scenarios.sweep.isolation import BLAS_ENV, DEFAULT_TIMEOUT_S, pin_blas
from tpinfer import DataFileError, TPInferError

__all__ = ["BLAS_ENV", "DEFAULT_TIMEOUT_S", "EXECUTORS", "KEY_FIELDS", "LOCK_FILE", "RESULTS_FILE",
           "EpisodeSpec", "FolderLock", "ResultsWriter", "SweepError", "SweepLockedError", "available_cores",
           "discard_results", "episode_job", "jsonable", "load_results", "pin_blas", "plan_sweep",
           "result_key", "run_isolated_episode", "run_sweep", "worker_count"]

#: File of the raw results inside a sweep's output folder.
RESULTS_FILE = "results.jsonl"

#: The lock file of a sweep's output folder (held by the one sweep writing it).
LOCK_FILE = ".sweep.lock"

#: Result keys that identify an episode (with the sweep seed).
KEY_FIELDS: tuple[str, ...] = ("task", "position", "demo", "protocol", "method", "seed")

#: Executors :func:`run_sweep` knows.
EXECUTORS: tuple[str, ...] = ("local", "ray")

EpisodeFn = Callable[..., dict[str, Any]]


class SweepError(TPInferError, RuntimeError):
    """A sweep cannot run as asked (bad executor, bad workers or timeout, missing Ray)."""


class SweepLockedError(SweepError):
    """Another sweep holds the output folder's lock."""


@dataclass(frozen=True, order=True)
class EpisodeSpec:
    """The identity of one episode of a sweep (positions and demos 1-based)."""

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

    @property
    def key(self) -> tuple:
        """The resume key: identity, sweep seed and the demonstrations' source."""
        return (self.task, self.position, self.demo, self.protocol, self.method, self.seed,
                *(getattr(self, k) for k in SOURCE_FIELDS))

    def options(self) -> dict[str, Any]:
        """The episode function's keyword arguments beyond the identity (only those set)."""
        return {k: getattr(self, k) for k in SOURCE_FIELDS if getattr(self, k) is not None}


#: Record keys, beyond :data:`KEY_FIELDS`, that tell episodes of different demonstration sources apart.
SOURCE_FIELDS: tuple[str, ...] = ("data", "setups", "vary", "observe", "replan_hz")


def result_key(result: dict[str, Any]) -> tuple:
    """The resume key of a result dict (see :attr:`EpisodeSpec.key`; records without a source: the generator)."""
    return tuple(result[k] for k in KEY_FIELDS) + tuple(result.get(k) for k in SOURCE_FIELDS)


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
) -> list[EpisodeSpec]:
    """Every episode of a sweep, in a fixed order (seed, task, position, demo, protocol, method).

    ``positions`` / ``demos`` default to all of each task (those of ``data``
    when given, those of the ``setups`` file when given); given, each task runs
    those it has (signature has one setup) and a number no task has is an
    error. ``seed`` may be a list (several demonstration seeds in one sweep);
    ``vary`` a list of ``"NAME=VALUE"`` (one variability of the generator per
    value: the robustness yardstick); ``observe`` a list of observed fractions
    in (0, 1] (``--observe``: online interaction, :mod:`scenarios.online`).
    Unknown tasks, methods or protocols raise a :class:`tpinfer.TPInferError`
    subclass before anything runs.
    """
    if not tasks or not methods or not protocols:
        raise protocol.EpisodeSpecError("a sweep needs at least one task, one method and one protocol")
    methods = [_checked_method(m) for m in _unique(methods)]
    for p in protocols:
        if p not in protocol.PROTOCOLS:
            raise protocol.EpisodeSpecError(f"unknown protocol {p!r}; choose from {', '.join(protocol.PROTOCOLS)}")
    seeds = [int(seed)] if isinstance(seed, int | np.integer) else [int(s) for s in _unique(seed)]
    varies = [None] if not vary else list(_unique(vary))
    observes = [None] if not observe else [protocol.check_observe(f, replan_hz) for f in _unique(observe)]
    for v in varies:
        if v is not None:
            protocol.variability_setting(v)  # a bad NAME=VALUE is an error before anything runs
    tasks_ = [protocol.resolve_task(name, setups) for name in _unique(tasks)]
    grid = {t.name: _task_grid(t, seeds[0], data) for t in tasks_}
    for what, given, i in (("position", positions, 0), ("demonstration", demos, 1)):
        for x in given or ():
            if not any(x in g[i] for g in grid.values()):
                have = ", ".join(f"{t} {_ranges(g[i])}" for t, g in grid.items())
                raise protocol.EpisodeSpecError(f"{what} {x} is out of range for every task asked ({have})")
    specs = []
    for s, v in ((s, v) for v in varies for s in seeds):
        for task in tasks_:
            pos, dem = grid[task.name]
            for p in (pos if positions is None else [x for x in _unique(positions) if x in pos]):
                for d in (dem if demos is None else [x for x in _unique(demos) if x in dem]):
                    for proto in _unique(protocols):
                        if proto == "test3" and len(pos) < 2:
                            continue  # leave-one-position-out needs two positions (signature has one)
                        specs.extend(EpisodeSpec(task.name, int(p), int(d), proto, m, s, data, setups, v, f,
                                                 replan_hz if f is not None and f < 1.0 else None)
                                     for f in observes for m in methods)
    return specs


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


def load_results(path: str | Path, *, repair: bool = False) -> list[dict[str, Any]]:
    """The results in a ``results.jsonl`` file ([] when it does not exist).

    A torn last line (a sweep killed while writing) is ignored, and with
    ``repair`` cut off the file so appending starts on a fresh line. A
    corrupt line elsewhere raises :class:`tpinfer.DataFileError`.
    """
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    results, good = [], 0
    lines = data.split(b"\n")
    for i, line in enumerate(lines):
        last = i == len(lines) - 1
        if not line.strip():
            if not last:
                good += len(line) + 1
            continue
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict) or any(k not in rec for k in KEY_FIELDS):
                raise ValueError("not a result record")
        except ValueError as exc:
            if last or all(not rest.strip() for rest in lines[i + 1:]):
                break  # torn last line: absent
            raise DataFileError(
                f"{path}: line {i + 1} is not a complete result ({exc}); delete that line or the file"
            ) from None
        if last:  # complete JSON but no newline: written, not yet terminated; keep and terminate
            results.append(rec)
            good = len(data)
            if repair:
                with open(path, "ab") as fh:
                    fh.write(b"\n")
                    fh.flush()
                    os.fsync(fh.fileno())
            return results
        results.append(rec)
        good += len(line) + 1
    if repair and good < len(data):
        with open(path, "r+b") as fh:
            fh.truncate(good)
            fh.flush()
            os.fsync(fh.fileno())
    return results


class FolderLock:
    """The exclusive lock of a sweep's output folder (``DIR/.sweep.lock``, :func:`fcntl.flock`).

    Held for the whole sweep (``--fresh``, repairing and appending to the
    results, the report), so a second sweep on the same folder is refused
    with :class:`SweepLockedError` instead of writing beside it. The lock
    file holds the owner's process id; the OS releases the lock when the
    process ends, however it ends. Without :mod:`fcntl` (Windows) there is no
    lock.
    """

    def __init__(self, out_dir: str | Path) -> None:
        self.dir = Path(out_dir)
        self.path = self.dir / LOCK_FILE
        self._fh: Any = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fh is not None

    def acquire(self) -> FolderLock:
        """Take the lock, or raise :class:`SweepLockedError` at once (never waits)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+")  # noqa: SIM115  (closed in release())
        try:
            import fcntl
        except ImportError:  # Windows: no advisory lock
            self._fh = fh
            return self
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise SweepLockedError(f"{self.dir} is in use by another sweep{self._owner()}; "
                                   "wait for it to finish or choose another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        self._fh = fh
        return self

    def _owner(self) -> str:
        try:
            pid = self.path.read_text().strip()
        except OSError:
            return ""
        return f" (process {pid})" if pid.isdigit() else ""

    def release(self) -> None:
        """Let the lock go (closing the file releases it)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


@contextmanager
def _held(lock: FolderLock | None, out: Path) -> Iterator[FolderLock]:
    """``lock`` when the caller holds it for ``out``; else the folder's lock, taken for the block."""
    if lock is not None:
        if not lock.held or lock.dir.resolve() != out.resolve():
            raise SweepError(f"run_sweep: the lock given is not held on {out}")
        yield lock
        return
    with FolderLock(out) as own:
        yield own


def discard_results(lock: FolderLock) -> None:
    """Delete the folder's ``results.jsonl`` (``--fresh``); only with its :class:`FolderLock` held."""
    if not lock.held:
        raise SweepError(f"{lock.dir}: the results may only be discarded under the folder's lock")
    (lock.dir / RESULTS_FILE).unlink(missing_ok=True)


class ResultsWriter:
    """Appends result dicts to a JSONL file, one complete line per ``write``, fsynced."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "ab")  # noqa: SIM115  (closed in close())
        try:
            import fcntl
        except ImportError:  # Windows: no advisory lock
            return
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.close()
            raise SweepError(
                f"{self.path} is being written by another sweep; wait for it or choose another --out"
            ) from None

    def append(self, result: dict[str, Any]) -> None:
        line = json.dumps(jsonable(result), sort_keys=True, allow_nan=False).encode() + b"\n"
        self._fh.write(line)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_sweep(
    specs: Sequence[EpisodeSpec],
    out_dir: str | Path,
    *,
    workers: int | None = None,
    executor: str = "local",
    progress: bool = True,
    episode_fn: EpisodeFn | None = None,
    episode_timeout: float | None = DEFAULT_TIMEOUT_S,
    fresh: bool = False,
    lock: FolderLock | None = None,
) -> list[dict[str, Any]]:
    """Run every episode of ``specs`` not yet in ``out_dir/results.jsonl``; return all their results.

    Args:
        specs: the episodes (:func:`plan_sweep`).
        out_dir: output folder; created if needed.
        workers: worker processes (local) or concurrent tasks (ray); default
            all cores. Capped at the cores available and the episodes to run
            (a one-line note on stderr says so).
        executor: ``"local"`` or ``"ray"``.
        progress: show a tqdm progress bar with ETA on stderr.
        episode_fn: a module-level function with the signature of
            :func:`scenarios.protocol.run_episode` (default).
        episode_timeout: wall-clock limit of one episode in [s]; None: none.
        fresh: discard the results already in the folder first.
        lock: the caller's :class:`FolderLock` on ``out_dir`` (held); without
            it the sweep takes the lock itself.

    Returns the results of ``specs`` (previously done and new) in ``specs``
    order. Every episode runs in a supervised child process (on every
    executor): an exception, a ``SystemExit``, a crash of the process or a
    timeout becomes that episode's failure record and the sweep goes on.
    """
    fn = _check_run_args(executor, workers, episode_fn, episode_timeout)
    out = Path(out_dir)
    with _held(lock, out) as held:
        if fresh:
            discard_results(held)
        path = out / RESULTS_FILE
        wanted = {s.key: s for s in specs}
        done = {result_key(r): r for r in load_results(path, repair=True) if result_key(r) in wanted}
        todo = [s for s in wanted.values() if s.key not in done]
        bar = _progress(len(wanted), len(done), progress)
        try:
            with ResultsWriter(path) as writer, closing(_stream(todo, fn, executor, workers, episode_timeout)) as st:
                for res in st:
                    writer.append(res)
                    done[result_key(res)] = res
                    bar.update(1)
        finally:
            bar.close()
    return [done[s.key] for s in specs if s.key in done]


def _check_run_args(executor: str, workers: int | None, episode_fn: EpisodeFn | None,
                    timeout: float | None) -> EpisodeFn:
    """The episode function, after checking the executor, workers and timeout (:class:`SweepError`)."""
    if executor not in EXECUTORS:
        raise SweepError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be at least 1, got {workers}")
    if timeout is not None and not (isinstance(timeout, int | float) and math.isfinite(timeout) and timeout > 0):
        raise SweepError(f"--episode-timeout must be a positive number of seconds (or none), got {timeout!r}")
    fn = episode_fn or protocol.run_episode
    try:
        pickle.dumps(fn)
    except Exception as exc:
        raise SweepError(f"episode_fn {fn!r} must be a module-level function: it runs in a child process "
                         f"({type(exc).__name__})") from None
    return fn


def _stream(todo: Sequence[EpisodeSpec], fn: EpisodeFn, executor: str, workers: int | None,
            timeout: float | None) -> Iterator[dict[str, Any]]:
    """The results of ``todo`` as they finish, on the executor asked (records never claim a video)."""
    jobs = [episode_job(s, fn) for s in todo]
    if executor == "ray":
        stream = _run_ray(jobs, min(workers or len(jobs), max(len(jobs), 1)), timeout)
    else:
        stream = (res for _, res in isolation.run_jobs(jobs, worker_count(workers, len(jobs)), timeout))
    try:
        for res in stream:
            if "video" in res:
                res["video"] = None  # a sweep renders nothing
            yield res
    finally:
        close = getattr(stream, "close", None)
        if close is not None:
            close()


def episode_job(spec: EpisodeSpec, fn: EpisodeFn, **kwargs: Any) -> isolation.Job:
    """The :class:`scenarios.isolation.Job` of one episode: ``fn(task, position, demo, method, protocol, seed)``."""
    identity = {**asdict(spec), "episode_seed": protocol.episode_seed(
        spec.seed, spec.task, spec.position, spec.demo, spec.protocol, spec.method)}
    return isolation.Job(fn, (spec.task, spec.position, spec.demo, spec.method, spec.protocol, spec.seed),
                         {**spec.options(), **kwargs}, identity, tag=spec)


def run_isolated_episode(spec: EpisodeSpec, *, video: str | None = None,
                         timeout: float | None = DEFAULT_TIMEOUT_S,
                         episode_fn: EpisodeFn | None = None) -> dict[str, Any]:
    """One episode (``run``) in a child process: its result, or a failure record on a crash or timeout."""
    fn = _check_run_args("local", 1, episode_fn, timeout)
    return isolation.run_isolated(episode_job(spec, fn, video=video), timeout)


def worker_count(requested: int | None, pending: int) -> int:
    """Local worker processes for ``pending`` episodes: ``requested`` (default all cores), capped.

    Capped at :func:`available_cores` and ``pending``; a request above the
    cap is said in one line on stderr.
    """
    cores = available_cores()
    n = max(1, min(requested or cores, cores, max(pending, 1)))
    if requested is not None and requested > n and pending > 0:
        print(f"tpinfer-sim: --workers {requested} capped to {n} ({cores} core(s) available, "
              f"{pending} episode(s) to run)", file=sys.stderr)
    return n


def available_cores() -> int:
    """CPU cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


def _run_ray(jobs: Sequence[isolation.Job], workers: int, timeout: float | None) -> Iterator[dict[str, Any]]:
    """The results of ``jobs`` as Ray tasks, each in its Ray worker's resident child process."""
    ray = _import_ray()
    started = not ray.is_initialized()
    if started:
        import logging

        ray.init(address=os.environ.get("RAY_ADDRESS"), runtime_env={"env_vars": dict(isolation.BLAS_ENV)},
                 log_to_driver=False, logging_level=logging.WARNING)
    remote = ray.remote(num_cpus=1, max_retries=0)(isolation.run_resident)
    limit = 2 * workers
    queue = list(jobs)
    inflight: dict[Any, isolation.Job] = {}
    try:
        while queue or inflight:
            while queue and len(inflight) < limit:
                job = queue.pop(0)
                inflight[remote.remote(job, timeout)] = job
            ready, _ = ray.wait(list(inflight), num_returns=1)
            job = inflight.pop(ready[0])
            try:
                yield ray.get(ready[0])
            except ray.exceptions.RayError as exc:  # the Ray worker itself died (OOM, node lost)
                yield isolation.failure_record(f"method process died (Ray: {type(exc).__name__})", job.identity)
    finally:
        for ref in inflight:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise SweepError(
            "--executor ray needs Ray: pip install 'tpinfer-sim[ray]' (or pip install ray)"
        ) from exc
    return ray


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="episodes", unit="ep", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True, smoothing=0.05)


def _unique(items: Iterable) -> list:
    seen: list = []
    for x in items:
        if x not in seen:
            seen.append(x)
    return seen
