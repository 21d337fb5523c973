"""Studies: one folder a study under ``studies/``, one index ``studies/index.toml``.

A study is the measurement behind a claim: its stored episode records
(``studies/ID/results.jsonl``, written by ``tpinfer-sim eval ... --out
studies/ID``), its report, its README (the claim, the command, the tables
generated from the records) and, for an investigation without a sweep, the
script that measures it. The index gives each study

- ``id`` (the folder's name), ``title`` (one line), ``claim`` (what it backs);
- ``eval``: the exact ``eval`` arguments, a list of strings, without
  ``--out`` (always ``studies/ID``), ``--workers`` and ``--fresh`` (which
  ``tpinfer-sim study run`` takes); or, for a script study, ``command`` (the
  script's command line, run from the repository's root);
- ``seeds``; ``status``: ``development`` (seeds that were looked at while the
  methods were developed, or run again after being seen: the figures are not
  verdicts), ``held-out`` (seeds used for the first time, no pre-registration)
  or ``pre-registered`` (``preregistration``: the file committed before the
  run, ``preregistration_commit``: the commit that added it);
- ``cited``: the files that cite the study (``README.md``, ``docs/...``);
- ``scripts``: the study's own scripts (in its folder).

Records are read as stored, whatever code wrote them: a record without
``code_version`` predates that key, and its tables render all the same.
"""

from __future__ import annotations

import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenarios.sweep import RESULTS_FILE, load_results
from tpinfer import TPInferError

#: The index, relative to the repository's root.
INDEX = Path("studies") / "index.toml"

#: The statuses a study may have (module docstring).
STATUSES: tuple[str, ...] = ("development", "held-out", "pre-registered")

#: ``eval`` options that ``study run`` owns, never written in the index.
RUN_OPTIONS: tuple[str, ...] = ("--out", "--workers", "--fresh")

_KEYS_REQUIRED = ("id", "title", "claim", "status", "cited")
_KEYS_OPTIONAL = ("eval", "command", "seeds", "preregistration", "preregistration_commit", "scripts")


class StudyError(TPInferError, ValueError):
    """The index is malformed, a study is unknown, or its folder or records are missing."""


@dataclass(frozen=True)
class Study:
    """One entry of ``studies/index.toml`` (module docstring); ``root`` is the repository's root."""

    id: str
    title: str
    claim: str
    status: str
    cited: tuple[str, ...]
    root: Path
    eval: tuple[str, ...] = ()
    command: tuple[str, ...] = ()
    seeds: tuple[int, ...] = ()
    preregistration: str | None = None
    preregistration_commit: str | None = None
    scripts: tuple[str, ...] = ()

    @property
    def folder(self) -> Path:
        """``studies/ID`` under the root."""
        return self.root / "studies" / self.id

    @property
    def is_sweep(self) -> bool:
        """Whether the study is an ``eval`` sweep (else a script)."""
        return bool(self.eval)

    def records_path(self, name: str = RESULTS_FILE) -> Path:
        """A records file of the study's folder (``results.jsonl`` by default)."""
        path = (self.folder / name).resolve()
        if self.folder.resolve() not in path.parents:
            raise StudyError(f"study {self.id}: records file {name!r} is outside its folder")
        return path

    def records(self, name: str = RESULTS_FILE) -> list[dict[str, Any]]:
        """The stored records of the study (of ``name`` in its folder), as written."""
        path = self.records_path(name)
        if not path.exists():
            raise StudyError(f"study {self.id} has no records file {path.relative_to(self.root)}")
        return load_results(path)

    def eval_argv(self) -> list[str]:
        """The ``eval`` command line of the study, ``--out studies/ID`` included (no program name)."""
        if not self.is_sweep:
            raise StudyError(f"study {self.id} is a script, not an eval sweep: {' '.join(self.command)}")
        return ["eval", *self.eval, "--out", f"studies/{self.id}"]

    def code_versions(self) -> Counter:
        """How many stored records each ``code_version`` wrote (``None``: records older than that key)."""
        path = self.records_path()
        return Counter(r.get("code_version") for r in load_results(path)) if path.exists() else Counter()


def find_root(start: str | Path | None = None) -> Path:
    """The repository's root: the first of ``start`` (default: the working folder) and its parents that holds
    ``studies/index.toml``."""
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / INDEX).is_file():
            return folder
    raise StudyError(f"no {INDEX} in {here} or a folder above it: run this from the project's clone")


def _strings(entry: dict[str, Any], key: str, where: str) -> tuple[str, ...]:
    val = entry.get(key, [])
    if not isinstance(val, list) or not all(isinstance(x, str) for x in val):
        raise StudyError(f"{where}: {key} must be a list of strings, got {val!r}")
    return tuple(val)


def _check_entry(entry: dict[str, Any], where: str) -> None:
    unknown = set(entry) - set(_KEYS_REQUIRED) - set(_KEYS_OPTIONAL)
    missing = [k for k in _KEYS_REQUIRED if k not in entry]
    if unknown or missing:
        raise StudyError(f"{where}: " + "; ".join(
            ([f"unknown keys {sorted(unknown)}"] if unknown else []) + ([f"missing {missing}"] if missing else [])))
    sid = entry["id"]
    if not isinstance(sid, str) or not sid.replace("_", "").isalnum() or sid != sid.lower():
        raise StudyError(f"{where}: id {sid!r} must be lower-case letters, digits and underscores")
    if entry["status"] not in STATUSES:
        raise StudyError(f"{where}: status {entry['status']!r}; choose one of {', '.join(STATUSES)}")
    if entry["status"] == "pre-registered" and not (entry.get("preregistration")
                                                     and entry.get("preregistration_commit")):
        raise StudyError(f"{where}: a pre-registered study names its preregistration file and commit")
    if bool(entry.get("eval")) == bool(entry.get("command")):
        raise StudyError(f"{where}: give either eval (a sweep's arguments) or command (a script's), not both")
    owned = [a for a in entry.get("eval", []) if a.split("=")[0] in RUN_OPTIONS]
    if owned:
        raise StudyError(f"{where}: eval must not hold {owned} (study run sets --out, --workers, --fresh)")


def study_from_entry(entry: dict[str, Any], root: Path, where: str = "study") -> Study:
    """A :class:`Study` of one ``[[study]]`` table of the index (checked)."""
    _check_entry(entry, where)
    seeds = entry.get("seeds", [])
    if not isinstance(seeds, list) or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        raise StudyError(f"{where}: seeds must be a list of integers, got {seeds!r}")
    return Study(id=entry["id"], title=str(entry["title"]), claim=str(entry["claim"]), status=entry["status"],
                 cited=_strings(entry, "cited", where), root=root, eval=_strings(entry, "eval", where),
                 command=_strings(entry, "command", where), seeds=tuple(seeds),
                 preregistration=entry.get("preregistration"),
                 preregistration_commit=entry.get("preregistration_commit"),
                 scripts=_strings(entry, "scripts", where))


def load_index(root: str | Path | None = None) -> dict[str, Study]:
    """The studies of ``root/studies/index.toml`` (root: :func:`find_root`), by id, in the index's order."""
    root = find_root() if root is None else Path(root)
    path = root / INDEX
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise StudyError(f"no study index {path}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: {exc}") from exc
    studies: dict[str, Study] = {}
    for i, entry in enumerate(data.get("study", []), start=1):
        if not isinstance(entry, dict):
            raise StudyError(f"{path}: study {i} is not a table")
        study = study_from_entry(entry, root, where=f"{path.name}, study {i} ({entry.get('id', '?')})")
        if study.id in studies:
            raise StudyError(f"{path}: study id {study.id!r} appears twice")
        studies[study.id] = study
    return studies


def get_study(studies: dict[str, Study], study_id: str) -> Study:
    """The study ``study_id`` of an index, or a :class:`StudyError` that lists the ids."""
    try:
        return studies[study_id]
    except KeyError:
        raise StudyError(f"unknown study {study_id!r}; the studies are: {', '.join(studies)} "
                         "(tpinfer-sim study list)") from None


def count_records(path: Path) -> int:
    """The number of records of a ``results.jsonl`` (its non-empty lines; 0 when it does not exist)."""
    if not path.exists():
        return 0
    with open(path, "rb") as fh:
        return sum(1 for line in fh if line.strip())


__all__ = ["INDEX", "RUN_OPTIONS", "STATUSES", "Study", "StudyError", "count_records", "find_root", "get_study",
           "load_index", "study_from_entry"]
