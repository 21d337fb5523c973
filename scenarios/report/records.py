"""Stored episode records compared: two record files field by field, and records run again under this code.

- :func:`compare_records`: two sweeps' records matched on their resume key
  (identity, seed and the demonstrations' source), every field compared but
  the timings (:data:`scenarios.episode.TIMING_KEYS`) and ``code_version``
  (which code wrote a record is provenance, not an outcome).
- :func:`rerun_record`: one stored record's episode run again
  (:func:`scenarios.episode.run_episode`, with its own task, position,
  demonstration, method, protocol, seed and source); the physical outcome
  (success and every predicate) is the same or not, and the task-point error
  and tracking RMSE move by how much. After a change of the numerics only:
  the same outcomes and physics steps, task-point errors equal to ~1e-16 m,
  and tracking RMSEs that differ from the 3rd or 4th significant digit on,
  because the contact simulation carries a 1e-16 m change of the plan into
  the arm's path.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.episode import SOURCE_FIELDS, TIMING_KEYS, run_episode
from scenarios.report.studies import StudyError, find_root, get_study, load_index
from scenarios.sweep import RESULTS_FILE, load_results, result_key

#: Keys never compared: the timings, and which code wrote the record.
NOT_COMPARED: frozenset[str] = TIMING_KEYS | {"code_version"}


def records_path(where: str | Path) -> Path:
    """The records file of ``where``: a ``results.jsonl``, a folder holding one, or a study's id."""
    path = Path(where)
    if path.is_dir():
        path = path / RESULTS_FILE
    if path.is_file():
        return path
    if not Path(where).suffix and "/" not in str(where):
        try:
            return get_study(load_index(find_root()), str(where)).records_path()
        except StudyError:
            pass
    raise StudyError(f"no records at {str(where)!r}: give a results.jsonl, a folder holding one, or a study id")


def load_records(where: str | Path) -> list[dict[str, Any]]:
    """The records of :func:`records_path`."""
    return load_results(records_path(where))


@dataclass
class Comparison:
    """What :func:`compare_records` found: one line a difference, the count, the keys new in NEW."""

    lines: list[str] = field(default_factory=list)
    differences: int = 0
    added: set[str] = field(default_factory=set)
    n_old: int = 0
    n_new: int = 0


def _label(key: tuple) -> str:
    return "(" + ", ".join(map(repr, key)) + ")"


def compare_records(old: Sequence[dict[str, Any]], new: Sequence[dict[str, Any]], *, ignore: Sequence[str] = (),
                    strict: bool = False) -> Comparison:
    """Every difference between two record lists but in :data:`NOT_COMPARED` and ``ignore``.

    Records are matched on :func:`scenarios.sweep.result_key`. An episode on one side only is a
    difference; so is a key present in OLD only; a key present in NEW only is listed in ``added``
    and is a difference only with ``strict``.
    """
    skip = NOT_COMPARED | set(ignore)
    a = {result_key(r): r for r in old}
    b = {result_key(r): r for r in new}
    out = Comparison(n_old=len(a), n_new=len(b))
    for key in sorted(set(a) | set(b), key=str):
        if key not in a or key not in b:
            out.lines.append(f"{_label(key)}: only in {'new' if key in b else 'old'}")
            continue
        ra, rb = a[key], b[key]
        for k in sorted((set(ra) | set(rb)) - skip):
            if k not in ra:
                out.added.add(k)
                if strict:
                    out.lines.append(f"{_label(key)}: {k} only in new")
            elif k not in rb:
                out.lines.append(f"{_label(key)}: {k} only in old")
            elif ra[k] != rb[k]:
                out.lines.append(f"{_label(key)}: {k}: {ra[k]!r} != {rb[k]!r}")
    out.differences = len(out.lines)
    return out


def sample_records(records: Sequence[dict[str, Any]], per: int | None, rng: np.random.Generator,
                   methods: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Up to ``per`` records (all with None) of ``methods`` (all with None) drawn without replacement,
    in their stored order. Records of ``execute`` (no protocol) cannot run again and are left out."""
    pool = [r for r in records if r.get("protocol") is not None and (methods is None or r["method"] in methods)]
    if per is None or per >= len(pool):
        return pool
    return [pool[i] for i in sorted(rng.choice(len(pool), per, replace=False))]


def rerun_record(r: dict[str, Any]) -> tuple[bool, str]:
    """Whether the record's physical outcome is reproduced under this code, and a one-line summary."""
    source = {k: r.get(k) for k in SOURCE_FIELDS}
    e = run_episode(r["task"], int(r["position"]), int(r["demo"]), r["method"], r["protocol"], int(r["seed"]),
                    **source)
    same = e.success == r["success"] and e.predicates == r.get("predicates")
    old, new = r.get("task_error_m"), e.task_error_m
    d_err = "n/a" if old is None or new is None else f"{abs(new - old):.1e}"
    where = ", ".join(f"{k}={v}" for k, v in source.items() if v is not None)
    line = (f"{r['task']} {r['method']} {r['protocol']} seed {r['seed']} p{r['position']} d{r['demo']}"
            f"{' ' + where if where else ''}: success {r['success']} -> {e.success}, steps "
            f"{r.get('physics_steps')} -> {e.physics_steps}, same outcome {same}, |d task error| {d_err} m, "
            f"tracking RMSE {r.get('tracking_rmse_m')} -> {e.tracking_rmse_m}")
    return same, line


__all__ = ["NOT_COMPARED", "Comparison", "compare_records", "load_records", "records_path", "rerun_record",
           "sample_records"]
