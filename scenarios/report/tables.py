"""Tables in markdown files, generated from the stored records of studies (no physics, no fit).

A table is a block of a markdown file (``README.md``, ``docs/*.md``, a study's ``README.md``)::

    <!-- table: STUDY_ID KIND [key=value ...] -->
    | generated | ... |
    <!-- /table -->

:func:`refresh_tables` renders every block from ``studies/STUDY_ID``'s records
and writes it in place, or, checking, reports each block whose text differs.
Blocks inside code fences are examples, not tables. Options are
``key=value`` words (quote a value with spaces: ``corner="seeds 23, 24"``).

KIND (what a cell holds):

- ``success``: success rate [95 % Wilson interval] (successes/episodes);
  ``counts=no`` drops the counts, ``with=METRIC`` adds the metric's median;
- ``errors``: a statistic of a metric, ``metric=`` ``task_error_m`` (default),
  ``rmse_m``, ``tracking_rmse_m``, ``completion_time_s``, ... and ``stat=``
  ``median`` (default), ``mean``, ``p90``, ``min``, ``max``; metres are shown
  in mm, ``digits=`` (default 2);
- ``failures``: the failures by reason, with counts;
- ``paired``: the exact McNemar test of ``a=M`` against each of ``b=M2,M3``
  on the same episodes, a row per task and protocol;
- ``paired_errors``: the same pairs' ``metric=`` (default the task-point
  error), both medians, in how many pairs ``a`` is lower, the Wilcoxon p;
- ``thesis``: the thesis' mean errors beside ours (``tp=``, ``promp=``: the
  methods that stand for TP-inference and ProMP, default ``tp`` and ``promp``).

For ``success``, ``errors`` and ``failures``, ``rows=`` and ``cols=`` lay the
cells out over dimensions, comma-separated: ``task``, ``method``,
``protocol``, ``seed``, ``position``, ``vary`` (the ``--vary`` value),
``observe`` (the observed fraction, 1.0 when not given), ``flagged``
(``unseen_frame_relations``: flagged / not flagged / not reported). Default:
rows ``task``, columns ``method``, and ``protocol``, ``vary``, ``observe``
where the records hold more than one value (nothing is pooled over those
silently; records are pooled over seeds, positions and demonstrations).
Filters, comma-separated, in the order they are listed: ``tasks=``,
``methods=``, ``protocols=``, ``seeds=`` (``23,24`` or ``0-2``),
``positions=``, ``vary=``, ``observe=``, ``flagged=``. ``records=FILE``
reads another records file of the study's folder; ``corner=`` names the
table's top-left cell.
"""

from __future__ import annotations

import math
import re
import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.report.markdown import COMPARISON_HEAD, comparison_row, thesis_lines
from scenarios.report.stats import compare_pair, episode_key, paired_errors, wilson_interval
from scenarios.report.studies import Study, StudyError, get_study
from scenarios.report.summary import METHOD_ORDER, PROTO_LABEL, failure_reason, summarize
from scenarios.sweep import RESULTS_FILE
from tpinfer import TPInferError

OPEN = re.compile(r"^\s*<!--\s*table:\s*(?P<spec>.*?)\s*-->\s*$")
CLOSE = re.compile(r"^\s*<!--\s*/table\s*-->\s*$")
FENCE = re.compile(r"^\s*(```|~~~)")

#: The dimensions a table lays its cells out over.
DIMENSIONS: tuple[str, ...] = ("task", "method", "protocol", "seed", "position", "vary", "observe", "flagged")
#: The filter option of each dimension.
FILTERS: dict[str, str] = {"tasks": "task", "methods": "method", "protocols": "protocol", "seeds": "seed",
                           "positions": "position", "vary": "vary", "observe": "observe", "flagged": "flagged"}
#: The thesis' order of the tasks (others follow, sorted).
TASK_ORDER: tuple[str, ...] = ("cuppile", "tower", "drink", "signature", "handover")
FLAG_VALUES: tuple[str, ...] = ("flagged", "not flagged", "not reported")
STATS: dict[str, Callable[[np.ndarray], float]] = {
    "median": np.median, "mean": np.mean, "min": np.min, "max": np.max,
    "p90": lambda v: np.percentile(v, 90)}

_COMMON = ("rows", "cols", "records", "corner", *FILTERS)
_OPTIONS: dict[str, tuple[str, ...]] = {
    "success": ("counts", "with", "digits"), "errors": ("metric", "stat", "digits"), "failures": (),
    "paired": ("a", "b"), "paired_errors": ("a", "b", "metric", "digits"), "thesis": ("tp", "promp")}
#: The kinds of table (module docstring).
KINDS: tuple[str, ...] = tuple(_OPTIONS)


class TableError(TPInferError, ValueError):
    """A table block is malformed, names an unknown study, kind or option, or selects no record."""


@dataclass(frozen=True)
class TableSpec:
    """What a block's opening marker asks for: ``<!-- table: STUDY KIND key=value ... -->``."""

    study: str
    kind: str
    options: dict[str, str] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str) -> TableSpec:
        """The spec of a marker's text (after ``table:``)."""
        try:
            words = shlex.split(text)
        except ValueError as exc:
            raise TableError(f"table marker {text!r}: {exc}") from None
        if len(words) < 2:
            raise TableError(f"table marker {text!r}: give a study id and a kind ({', '.join(KINDS)})")
        study, kind, *rest = words
        if kind not in _OPTIONS:
            raise TableError(f"unknown table kind {kind!r}; choose one of {', '.join(KINDS)}")
        options = {}
        for word in rest:
            key, eq, value = word.partition("=")
            if not eq or not value:
                raise TableError(f"table option {word!r}: write key=value")
            if key not in _COMMON and key not in _OPTIONS[kind]:
                raise TableError(f"table kind {kind} has no option {key!r}; its options: "
                                 f"{', '.join(_COMMON + _OPTIONS[kind])}")
            options[key] = value
        return cls(study, kind, options)


@dataclass
class Block:
    """One table block of a file: the marker's line (from 1), its spec and the lines between the markers."""

    path: Path
    line: int
    spec_text: str
    start: int
    end: int
    content: list[str]
    rendered: list[str] | None = None

    @property
    def current(self) -> bool:
        """Whether the block's text is its rendering (blank lines around the table not counted)."""
        return _trim(self.content) == _trim(self.rendered or [])


def _trim(lines: Sequence[str]) -> list[str]:
    out = [x.rstrip() for x in lines]
    while out and not out[0]:
        out.pop(0)
    while out and not out[-1]:
        out.pop()
    return out


def find_blocks(path: Path, text: str) -> list[Block]:
    """The table blocks of a markdown text (none inside code fences)."""
    lines = text.splitlines()
    blocks, fenced, open_at = [], False, None
    for i, line in enumerate(lines):
        if FENCE.match(line):
            fenced = not fenced
        if fenced:
            continue
        if (m := OPEN.match(line)) is not None:
            if open_at is not None:
                raise TableError(f"{path}:{i + 1}: a table block opens inside the block of line {open_at + 1}")
            open_at, spec = i, m.group("spec")
        elif CLOSE.match(line):
            if open_at is None:
                raise TableError(f"{path}:{i + 1}: <!-- /table --> without an opening <!-- table: ... -->")
            blocks.append(Block(path, open_at + 1, spec, open_at, i, lines[open_at + 1:i]))
            open_at = None
    if open_at is not None:
        raise TableError(f"{path}:{open_at + 1}: table block not closed (<!-- /table -->)")
    return blocks


# ---------------------------------------------------------------- dimensions of a record
def dim_value(record: dict[str, Any], dim: str) -> Any:
    """A record's value of a dimension (:data:`DIMENSIONS`)."""
    if dim in ("seed", "position"):
        return int(record.get(dim) or 0)
    if dim == "vary":
        vary = record.get("vary")
        return None if vary is None else (str(vary).partition("=")[0], float(str(vary).partition("=")[2]))
    if dim == "observe":
        return 1.0 if record.get("observe") is None else float(record["observe"])
    if dim == "flagged":
        flags = record.get("unseen_frame_relations")
        return FLAG_VALUES[2] if flags is None else FLAG_VALUES[0] if flags else FLAG_VALUES[1]
    return record.get(dim)


def dim_label(dim: str, value: Any) -> str:
    """How a table shows a dimension's value."""
    if value is None:
        return "none"
    if dim == "task":
        return str(value).capitalize()
    if dim == "method":
        return f"`{value}`"
    if dim == "protocol":
        return PROTO_LABEL.get(value, value)
    if dim == "vary":
        return f"{value[0]} = {value[1]:g}"
    if dim == "observe":
        return f"observe {value:g}"
    if dim in ("seed", "position"):
        return f"{dim} {value}"
    return str(value)


def _int_values(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, dash, hi = part.partition("-")
        out += list(range(int(lo), int(hi) + 1)) if dash else [int(part)]
    return out


def _filter_values(dim: str, text: str) -> list[Any]:
    try:
        if dim in ("seed", "position"):
            return _int_values(text)
        if dim in ("vary", "observe"):
            return [float(x) for x in text.split(",")]
    except ValueError:
        raise TableError(f"filter {text!r} of {dim}: give numbers, comma-separated") from None
    return text.split(",")


def _matches(record: dict[str, Any], dim: str, wanted: list[Any]) -> bool:
    value = dim_value(record, dim)
    if dim == "vary":
        return value is not None and any(math.isclose(value[1], w) for w in wanted)
    if dim == "observe":
        return any(math.isclose(value, w) for w in wanted)
    return value in wanted


def select(records: Sequence[dict[str, Any]], options: dict[str, str]) -> tuple[list[dict[str, Any]], dict]:
    """The records a table's filters keep, and each filtered dimension's values in the listed order.

    Raises:
        TableError: a listed value that no record holds (a misspelt method, a seed not run).
    """
    out, order = list(records), {}
    for key, dim in FILTERS.items():
        if key not in options:
            continue
        wanted = _filter_values(dim, options[key])
        for w in wanted:
            if not any(_matches(r, dim, [w]) for r in out):
                raise TableError(f"no record has {dim} {w!r} (filter {key}={options[key]})")
        out = [r for r in out if _matches(r, dim, wanted)]
        order[dim] = wanted
    return out, order


def ordered_values(records: Sequence[dict[str, Any]], dim: str, listed: dict[str, list]) -> list[Any]:
    """The values of a dimension in the records, in the table's order (the filter's, else a fixed one)."""
    found = list(dict.fromkeys(dim_value(r, dim) for r in records))
    if dim in listed:
        if dim in ("vary", "observe"):
            return sorted(found, key=lambda v: -1.0 if v is None else v[1] if dim == "vary" else v)
        return [v for v in listed[dim] if v in found]
    if dim == "task":
        return sorted(found, key=lambda t: (TASK_ORDER.index(t) if t in TASK_ORDER else len(TASK_ORDER), str(t)))
    if dim == "method":
        rank = {m: i for i, m in enumerate(METHOD_ORDER)}
        return sorted(found, key=lambda m: (rank.get(m, len(rank)), found.index(m)))
    if dim == "flagged":
        return [v for v in FLAG_VALUES if v in found]
    if dim == "vary":
        return sorted(found, key=lambda v: (-math.inf, "") if v is None else (v[1], v[0]))
    return sorted(found, key=lambda v: (v is None, v))


# ---------------------------------------------------------------- cells
def _scaled(metric: str, value: float, digits: int) -> str:
    if metric.endswith("_m"):
        return f"{1e3 * value:.{digits}f} mm"
    if metric.endswith("_s"):
        return f"{value:.{digits}f} s"
    return f"{value:.{digits}g}"


def _metric_values(rs: Sequence[dict[str, Any]], metric: str) -> np.ndarray:
    vals = [r.get(metric) for r in rs]
    return np.array([float(v) for v in vals if isinstance(v, int | float) and math.isfinite(v)], dtype=np.float64)


def _digits(options: dict[str, str]) -> int:
    try:
        return int(options.get("digits", "2"))
    except ValueError:
        raise TableError(f"digits={options['digits']!r}: give an integer") from None


def success_cell(rs: Sequence[dict[str, Any]], options: dict[str, str]) -> str:
    """``0.98 [0.88, 1.00] (44/45)``; ``counts=no`` without the counts; ``with=METRIC`` adds its median."""
    n, k = len(rs), sum(bool(r.get("success")) for r in rs)
    low, high = wilson_interval(k, n)
    text = f"{k / n:.2f} [{low:.2f}, {high:.2f}]"
    if options.get("counts", "yes") != "no":
        text += f" ({k}/{n})"
    if "with" in options:
        vals = _metric_values(rs, options["with"])
        text += ", " + (_scaled(options["with"], float(np.median(vals)), _digits(options)) if vals.size else "n/a")
    return text


def errors_cell(rs: Sequence[dict[str, Any]], options: dict[str, str]) -> str:
    """A statistic (``stat=``, default the median) of ``metric=`` (default ``task_error_m``) over the cell."""
    metric, stat = options.get("metric", "task_error_m"), options.get("stat", "median")
    if stat not in STATS:
        raise TableError(f"stat={stat!r}; choose one of {', '.join(STATS)}")
    vals = _metric_values(rs, metric)
    return _scaled(metric, float(STATS[stat](vals)), _digits(options)) if vals.size else "n/a"


def failures_cell(rs: Sequence[dict[str, Any]], options: dict[str, str]) -> str:
    """The failures of the cell by reason, most frequent first: ``ik failure (2); predicate false: stacked (1)``."""
    reasons: dict[str, int] = {}
    for r in rs:
        reason = failure_reason(r)
        if reason:
            reasons[reason] = reasons.get(reason, 0) + 1
    return "; ".join(f"{k} ({v})" for k, v in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))) or "none"


CELLS: dict[str, Callable[[Sequence[dict[str, Any]], dict[str, str]], str]] = {
    "success": success_cell, "errors": errors_cell, "failures": failures_cell}


# ---------------------------------------------------------------- tables
def _dims(options: dict[str, str], key: str, default: list[str]) -> list[str]:
    dims = options[key].split(",") if key in options else default
    bad = [d for d in dims if d not in DIMENSIONS]
    if bad:
        raise TableError(f"{key}={options[key]!r}: unknown dimension {bad[0]!r}; choose from {', '.join(DIMENSIONS)}")
    return dims


def grid_table(records: Sequence[dict[str, Any]], kind: str, options: dict[str, str]) -> list[str]:
    """A ``success`` / ``errors`` / ``failures`` table: a row per value of the row dimensions, a column per
    value of the column dimensions (module docstring)."""
    rs, listed = select(records, options)
    if not rs:
        raise TableError("the table selects no record")
    rows = _dims(options, "rows", ["task"])
    auto = ["method"] + [d for d in ("protocol", "vary", "observe")
                         if d not in rows and len({dim_value(r, d) for r in rs}) > 1]
    cols = _dims(options, "cols", [d for d in auto if d not in rows])
    if set(rows) & set(cols):
        raise TableError(f"rows={','.join(rows)} and cols={','.join(cols)} share a dimension")
    cells: dict[tuple, list[dict[str, Any]]] = {}
    for r in rs:
        cells.setdefault(tuple(dim_value(r, d) for d in rows + cols), []).append(r)
    row_keys = _product([ordered_values(rs, d, listed) for d in rows])
    col_keys = _product([ordered_values(rs, d, listed) for d in cols])
    row_keys = [rk for rk in row_keys if any(rk + ck in cells for ck in col_keys)]
    col_keys = [ck for ck in col_keys if any(rk + ck in cells for rk in row_keys)]
    head = list(rows)
    if "corner" in options:
        head[0] = options["corner"]
    head += [" ".join(dim_label(d, v) for d, v in zip(cols, ck, strict=True)) or kind for ck in col_keys]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    cell = CELLS[kind]
    for rk in row_keys:
        texts = [dim_label(d, v) for d, v in zip(rows, rk, strict=True)]
        texts += [cell(cells[rk + ck], options) if rk + ck in cells else "n/a" for ck in col_keys]
        lines.append("| " + " | ".join(texts) + " |")
    return lines


def _product(values: list[list[Any]]) -> list[tuple]:
    out: list[tuple] = [()]
    for vs in values:
        out = [p + (v,) for p in out for v in vs]
    return out


def _pair_methods(options: dict[str, str], kind: str) -> tuple[str, list[str]]:
    if "a" not in options or "b" not in options:
        raise TableError(f"a {kind} table compares a=METHOD with b=METHOD[,METHOD..]")
    return options["a"], options["b"].split(",")


def paired_table(records: Sequence[dict[str, Any]], options: dict[str, str]) -> list[str]:
    """The exact McNemar test of ``a`` against each ``b`` on the same episodes, per task and protocol."""
    a, bs = _pair_methods(options, "paired")
    rs, _ = select(records, {**options, "methods": ",".join([a, *bs])})
    lines = list(COMPARISON_HEAD)
    for b in bs:
        groups: dict[tuple, dict[str, dict[tuple, bool]]] = {}
        for r in rs:
            if r["method"] in (a, b):
                g = groups.setdefault((dim_value(r, "task"), r.get("protocol")), {a: {}, b: {}})
                g[r["method"]][episode_key(r)] = bool(r.get("success"))
        for task, proto in sorted(groups, key=lambda k: (ordered_values(rs, "task", {}).index(k[0]), str(k[1]))):
            row = compare_pair(groups[(task, proto)][a], groups[(task, proto)][b])
            if row["n"]:
                row.update(task=task, protocol=proto, a=a, b=b)
                lines.append(comparison_row(row, dim_label("task", task), dim_label("method", a),
                                            dim_label("method", b)))
    return lines


def paired_errors_table(records: Sequence[dict[str, Any]], options: dict[str, str]) -> list[str]:
    """``metric`` of ``a`` against each ``b`` on the same episodes: medians, who is lower, Wilcoxon."""
    a, bs = _pair_methods(options, "paired_errors")
    metric, digits = options.get("metric", "task_error_m"), _digits(options)
    rs, _ = select(records, {**options, "methods": ",".join([a, *bs])})
    tasks = ordered_values(rs, "task", {})
    lines = ["| task | protocol | A | B | n | A median | B median | A lower | Wilcoxon p |", "|" + "---|" * 9]
    for b in bs:
        for row in sorted(paired_errors(rs, a, b, metric), key=lambda x: (tasks.index(x["task"]), str(x["protocol"]))):
            lines.append(f"| {dim_label('task', row['task'])} | {dim_label('protocol', row['protocol'])} "
                         f"| {dim_label('method', a)} | {dim_label('method', b)} | {row['n']} "
                         f"| {_scaled(metric, row['a_median'], digits)} | {_scaled(metric, row['b_median'], digits)} "
                         f"| {row['a_lower']}/{row['n']} | {row['p_value']:.2g} |")
    return lines


def thesis_table(records: Sequence[dict[str, Any]], options: dict[str, str]) -> list[str]:
    """The thesis' mean errors beside ours (:func:`scenarios.report.markdown.thesis_lines`)."""
    rs, _ = select(records, options)
    return thesis_lines(summarize(rs), options.get("tp", "tp"), options.get("promp", "promp"),
                        task_label=lambda t: dim_label("task", t))


def render_table(spec: TableSpec, records: Sequence[dict[str, Any]]) -> list[str]:
    """The lines of a table from the records it reads."""
    if spec.kind in CELLS:
        return grid_table(records, spec.kind, spec.options)
    return {"paired": paired_table, "paired_errors": paired_errors_table,
            "thesis": thesis_table}[spec.kind](records, spec.options)


# ---------------------------------------------------------------- files
def table_files(root: Path) -> list[Path]:
    """The markdown files whose tables are generated: ``README.md``, ``docs/**/*.md``, ``studies/**/*.md``."""
    files = [root / "README.md"] if (root / "README.md").is_file() else []
    for folder in ("docs", "studies"):
        files += sorted((root / folder).rglob("*.md"))
    return files


class RecordCache:
    """Stored records read once per run, by study and records file."""

    def __init__(self, studies: dict[str, Study]):
        self.studies = studies
        self.loaded: dict[tuple[str, str], list[dict[str, Any]]] = {}

    def records(self, spec: TableSpec) -> list[dict[str, Any]]:
        """The records a table spec reads."""
        name = spec.options.get("records", RESULTS_FILE)
        key = (spec.study, name)
        if key not in self.loaded:
            self.loaded[key] = get_study(self.studies, spec.study).records(name)
        return self.loaded[key]


def render_blocks(path: Path, text: str, cache: RecordCache) -> list[Block]:
    """The table blocks of a file's text, each with its rendering."""
    blocks = find_blocks(path, text)
    for block in blocks:
        try:
            spec = TableSpec.parse(block.spec_text)
            block.rendered = render_table(spec, cache.records(spec))
        except (TableError, StudyError) as exc:
            raise TableError(f"{path}:{block.line}: {exc}") from None
    return blocks


def rewrite(text: str, blocks: Sequence[Block]) -> str:
    """The text with every block's content replaced by its rendering."""
    lines = text.splitlines()
    for block in sorted(blocks, key=lambda b: b.start, reverse=True):
        lines[block.start + 1:block.end] = block.rendered or []
    return "\n".join(lines) + ("\n" if text.endswith("\n") or not text else "")


def refresh_tables(files: Sequence[Path], studies: dict[str, Study], *, write: bool) -> list[Block]:
    """Render every table block of ``files`` from the stored records; with ``write`` put each rendering in
    its file (a file is written only when a block changed). Returns every block (``current``: it was)."""
    cache = RecordCache(studies)
    out: list[Block] = []
    for path in files:
        text = path.read_text(encoding="utf-8")
        blocks = render_blocks(path, text, cache)
        if write and any(not b.current for b in blocks):
            path.write_text(rewrite(text, blocks), encoding="utf-8")
        out += blocks
    return out


__all__ = ["CELLS", "DIMENSIONS", "FILTERS", "KINDS", "STATS", "TASK_ORDER", "Block", "RecordCache", "TableError",
           "TableSpec", "dim_label", "dim_value", "errors_cell", "failures_cell", "find_blocks", "grid_table",
           "ordered_values", "paired_errors_table", "paired_table", "refresh_tables", "render_blocks",
           "render_table", "rewrite", "select", "success_cell", "table_files", "thesis_table"]
