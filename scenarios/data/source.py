"""Demonstrations from data files: the ``--data`` source of ``run``, ``eval`` and ``validate``.

Recorded and generated demonstrations enter the protocol through the same
door, the npz data file (:mod:`scenarios.data.npz`): ``tpinfer-sim demos``
writes one from the generator, ``tpinfer-sim import`` from motion-capture
recordings. ``--data`` names a file or a folder of them (every ``*.npz``
inside, in name order). Each demonstration must carry its task instance
(:mod:`scenarios.layout.instance`), which says which task, position and
demonstration number it is and how to replay it; the positions and
demonstration numbers of an episode are those of the file.

Files are read once per process (keyed by path, size and modification time).
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from scenarios.data.npz import load_demos
from scenarios.layout.instance import InstanceError, instance_of
from tpinfer import DataFileError, Demonstration

_CACHE: OrderedDict[tuple, tuple[tuple[str, int, int, Demonstration], ...]] = OrderedDict()
_CACHE_SIZE = 8


def data_files(data: str | Path) -> list[Path]:
    """The npz files of a ``--data`` argument (a file, or a folder's ``*.npz`` in name order)."""
    p = Path(data)
    if p.is_dir():
        files = sorted(p.glob("*.npz"))
        if not files:
            raise DataFileError(f"--data {str(data)!r}: the folder holds no .npz data file; write one with "
                                "`tpinfer-sim demos TASK --out FILE.npz` or `tpinfer-sim import`")
        return files
    if not p.is_file():
        raise DataFileError(f"--data {str(data)!r}: no such file or folder")
    return [p]


def _entries(data: str | Path) -> tuple[tuple[str, int, int, Demonstration], ...]:
    """(task, position, demo, demonstration) of every demonstration of the data, cached."""
    files = data_files(data)
    key = tuple((str(f.resolve()), f.stat().st_size, f.stat().st_mtime_ns) for f in files)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    out = []
    for f in files:
        for i, demo in enumerate(load_demos(f)):
            try:
                inst = instance_of(demo)
            except InstanceError as exc:
                raise DataFileError(f"{str(f)!r}, demonstration {i}: {exc}") from None
            out.append((inst.task, inst.position, inst.demo, demo))
    seen: dict[tuple[str, int, int], int] = {}
    for n, (task, pos, k, _) in enumerate(out):
        if (task, pos, k) in seen:
            raise DataFileError(f"--data {str(data)!r}: {task} position {pos} demonstration {k} appears twice; "
                                "give each demonstration of a position its own number")
        seen[(task, pos, k)] = n
    entries = tuple(out)
    _CACHE[key] = entries
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return entries


def tasks_in(data: str | Path) -> list[str]:
    """The task names of the demonstrations in the data, sorted."""
    return sorted({t for t, _, _, _ in _entries(data)})


def positions(data: str | Path, task: str) -> list[int]:
    """The position numbers of ``task`` in the data, sorted ([] when the data holds none of it)."""
    return sorted({p for t, p, _, _ in _entries(data) if t == task})


def position_demos(data: str | Path, task: str, position: int) -> dict[int, Demonstration]:
    """``{demo number: demonstration}`` of ``task`` at ``position`` in the data, in demo-number order.

    Raises:
        DataFileError: the data holds no demonstration of that task and position.
    """
    found = {k: d for t, p, k, d in _entries(data) if t == task and p == int(position)}
    if not found:
        have = positions(data, task)
        where = f"positions {', '.join(map(str, have))}" if have else "no demonstration of it"
        raise DataFileError(f"--data {str(data)!r}: no {task} demonstrations at position {position} (it holds "
                            f"{where}; tasks in the data: {', '.join(tasks_in(data))})")
    return dict(sorted(found.items()))
