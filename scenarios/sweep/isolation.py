"""Running user code where it cannot take the caller with it: supervised child processes.

A :class:`Supervisor` keeps one child process (``spawn`` context) per worker
slot and hands each a :class:`Job` at a time over a pipe. Whatever the job
does, the caller gets one result dict per job:

- it returns: its result (with the job's identity keys set);
- it raises an ``Exception``: a failure record ``"internal error: ..."``
  (the protocol turns a method's exceptions into its own failures first);
- it raises any other ``BaseException`` (``SystemExit(3)``,
  ``KeyboardInterrupt``, ``GeneratorExit``): ``"method raised SystemExit(3)"``;
- its process dies (``os._exit``, a segfault, the OOM killer):
  ``"method process died (exit code N)"``, and the slot gets a new process;
- it runs past the timeout: the process is killed, ``"timeout after N s"``,
  and the slot gets a new process.

The child processes ignore SIGINT and SIGTERM (a Ctrl-C in a terminal reaches
the whole process group; the parent alone decides to stop, and kills them),
and die with their parent: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on Linux when
started from the main thread, and everywhere a watchdog thread that exits
the child within :data:`WATCHDOG_PERIOD_S` once its parent is gone.

BLAS / OpenMP pools are pinned to one thread in every child (through the
environment before numpy loads, and :mod:`threadpoolctl`).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing.connection import wait as wait_ready
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

from scenarios.episode.record import EpisodeRecord, jsonable
from tpinfer import TPInferError

#: Default per-episode wall-clock limit in [s] (``--episode-timeout``).
DEFAULT_TIMEOUT_S: float = 600.0

#: How often a child checks that its parent is alive, in [s].
WATCHDOG_PERIOD_S: float = 1.0

#: How long a fresh child may take to start (import the project: seconds on a busy machine) before the
#: episode handed to it counts as timed out, in [s]; the episode's own timeout counts from its "ready".
START_TIMEOUT_S: float = 300.0

#: How long a finished sweep waits for an idle child to exit before killing it, in [s].
STOP_GRACE_S: float = 2.0

#: Environment variables that pin BLAS / OpenMP to one thread in a worker.
BLAS_ENV: dict[str, str] = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
}

#: Set to ``1`` to run jobs in the calling process instead: no isolation, no timeout. For a
#: debugger's breakpoint in a method, and tests that monkeypatch the episode's code.
IN_PROCESS_ENV = "TPINFER_SIM_IN_PROCESS"

_PR_SET_PDEATHSIG = 1  # linux/prctl.h

#: What a child sends when it has received (unpickled) a job and starts running it.
_STARTED = "started"
#: What a child sends before the result of a job that left threads or processes running: it ends after the
#: result (its process group with it), and the parent starts a fresh child for the next job.
_RETIRING = "retiring"
#: What a child sends once it is set up (the project imported), before it waits for its first job: a job
#: handed to a child still starting counts its time from here, so a slow start on a busy machine never
#: eats into the episode's timeout.
_READY = "ready"


class IsolationError(TPInferError, ValueError):
    """A supervised run is asked for something it cannot do (a non-positive timeout)."""


@dataclass(frozen=True)
class Job:
    """One call to run in a child process.

    Attributes:
        fn: a module-level function (pickled by reference) returning a dict.
        args, kwargs: its arguments (picklable).
        identity: the episode's identity keys (``task``, ``position``,
            ``demo``, ``method``, ``protocol``, ``seed``, optionally
            ``episode_seed``): set on its result, and the identity of a
            failure record.
        tag: anything the caller wants back with the result (not sent).
    """

    fn: Callable[..., dict[str, Any]]
    args: tuple = ()
    kwargs: dict[str, Any] = field(default_factory=dict)
    identity: dict[str, Any] = field(default_factory=dict)
    tag: Any = field(default=None, compare=False)

    def __getstate__(self) -> dict[str, Any]:
        return {"fn": self.fn, "args": self.args, "kwargs": self.kwargs, "identity": self.identity, "tag": None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached this process (raised by :func:`signals_interrupt`'s handler)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def name(self) -> str:
        """The signal's name, e.g. ``"SIGTERM"``."""
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """The conventional exit status, 128 + the signal number (130 SIGINT, 143 SIGTERM)."""
        return 128 + self.signum


@contextmanager
def signals_interrupt(signums: Iterable[int] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Within the block, each of ``signums`` raises :class:`Interrupted` in the main thread.

    Outside the main thread (where Python cannot install handlers) it does
    nothing. The previous handlers are restored on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {s: signal.getsignal(s) for s in signums}

    def handler(signum: int, frame: Any) -> None:  # noqa: ARG001
        raise Interrupted(signum)

    for s in saved:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in saved.items():
            signal.signal(s, h)


# ---------------------------------------------------------------- results
def failure_record(reason: str, identity: dict[str, Any], wall_time_s: float = 0.0) -> dict[str, Any]:
    """The complete episode record of a job that failed with ``reason`` (every key, success False)."""
    return EpisodeRecord.failed(reason, wall_time_s=wall_time_s, **identity).to_json()


def describe_base_exception(exc: BaseException) -> str:
    """``SystemExit(3)``, ``KeyboardInterrupt()``: the class and its arguments, at most 200 characters."""
    return f"{type(exc).__name__}({', '.join(repr(a) for a in exc.args)})"[:200]


def execute(job: Job, *, here: bool = False) -> dict[str, Any]:
    """Run ``job`` here and turn what it raises into a failure record (see the module docstring).

    With ``here`` (no child process), a ``KeyboardInterrupt`` propagates:
    it may be the user's Ctrl-C.
    """
    t0 = time.perf_counter()
    try:
        out = job.fn(*job.args, **job.kwargs)
        res = out.to_json() if callable(getattr(out, "to_json", None)) else dict(out)  # an EpisodeRecord or a dict
    except Exception as exc:  # a bug below the protocol must not stop the sweep
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        reason = f"internal error: {type(exc).__name__}{': ' + msg if msg else ''}"[:300]
        return failure_record(reason, job.identity, time.perf_counter() - t0)
    except BaseException as exc:  # SystemExit, KeyboardInterrupt, GeneratorExit from user code
        if here and isinstance(exc, KeyboardInterrupt):
            raise
        reason = f"method raised {describe_base_exception(exc)}"
        return failure_record(reason, job.identity, time.perf_counter() - t0)
    res.update(job.identity)
    return jsonable(res)


def exit_text(code: int | None) -> str:
    """``"exit code 1"``, ``"exit code -9, SIGKILL"`` (a negative code is the signal that killed it)."""
    if code is None:
        return "exit code unknown"
    if code < 0:
        try:
            return f"exit code {code}, {signal.Signals(-code).name}"
        except ValueError:
            return f"exit code {code}"
    return f"exit code {code}"


# ---------------------------------------------------------------- the child
def pin_blas() -> None:
    """Limit BLAS / OpenMP pools of this process to one thread (idempotent)."""
    if _PINNED:
        return
    for k, v in BLAS_ENV.items():
        os.environ.setdefault(k, v)
    _PINNED.append(threadpool_limits(limits=1))


_PINNED: list[Any] = []


def die_with_parent(parent_pid: int, pdeathsig: bool) -> None:
    """Make this process exit when ``parent_pid`` is no longer its parent (prctl on Linux + a watchdog)."""
    if pdeathsig and sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still works
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        _kill_self()

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_PERIOD_S)
            if os.getppid() != parent_pid:
                _kill_self()

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def leftovers(threads: set[threading.Thread]) -> list[str]:
    """What a job left running in this child: threads not in ``threads`` (those of the child's start) and
    processes of the child's group (Linux), by name."""
    out = [f"thread {t.name}" for t in threading.enumerate() if t not in threads and t.is_alive()]
    return out + [f"process {pid}" for pid in group_members(exclude=os.getpid())]


def group_members(exclude: int | None = None) -> list[int]:
    """The live processes of this process' group but ``exclude`` (read from /proc; [] where there is none)."""
    pgid, out = os.getpgid(0), []
    try:
        entries = os.listdir("/proc")
    except OSError:
        return out
    for entry in entries:
        if not entry.isdigit() or int(entry) == exclude:
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(entry))
    return out


def _end_group() -> None:
    """Kill this child's process group (what its job started, and the child itself): the parent starts a fresh
    child for the next job."""
    sys.stdout.flush()
    if hasattr(os, "killpg"):
        os.killpg(os.getpgid(0), signal.SIGKILL)
    _kill_self()


def _kill_self() -> None:
    """End this process at once (no cleanup: the parent that would have read its results is gone)."""
    os.kill(os.getpid(), getattr(signal, "SIGKILL", signal.SIGTERM))


def child_main(conn: Any, parent_pid: int, pdeathsig: bool) -> None:
    """The loop of a worker process: receive a :class:`Job`, send its result, until ``None`` or EOF.

    The child leads a process group of its own (what a method starts belongs to it, and dies with it:
    :meth:`Worker.kill`). After each job it goes back to the working folder it started in; a job that
    left threads or processes running ends the child (after its result is sent: the parent starts a
    fresh one), so nothing of one episode carries into the next.
    """
    die_with_parent(parent_pid, pdeathsig)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    if hasattr(os, "setpgid"):
        os.setpgid(0, 0)
    pin_blas()
    home, threads = os.getcwd(), set(threading.enumerate())
    conn.send(_READY)
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        conn.send(_STARTED)
        res = execute(job)
        os.chdir(home)
        retire = bool(leftovers(threads))
        try:
            if retire:
                conn.send(_RETIRING)
            conn.send(res)
        except (EOFError, OSError):
            return
        except Exception as exc:  # a result that does not pickle
            conn.send(failure_record(f"internal error: result cannot be sent ({type(exc).__name__})",
                                     job.identity))
        if retire:
            _end_group()


@contextmanager
def blas_env() -> Iterator[None]:
    """Set :data:`BLAS_ENV` in this process' environment (inherited by spawned children), then restore."""
    saved = {k: os.environ.get(k) for k in BLAS_ENV}
    os.environ.update(BLAS_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# ---------------------------------------------------------------- the parent
class Worker:
    """One supervised child process and the job it runs (the parent's side)."""

    def __init__(self, ctx: Any, timeout: float | None) -> None:
        self.ctx, self.timeout = ctx, timeout
        self.proc: Any = None
        self.conn: Any = None
        self.job: Job | None = None
        self.started = 0.0
        self.ready = False
        self.retiring = False

    def start(self) -> None:
        """Start a fresh child process."""
        parent_conn, child_conn = self.ctx.Pipe()
        pdeathsig = threading.current_thread() is threading.main_thread()
        proc = self.ctx.Process(target=child_main, args=(child_conn, os.getpid(), pdeathsig),
                                name="tpinfer-episode", daemon=False)
        with blas_env():
            proc.start()
        child_conn.close()
        self.proc, self.conn, self.job, self.ready, self.retiring = proc, parent_conn, None, False, False

    def submit(self, job: Job) -> None:
        """Hand ``job`` to the child (a child that died while idle is replaced first)."""
        try:
            self.conn.send(job)
        except (BrokenPipeError, EOFError, ConnectionResetError):
            self.restart()
            self.conn.send(job)
        self.job, self.started = job, time.monotonic()

    def deadline(self) -> float | None:
        """Monotonic time in [s] at which the running job times out (None: no limit or idle).

        Counted from the child's latest "ready" or "started" message; before a fresh child is ready,
        from the hand-over with at least :data:`START_TIMEOUT_S` (a child that hangs while starting
        times out too, and a slow start on a busy machine never eats into the episode's time).
        """
        if self.job is None or not self.timeout:
            return None
        return self.started + (self.timeout if self.ready else max(self.timeout, START_TIMEOUT_S))

    def finish(self) -> tuple[Job, dict[str, Any]] | None:
        """The running job and its result once the pipe or the process sentinel is ready.

        None when the message was the child's "started" (the job's clock
        restarts then: a fresh child's start-up and imports do not count).
        """
        job, res = self.job, None
        if self.conn.poll():
            try:
                res = self.conn.recv()
            except (EOFError, OSError):
                res = None
        if res in (_READY, _STARTED):
            self.started, self.ready = time.monotonic(), True
            return None
        if res == _RETIRING:
            self.retiring = True
            return None
        if res is None:
            self.proc.join(timeout=5.0)
            res = failure_record(f"method process died ({exit_text(self.proc.exitcode)})", job.identity,
                                 time.monotonic() - self.started)
            self.restart()
        elif self.retiring:  # the job left threads or processes: its child ends, a fresh one takes the next job
            self.restart()
        self.job = None
        return job, res

    def expire(self) -> tuple[Job, dict[str, Any]]:
        """Kill the child of a job past its deadline; its failure record; a fresh child."""
        job = self.job
        limit = self.timeout if self.ready else max(self.timeout, START_TIMEOUT_S)
        what = "" if self.ready else " (the worker process did not start)"
        res = failure_record(f"timeout after {limit:g} s{what}", job.identity, time.monotonic() - self.started)
        self.restart()
        return job, res

    def restart(self) -> None:
        """Kill the child (if alive) and start a new one."""
        self.kill()
        self.start()

    def kill(self) -> None:
        """SIGKILL the child and its process group (what its job started) and wait for it."""
        if self.proc is not None and self.proc.pid is not None and hasattr(os, "killpg"):
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        if self.proc is not None and self.proc.is_alive():
            self.proc.kill()
        if self.proc is not None:
            self.proc.join(timeout=5.0)
        if self.conn is not None:
            self.conn.close()
        self.job = None

    def stop(self) -> None:
        """Ask an idle child to exit (a busy one is killed)."""
        if self.job is None and self.proc is not None and self.proc.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass


class Supervisor:
    """``n`` worker slots, each a supervised child process; jobs run one at a time per slot."""

    def __init__(self, n: int, timeout: float | None) -> None:
        if timeout is not None and not timeout > 0:
            raise IsolationError(f"the episode timeout must be a positive number of seconds or None, got {timeout!r}")
        ctx = multiprocessing.get_context("spawn")
        self.workers = [Worker(ctx, timeout) for _ in range(max(1, int(n)))]

    def start(self) -> None:
        """Start every slot's child (they import in parallel)."""
        for w in self.workers:
            w.start()

    def idle(self) -> list[Worker]:
        """The slots without a job."""
        return [w for w in self.workers if w.job is None]

    def busy(self) -> list[Worker]:
        """The slots running a job."""
        return [w for w in self.workers if w.job is not None]

    def collect(self) -> list[tuple[Job, dict[str, Any]]]:
        """Wait until at least one running job ends (result, death or timeout); those jobs and results."""
        busy = self.busy()
        if not busy:
            return []
        handles: dict[Any, Worker] = {}
        for w in busy:
            handles[w.conn] = w
            handles[w.proc.sentinel] = w
        deadlines = [d for d in (w.deadline() for w in busy) if d is not None]
        wait_s = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
        ready = wait_ready(list(handles), timeout=wait_s)
        ended = list(dict.fromkeys(handles[h] for h in ready))
        out = [r for r in (w.finish() for w in ended) if r is not None]
        now = time.monotonic()
        out += [w.expire() for w in busy if w not in ended and (w.deadline() or float("inf")) <= now]
        return out

    def close(self, graceful: bool = True) -> None:
        """End every child: idle ones are asked to exit (``graceful``), the rest are killed."""
        if graceful:
            for w in self.workers:
                w.stop()
            end = time.monotonic() + STOP_GRACE_S
            for w in self.workers:
                if w.proc is not None:
                    w.proc.join(timeout=max(0.0, end - time.monotonic()))
        for w in self.workers:
            w.kill()


def run_jobs(jobs: Iterable[Job], n_workers: int, timeout: float | None) -> Iterator[tuple[Job, dict[str, Any]]]:
    """Run ``jobs`` on ``n_workers`` supervised child processes; yield (job, result) as each ends.

    Every job gives exactly one result (see the module docstring). Closing
    the generator, or an exception in it (SIGINT / SIGTERM as
    :class:`Interrupted`), kills the children at once.
    """
    queue = deque(jobs)
    if not queue:
        return
    if in_process():
        yield from _run_here(queue)
        return
    sup = Supervisor(min(n_workers, len(queue)), timeout)
    graceful = False
    try:
        sup.start()
        while queue or sup.busy():
            for w in sup.idle():
                if queue:
                    w.submit(queue.popleft())
            yield from sup.collect()
        graceful = True
    finally:
        sup.close(graceful=graceful)


def in_process() -> bool:
    """Whether :data:`IN_PROCESS_ENV` asks for jobs to run in this process (no isolation)."""
    return os.environ.get(IN_PROCESS_ENV, "").strip() not in ("", "0")


def _run_here(jobs: Iterable[Job]) -> Iterator[tuple[Job, dict[str, Any]]]:
    with threadpool_limits(limits=1):
        for job in jobs:
            yield job, execute(job, here=True)


def run_isolated(job: Job, timeout: float | None) -> dict[str, Any]:
    """Run one job in a fresh child process; its result (or failure record)."""
    for _, res in run_jobs([job], 1, timeout):
        return res
    raise AssertionError("run_jobs gave no result")  # pragma: no cover


_RESIDENT: list[Supervisor] = []


def run_resident(job: Job, timeout: float | None) -> dict[str, Any]:
    """Run ``job`` in this process' resident child (started on first use, replaced when it dies).

    For executors whose own workers are long-lived (a Ray worker process):
    the user's code runs one level further down, so a crash, a hang or a
    ``SystemExit`` costs the child, never the executor's worker.
    """
    if not _RESIDENT:
        sup = Supervisor(1, timeout)
        sup.start()
        _RESIDENT.append(sup)
    sup = _RESIDENT[0]
    for w in sup.workers:
        w.timeout = timeout
    sup.workers[0].submit(job)
    while True:
        for _, res in sup.collect():
            return res
