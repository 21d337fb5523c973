"""Summaries of episode records: success rates with Wilson intervals, error statistics, orderings, comparisons.

- :func:`summarize`: per task, method and protocol (pooled over the seeds of
  the results) the success rate with its 95 % Wilson interval, mean and
  standard deviation (sample, ddof = 1) of the task-point error [m], the
  trajectory RMSE [m] and the jerk [m/s^3], per position and overall, with
  counts and failures by reason; and exact McNemar tests between every pair
  of methods on the same episodes (:mod:`scenarios.report.stats`).
- :func:`orderings`: per task and metric, whether TP-inference and ProMP
  order as in the thesis (DESIGN.md, "The thesis in numbers").
- :func:`robustness`: success against a swept quantity (``eval --vary`` /
  ``--observe``); :func:`extrapolation`: success split by the
  ``unseen_frame_relations`` flag.
"""

from __future__ import annotations

import math
import re
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from scenarios.methods import REGISTRY, method_entry
from scenarios.report.stats import paired_comparisons, wilson_interval

#: The thesis' numbers (DESIGN.md "The thesis in numbers"): mean over positions, in [m].
#: {task: {metric: {(method, protocol): value}}}, metric "task_error_m" or "rmse_m".
THESIS: dict[str, dict[str, dict[tuple[str, str], float]]] = {
    "cuppile": {
        "task_error_m": {("tp", "test1"): 0.0156, ("promp", "test1"): 0.0096,
                         ("tp", "test2"): 0.0186, ("promp", "test2"): 0.0089},
        "rmse_m": {("tp", "test1"): 0.0550, ("promp", "test1"): 0.0386,
                   ("tp", "test2"): 0.0761, ("promp", "test2"): 0.0521},
    },
    "tower": {
        "task_error_m": {("tp", "test1"): 0.0244, ("promp", "test1"): 0.0098,
                         ("tp", "test2"): 0.0295, ("promp", "test2"): 0.0128},
        "rmse_m": {("tp", "test1"): 0.0485, ("promp", "test1"): 0.0399,
                   ("tp", "test2"): 0.0715, ("promp", "test2"): 0.0536},
    },
    "drink": {
        "task_error_m": {("tp", "test1"): 0.0135, ("promp", "test1"): 0.1560,
                         ("tp", "test2"): 0.0174, ("promp", "test2"): 0.1738},
        "rmse_m": {("tp", "test1"): 0.0463, ("promp", "test1"): 0.1017,
                   ("tp", "test2"): 0.0385, ("promp", "test2"): 0.1145},
    },
    "signature": {
        "rmse_m": {("tp", "test1"): 0.0459, ("promp", "test1"): 0.1086,
                   ("tp", "test2"): 0.0574, ("promp", "test2"): 0.1680},
    },
}


#: How the thesis names each task's task-point error.
TASK_POINT_NAME: dict[str, str] = {
    "cuppile": "end-position error", "tower": "mid-position error", "drink": "cup-position error",
}


METRICS: tuple[str, ...] = ("task_error_m", "rmse_m", "jerk")


METRIC_LABEL: dict[str, str] = {"task_error_m": "task-point error [m]", "rmse_m": "trajectory RMSE [m]",
                                "jerk": "RMS jerk [m/s^3]"}


PROTO_LABEL = {"test1": "Test 1", "test2": "Test 2", "test3": "Test 3"}


#: Display order of the built-in methods (registration order); user methods follow, sorted.
METHOD_ORDER = tuple(REGISTRY)


def _stats(values: Iterable[float | None]) -> dict[str, float | int | None]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return {"n": 0, "mean": None, "std": None, "median": None, "min": None, "max": None}
    return {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}


def failure_reason(result: dict[str, Any]) -> str | None:
    """A short category of why an episode failed (None when it succeeded).

    The failure text up to its first ``:`` with times and numbers dropped
    ("method fit failed", "ik failure", "unreachable target", ...), else
    ``"predicate false: <names>"``.
    """
    if result.get("failure"):
        head = str(result["failure"]).split(":", 1)[0]
        head = re.sub(r"\s+(at|after)\s+t\s*=\s*[-+\d.eE]+\s*s?\b", "", head)
        head = re.sub(r"[-+]?\d+(\.\d+)?([eE][-+]?\d+)?", "#", head)
        return " ".join(head.split()) or "failure"
    if result.get("success"):
        return None
    false = sorted(k for k, v in (result.get("predicates") or {}).items() if not v)
    return "predicate false: " + ",".join(false) if false else "not successful"


def _group_stats(rs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(rs)
    k = sum(bool(r.get("success")) for r in rs)
    out: dict[str, Any] = {
        "n": n,
        "n_success": k,
        "n_failed": sum(bool(r.get("failure")) for r in rs),
        "success_rate": (k / n) if n else None,
        "success_ci95": list(wilson_interval(k, n)) if n else None,
        "seeds": sorted({int(r.get("seed") or 0) for r in rs}),
    }
    for m in METRICS:
        out[m] = _stats(r.get(m) for r in rs)
    out["failures"] = dict(sorted(Counter(x for x in map(failure_reason, rs) if x).items()))
    return out


def summarize(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Summary of sweep results: ``{"episodes": N, "seeds": [...], "tasks": {task: {method: {protocol: stats}}},
    "comparisons": [...]}``.

    Results of several seeds are pooled per (task, method, protocol).
    ``stats`` holds ``n``, ``n_success``, ``n_failed``, ``success_rate``,
    ``success_ci95`` ([low, high], 95 % Wilson score interval), ``seeds``,
    ``task_error_m`` / ``rmse_m`` / ``jerk`` as ``{n, mean, std, median, min,
    max}``, ``failures`` ``{reason: count}`` and ``positions`` ``{"1": the same
    without positions}``. ``std`` is the sample standard deviation.
    ``comparisons``: :func:`scenarios.stats.paired_comparisons` (exact McNemar
    per task, protocol and pair of methods, on the same episodes).
    """
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in results:
        groups[(r["task"], r["method"], r["protocol"])].append(r)
    tasks: dict[str, Any] = {}
    for (task, method, proto), rs in sorted(groups.items()):
        st = _group_stats(rs)
        by_pos: dict[int, list[dict[str, Any]]] = defaultdict(list)
        for r in rs:
            by_pos[int(r["position"])].append(r)
        st["positions"] = {str(p): _group_stats(by_pos[p]) for p in sorted(by_pos)}
        tasks.setdefault(task, {}).setdefault(method, {})[proto] = st
    return {"episodes": len(results), "seeds": sorted({int(r.get("seed") or 0) for r in results}), "tasks": tasks,
            "comparisons": paired_comparisons(results, order=METHOD_ORDER)}


def orderings(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """Per task, metric and protocol: does ``tp`` vs ``promp`` order as in the thesis?

    Each row: task, metric, protocol, thesis_tp, thesis_promp, ours_tp,
    ours_promp (means, [m]) and ``agrees`` (True/False, None when not measured).
    """
    rows = []
    for task, metrics in THESIS.items():
        for metric, vals in metrics.items():
            for proto in ("test1", "test2"):
                t_tp, t_pm = vals[("tp", proto)], vals[("promp", proto)]
                ours = summary.get("tasks", {}).get(task, {})
                o_tp = ours.get("tp", {}).get(proto, {}).get(metric, {}).get("mean")
                o_pm = ours.get("promp", {}).get(proto, {}).get(metric, {}).get("mean")
                agrees = None if o_tp is None or o_pm is None else (o_tp < o_pm) == (t_tp < t_pm)
                rows.append({"task": task, "metric": metric, "protocol": proto, "thesis_tp": t_tp,
                             "thesis_promp": t_pm, "ours_tp": o_tp, "ours_promp": o_pm, "agrees": agrees})
    return rows


def rate_text(st: dict[str, Any] | None, counts: bool = False) -> str:
    """A success rate with its 95 % Wilson interval, ``"0.98 [0.88, 1.00]"`` (and ``" (44/45)"``)."""
    if not st or st.get("success_rate") is None:
        return "n/a"
    low, high = st.get("success_ci95") or wilson_interval(int(st["n_success"]), int(st["n"]))
    text = f"{st['success_rate']:.2f} [{low:.2f}, {high:.2f}]"
    return text + (f" ({st['n_success']}/{st['n']})" if counts else "")


def find_comparison(summary: dict[str, Any], task: str, proto: str, a: str, b: str) -> dict[str, Any] | None:
    """The paired comparison of methods ``a`` and ``b`` on (task, protocol), either way round, or None."""
    for row in summary.get("comparisons", []):
        if row["task"] == task and row["protocol"] == proto and {row["a"], row["b"]} == {a, b}:
            return row
    return None


def methods_of(results: Sequence[dict[str, Any]]) -> list[str]:
    order = list(METHOD_ORDER)
    found = {r["method"] for r in results}
    return [m for m in order if m in found] + sorted(found - set(order))


def method_color(method: str) -> str:
    """A method's plot colour: its registry entry's, red for a user method."""
    entry = method_entry(method)
    return entry.color if entry else "tab:red"


def swept_value(result: dict[str, Any]) -> tuple[str, float] | None:
    """The record's value of a sweep dimension beyond the thesis': ``--vary NAME=V`` or ``--observe F``."""
    if result.get("vary"):
        name, _, value = str(result["vary"]).partition("=")
        return name, float(value)
    if result.get("observe") is not None:
        return "observe", float(result["observe"])
    return None


def varied_label(result: dict[str, Any]) -> str:
    """The method of a record, with its swept value when it has one (``"tp-planar @ noise=0.002"``)."""
    swept = swept_value(result)
    return result["method"] if swept is None else f"{result['method']} @ {swept[0]}={swept[1]:g}"


def robustness(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Success (and the median completion time) against the swept quantity (``--vary`` or ``--observe``):
    rows ``{task, protocol, method, name, value, n, n_success, success_rate, success_ci95,
    completion_time_s}`` of every value, sorted."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in results:
        swept = swept_value(r)
        if swept is not None:
            groups[(r["task"], r["protocol"], r["method"], *swept)].append(r)
    rows = []
    for (task, proto, method, name, value), rs in sorted(groups.items()):
        k = sum(bool(r["success"]) for r in rs)
        done = [float(r["completion_time_s"]) for r in rs if r.get("completion_time_s") is not None]
        rows.append({"task": task, "protocol": proto, "method": method, "name": name, "value": value,
                     "n": len(rs), "n_success": k, "success_rate": k / len(rs),
                     "success_ci95": list(wilson_interval(k, len(rs))),
                     "completion_time_s": float(np.median(done)) if done else None})
    return rows


def extrapolation(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Success split by whether the method's robot-model frames sat as no training demonstration
    showed (``unseen_frame_relations``), per task, protocol and method; [] when no record is flagged."""
    if not any(r.get("unseen_frame_relations") for r in results):
        return []
    cells: dict[tuple, list[int]] = {}
    for r in results:
        rel = r.get("unseen_frame_relations")
        if rel is None:
            continue
        row = cells.setdefault((r["task"], r.get("protocol"), r["method"]), [0, 0, 0, 0])
        i = 0 if rel else 2
        row[i] += 1
        row[i + 1] += bool(r.get("success"))
    out = []
    for (task, proto, method), (nf, okf, no, oko) in sorted(cells.items(), key=lambda kv: tuple(map(str, kv[0]))):
        out.append({"task": task, "protocol": proto, "method": method,
                    "unseen": {"n": nf, "n_success": okf, "ci95": list(wilson_interval(okf, nf)) if nf else None},
                    "others": {"n": no, "n_success": oko, "ci95": list(wilson_interval(oko, no)) if no else None}})
    return out


__all__ = ["METHOD_ORDER", "METRICS", "METRIC_LABEL", "PROTO_LABEL", "TASK_POINT_NAME", "THESIS", "extrapolation",
           "failure_reason", "find_comparison", "method_color", "methods_of", "orderings", "rate_text", "robustness",
           "summarize", "swept_value", "varied_label"]
