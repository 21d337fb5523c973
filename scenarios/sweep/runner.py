"""The sweep runner: tasks x positions x demos x protocols x methods, in parallel, resumable.

Results are appended (:mod:`scenarios.sweep.store`) to ``DIR/results.jsonl`` one episode per line as they
finish (one ``write`` of the whole line, then ``flush`` and ``os.fsync``), so
a killed sweep loses at most the episodes in flight and leaves at most one
torn last line, which :func:`load_results` ignores. Started again with the
same arguments, the sweep skips every episode already in the file (the key
is the episode identity and the sweep seed).

Each episode's seeds are derived from the sweep seed and its identity
(:func:`scenarios.episode.episode_seed`), so the same arguments give the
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

import logging
import math
import os
import pickle
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import closing
from dataclasses import asdict
from pathlib import Path
from typing import Any

from tqdm import tqdm

from scenarios import episode as protocol
from scenarios.episode import EpisodeSpec
from scenarios.sweep import isolation
from scenarios.sweep.isolation import DEFAULT_TIMEOUT_S
from scenarios.sweep.store import (
    RESULTS_FILE,
    FolderLock,
    ResultsWriter,
    SweepError,
    discard_results,
    held,
    load_results,
    result_key,
)

#: Executors :func:`run_sweep` knows.
EXECUTORS: tuple[str, ...] = ("local", "ray")

EpisodeFn = Callable[..., dict[str, Any]]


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
            :func:`scenarios.episode.run_episode` (default).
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
    with held(lock, out) as own:
        if fresh:
            discard_results(own)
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


def _progress(total: int, initial: int, enabled: bool) -> tqdm:
    return tqdm(total=total, initial=initial, desc="episodes", unit="ep", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True, smoothing=0.05)


__all__ = ["EXECUTORS", "available_cores", "episode_job", "run_isolated_episode", "run_sweep", "worker_count"]
