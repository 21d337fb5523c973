"""The results of a sweep's folder: the resumable ``results.jsonl`` and the folder's lock.

Results are appended to ``DIR/results.jsonl`` one episode per line as they
finish (one ``write`` of the whole line, then ``flush`` and ``os.fsync``), so
a killed sweep loses at most the episodes in flight and leaves at most one
torn last line, which :func:`load_results` ignores. Started again with the
same arguments, the sweep skips every episode already in the file (the key
is the episode identity and the sweep seed, :func:`result_key`).

One sweep at a time writes a folder: :class:`FolderLock` (``DIR/.sweep.lock``)
is held for the whole sweep, ``--fresh`` and the torn-line repair included.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # Windows: no advisory locks
    fcntl = None

from scenarios.episode import KEY_FIELDS, SOURCE_FIELDS, EpisodeRecord, RecordError, jsonable
from tpinfer import DataFileError, TPInferError

#: File of the raw results inside a sweep's output folder.
RESULTS_FILE = "results.jsonl"

#: The lock file of a sweep's output folder (held by the one sweep writing it).
LOCK_FILE = ".sweep.lock"


class SweepError(TPInferError, RuntimeError):
    """A sweep cannot run as asked (bad executor, bad workers or timeout, missing Ray)."""


class SweepLockedError(SweepError):
    """Another sweep holds the output folder's lock."""


def result_key(result: dict[str, Any]) -> tuple:
    """The resume key of a result dict (see :attr:`scenarios.episode.EpisodeSpec.key`; records without a
    source: the generator)."""
    return tuple(result[k] for k in KEY_FIELDS) + tuple(result.get(k) for k in SOURCE_FIELDS)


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
        try:
            EpisodeRecord.from_json(rec)
        except RecordError as exc:
            raise DataFileError(f"{path}: line {i + 1} is not a valid episode record ({exc}); delete that line (the "
                                "episode runs again) or the file") from None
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
        if fcntl is None:  # Windows: no advisory lock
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
def held(lock: FolderLock | None, out: Path) -> Iterator[FolderLock]:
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
        if fcntl is None:  # Windows: no advisory lock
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


__all__ = ["LOCK_FILE", "RESULTS_FILE", "FolderLock", "ResultsWriter", "SweepError", "SweepLockedError",
           "discard_results", "held", "load_results", "result_key"]
