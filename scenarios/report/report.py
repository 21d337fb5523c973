"""Reports of a sweep: ``summary.json``, thesis-style plots and ``report.md``.

- :func:`summarize`: per task, method and protocol (pooled over the seeds of
  the results) the success rate with its 95 % Wilson interval, mean and
  standard deviation (sample, ddof = 1) of the task-point error [m], the
  trajectory RMSE [m] and the jerk [m/s^3], per position and overall, with
  counts and failures by reason; and exact McNemar tests between every pair
  of methods on the same episodes (:mod:`scenarios.stats`).
- Plots (matplotlib, Agg): box plots of task-point error and RMSE per
  position for Test 1 and Test 2 (thesis Fig 6.2, 6.5), a model plot with the
  demonstrations and the predicted trajectory (Fig 6.3, B.1), jerk profiles
  (Fig 6.6) and success rates per task and method.
- ``report.md``: success rates as ``0.98 [0.88, 1.00]``, the paired tests,
  the measured figures beside the thesis' table (DESIGN.md, "The thesis in
  numbers") and, per task and metric, whether the ordering of TP-inference
  and ProMP agrees with the thesis.
"""

from __future__ import annotations

import json
import math
import re
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.episode.record import jsonable
from scenarios.methods import REGISTRY, method_entry
from scenarios.report.stats import comparison_sentence, paired_comparisons, wilson_interval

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
_PROTO_LABEL = {"test1": "Test 1", "test2": "Test 2", "test3": "Test 3"}


# ---------------------------------------------------------------- summary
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
            "comparisons": paired_comparisons(results, order=_ORDER)}


# ---------------------------------------------------------------- orderings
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


def ordering_sentence(row: dict[str, Any]) -> str:
    """One plain sentence about an :func:`orderings` row."""
    name = TASK_POINT_NAME.get(row["task"], "task-point error") if row["metric"] == "task_error_m" else "RMSE"
    where = f"{row['task']}, {name}, {_PROTO_LABEL[row['protocol']]}"
    thesis = "TP-inference lower than ProMP" if row["thesis_tp"] < row["thesis_promp"] else \
        "ProMP lower than TP-inference"
    if row["agrees"] is None:
        return f"- {where}: not measured here (thesis: {thesis})."
    ours = "TP-inference lower" if row["ours_tp"] < row["ours_promp"] else "ProMP lower"
    verdict = "agrees with" if row["agrees"] else "differs from"
    return (f"- {where}: {ours} (TP-inference {row['ours_tp']:.4f} m, ProMP {row['ours_promp']:.4f} m); "
            f"this {verdict} the thesis ({thesis}: TP-inference {row['thesis_tp']:.4f} m, "
            f"ProMP {row['thesis_promp']:.4f} m).")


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


def physics_sentences(summary: dict[str, Any]) -> list[str]:
    """Per task and protocol: TP-inference's and ProMP's success rates with intervals and their paired test."""
    out = []
    for task in sorted(summary.get("tasks", {})):
        methods = summary["tasks"][task]
        for proto in ("test1", "test2"):
            tp, pm = methods.get("tp", {}).get(proto), methods.get("promp", {}).get(proto)
            if not tp or not pm or tp.get("success_rate") is None or pm.get("success_rate") is None:
                continue
            row = find_comparison(summary, task, proto, "tp", "promp")
            if row is None:
                who = "not paired on the same episodes, no test"
            else:
                who = comparison_sentence(row, names={"tp": "TP-inference", "promp": "ProMP"}) \
                    + f", n = {row['n']} paired episodes"
            out.append(f"- {task}, {_PROTO_LABEL[proto]}: success TP-inference {rate_text(tp)}, "
                       f"ProMP {rate_text(pm)}; {who}.")
    return out


def comparison_lines(summary: dict[str, Any]) -> list[str]:
    """The markdown table of the paired comparisons (exact McNemar, same episodes)."""
    rows = summary.get("comparisons", [])
    if not rows:
        return ["No two methods ran on the same episodes."]
    lines = ["Each pair of methods on the episodes both ran (same task, position, demonstration, protocol, "
             "seed): n pairs, the discordant counts (A succeeded and B failed, and the reverse) and the "
             "two-sided exact McNemar p-value (binomial test on the discordant pairs).", "",
             "| task | protocol | A | B | n | A rate | B rate | A only | B only | p | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['task']} | {_PROTO_LABEL.get(r['protocol'], r['protocol'])} | {r['a']} | {r['b']} "
                     f"| {r['n']} | {r['a_success'] / r['n']:.2f} | {r['b_success'] / r['n']:.2f} "
                     f"| {r['a_only']} | {r['b_only']} | {r['p_value']:.3g} | {comparison_sentence(r)} |")
    return lines


# ---------------------------------------------------------------- plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _methods_of(results: Sequence[dict[str, Any]]) -> list[str]:
    order = list(_ORDER)
    found = {r["method"] for r in results}
    return [m for m in order if m in found] + sorted(found - set(order))


def method_color(method: str) -> str:
    """A method's plot colour: its registry entry's, red for a user method."""
    entry = method_entry(method)
    return entry.color if entry else "tab:red"


#: Display order of the built-in methods (registration order); user methods follow, sorted.
_ORDER = tuple(REGISTRY)
#: Methods drawn in the model and jerk plots (those that learn a model; not the oracle).
_MODEL_METHODS = tuple(name for name, e in REGISTRY.items() if e.learns)


def plot_boxes(results: Sequence[dict[str, Any]], task: str, metric: str, path: Path) -> Path | None:
    """Box plot of ``metric`` per position, one panel per protocol present (Test 1 and Test 2: Fig 6.2, 6.5)."""
    rs = [r for r in results if r["task"] == task and r.get(metric) is not None]
    if not rs:
        return None
    plt = _plt()
    methods = _methods_of(rs)
    positions = sorted({int(r["position"]) for r in rs})
    protos = sorted({r["protocol"] for r in rs})
    fig, axes = plt.subplots(1, len(protos), figsize=(5.5 * len(protos), 4), sharey=True, squeeze=False)
    axes = axes[0]
    width = 0.8 / max(len(methods), 1)
    for ax, proto in zip(axes, protos, strict=True):
        for j, m in enumerate(methods):
            data = [[r[metric] for r in rs if r["method"] == m and r["protocol"] == proto
                     and int(r["position"]) == p] for p in positions]
            xs = [i + (j - (len(methods) - 1) / 2) * width for i in range(len(positions))]
            keep = [(x, d) for x, d in zip(xs, data, strict=True) if d]
            if not keep:
                continue
            bp = ax.boxplot([d for _, d in keep], positions=[x for x, _ in keep], widths=width * 0.9,
                            patch_artist=True, manage_ticks=False)
            for box in bp["boxes"]:
                box.set_facecolor(method_color(m))
                box.set_alpha(0.6)
            ax.plot([], [], color=method_color(m), lw=6, alpha=0.6, label=m)
        ax.set_xticks(range(len(positions)), [str(p) for p in positions])
        ax.set_xlabel("position")
        ax.set_title(f"{task}: {_PROTO_LABEL.get(proto, proto)}")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel(METRIC_LABEL[metric])
    axes[-1].legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_success(summary: dict[str, Any], path: Path) -> Path | None:
    """Bar chart of the success rate per task and method, one panel per protocol, with 95 % Wilson intervals."""
    tasks = sorted(summary.get("tasks", {}))
    if not tasks:
        return None
    plt = _plt()
    methods = sorted({m for t in tasks for m in summary["tasks"][t]},
                     key=lambda m: (list(_ORDER) + [m]).index(m))
    protos = sorted({p for t in tasks for m in summary["tasks"][t].values() for p in m})
    fig, axes = plt.subplots(1, len(protos), figsize=(5.5 * len(protos), 4), sharey=True, squeeze=False)
    width = 0.8 / max(len(methods), 1)
    for ax, proto in zip(axes[0], protos, strict=True):
        for j, m in enumerate(methods):
            cells = [summary["tasks"][t].get(m, {}).get(proto, {}) for t in tasks]
            vals = [c.get("success_rate") or 0.0 for c in cells]
            ci = [c.get("success_ci95") or [v, v] for c, v in zip(cells, vals, strict=True)]
            err = np.array([[v - lo for (lo, _), v in zip(ci, vals, strict=True)],
                            [hi - v for (_, hi), v in zip(ci, vals, strict=True)]]).clip(min=0.0)
            xs = [i + (j - (len(methods) - 1) / 2) * width for i in range(len(tasks))]
            ax.bar(xs, vals, width=width * 0.95, color=method_color(m), label=m, yerr=err, capsize=2,
                   error_kw={"lw": 0.8})
        ax.set_xticks(range(len(tasks)), tasks)
        ax.set_ylim(0, 1.2)
        ax.set_yticks(np.linspace(0, 1, 6))
        ax.set_title(f"success rate, {_PROTO_LABEL.get(proto, proto)} (95 % Wilson)")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("success rate")
    axes[0][-1].legend(loc="upper right", ncol=min(len(methods), 4), fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ---------------------------------------------------------------- robustness (eval --vary)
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


def plot_robustness(rows: Sequence[dict[str, Any]], path: Path) -> Path | None:
    """Success (top) and median completion time (bottom, when measured) against the swept quantity, per task;
    a line per method, 95 % Wilson bands."""
    if not rows:
        return None
    plt = _plt()
    panels = sorted({(r["task"], r["protocol"], r["name"]) for r in rows})
    timed = any(r["completion_time_s"] is not None for r in rows)
    fig, axes = plt.subplots(2 if timed else 1, len(panels), figsize=(4.5 * len(panels), 6.4 if timed else 3.6),
                             squeeze=False, sharex="col")
    for j, (task, proto, name) in enumerate(panels):
        for m in dict.fromkeys(r["method"] for r in rows):
            rs = [r for r in rows if (r["task"], r["protocol"], r["name"], r["method"]) == (task, proto, name, m)]
            if not rs:
                continue
            x = [r["value"] for r in rs]
            axes[0][j].plot(x, [r["success_rate"] for r in rs], "o-", color=method_color(m), label=m)
            axes[0][j].fill_between(x, [r["success_ci95"][0] for r in rs], [r["success_ci95"][1] for r in rs],
                                    color=method_color(m), alpha=0.15)
            if timed:
                axes[1][j].plot(x, [np.nan if r["completion_time_s"] is None else r["completion_time_s"]
                                    for r in rs], "s--", color=method_color(m), label=m)
        axes[0][j].set_title(f"{task}, {_PROTO_LABEL.get(proto, proto)}")
        axes[0][j].set_ylim(-0.02, 1.05)
        axes[-1][j].set_xlabel(name)
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate")
    if timed:
        axes[1][0].set_ylabel("median completion [s]")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _table_head(title: str, caption: str, columns: Sequence[str]) -> list[str]:
    """The lines that open a report section holding one table: its title, caption and header."""
    return ["", f"## {title}", "", caption, "", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]


def robustness_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The robustness table of report.md (empty without ``--vary`` results)."""
    if not rows:
        return []
    lines = _table_head("Success against the swept quantity (eval --vary / --observe)",
                        "One variability of the generated demonstrations, or the observed fraction of the human "
                        "movement (online interaction); 95 % Wilson intervals; completion: median time from the "
                        "human's start to the end of the robot's plan.",
                        ("task", "test", "method", "swept", "success", "completion [s]"))
    for r in rows:
        lo, hi = r["success_ci95"]
        done = "n/a" if r["completion_time_s"] is None else f"{r['completion_time_s']:.2f}"
        lines.append(f"| {r['task']} | {_PROTO_LABEL.get(r['protocol'], r['protocol'])} | {r['method']} | "
                     f"{r['name']} = {r['value']:g} | {r['success_rate']:.2f} [{lo:.2f}, {hi:.2f}] "
                     f"({r['n_success']}/{r['n']}) | {done} |")
    return lines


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


def extrapolation_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The extrapolation table of report.md (empty when no episode was flagged)."""
    if not rows:
        return []

    def cell(c: dict[str, Any]) -> str:
        if not c["n"]:
            return "none"
        lo, hi = c["ci95"]
        return f"{c['n_success'] / c['n']:.2f} [{lo:.2f}, {hi:.2f}] ({c['n_success']}/{c['n']})"

    lines = _table_head("Success where the robot model's frames sit as training never showed",
                        "Episodes whose prediction flagged a pair of its robot-model frames (`unseen_frame_relations`: "
                        "a relative pose beyond anything in the training demonstrations, "
                        "`tpinfer/frame_relations.py`) against the others; 95 % Wilson intervals.",
                        ("task", "test", "method", "flagged", "others"))
    for r in rows:
        lines.append(f"| {r['task']} | {_PROTO_LABEL.get(r['protocol'], r['protocol'])} | {r['method']} | "
                     f"{cell(r['unseen'])} | {cell(r['others'])} |")
    return lines


def plot_model(task: str, position: int, demo: int, protocol_name: str, methods: Sequence[str], seed: int,
               path: Path) -> Path | None:
    """Demonstrations (black), the test demonstration (red) and each method's prediction (Fig 6.3, B.1).

    Four panels over normalised time: human x and y, robot x and y; the
    predictions carry a 2-sigma band where the method gives a covariance.
    """
    from scenarios import episode as protocol

    preds = {m: protocol.fit_and_predict(task, position, demo, m, protocol_name, seed) for m in methods}
    first = next(iter(preds.values()), None)
    if first is None:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    panels = [("human", 0, "Hx [m]"), ("human", 1, "Hy [m]"), ("robot", 0, "Rx [m]"), ("robot", 1, "Ry [m]")]
    for ax, (who, k, label) in zip(axes, panels, strict=True):
        for d in first.train:
            traj = getattr(d, who)
            ax.plot(np.linspace(0, 1, len(traj)), traj[:, k], color="black", lw=0.8, alpha=0.7)
        test = getattr(first.test, who)
        t = np.linspace(0, 1, len(test))
        ax.plot(t, test[:, k], color="red", lw=1.5, label="test demonstration")
        if who == "robot":
            for m, p in preds.items():
                if p.prediction is None:
                    continue
                r = p.prediction.robot
                sd = np.sqrt(np.maximum(p.prediction.robot_cov[:, k, k], 0.0))
                c = method_color(m)
                ax.plot(t, r[:, k], color=c, lw=1.5, label=m)
                if np.any(sd > 0):
                    ax.fill_between(t, r[:, k] - 2 * sd, r[:, k] + 2 * sd, color=c, alpha=0.15)
        ax.set_xlabel("normalised time")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].legend(fontsize=7, loc="best")
    fig.suptitle(f"{task}, position {position}, demonstration {demo}, {_PROTO_LABEL[protocol_name]}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_jerk(task: str, position: int, protocol_name: str, methods: Sequence[str], seed: int,
              path: Path) -> Path | None:
    """Jerk profiles per trajectory at one position: the demonstrations and each method (Fig 6.6)."""
    from scenarios import episode as protocol

    demos = protocol.demonstrations(task, position, seed)
    plt = _plt()
    fig, axes = plt.subplots(1, 1 + len(methods), figsize=(4 * (1 + len(methods)), 3.4), sharey=True)
    axes = np.atleast_1d(axes)
    for d in demos:
        prof = protocol.jerk_profile(d.robot, d)
        axes[0].plot(np.linspace(0, 1, len(prof)), prof, lw=0.8)
    axes[0].set_title("demonstrations")
    for ax, m in zip(axes[1:], methods, strict=True):
        for k in range(1, len(demos) + 1):
            p = protocol.fit_and_predict(task, position, k, m, protocol_name, seed)
            if p.prediction is None:
                continue
            prof = protocol.jerk_profile(p.prediction.robot, p.test)
            ax.plot(np.linspace(0, 1, len(prof)), prof, lw=0.8)
        ax.set_title(f"{m}, {_PROTO_LABEL[protocol_name]}")
    for ax in axes:
        ax.set_xlabel("normalised time")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("jerk [m/s^3]")
    fig.suptitle(f"{task}, position {position}: jerk per trajectory")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ---------------------------------------------------------------- report.md
def _fmt(x: float | None, nd: int = 4) -> str:
    return "n/a" if x is None else f"{x:.{nd}f}"


def _mean(summary: dict[str, Any], task: str, method: str, proto: str, metric: str) -> float | None:
    return summary.get("tasks", {}).get(task, {}).get(method, {}).get(proto, {}).get(metric, {}).get("mean")


def render_markdown(summary: dict[str, Any], plots: dict[str, str], *, command: str | None = None,
                    wall_time_s: float | None = None) -> str:
    """The text of ``report.md``."""
    lines = ["# Evaluation report", ""]
    if command:
        lines += ["Regenerate with:", "", "```bash", command, "```", ""]
    seeds = summary.get("seeds") or []
    lines.append(f"Episodes: {summary.get('episodes', 0)}."
                 + (f" Seeds: {', '.join(map(str, seeds))}." if seeds else "")
                 + (f" Sweep wall time: {wall_time_s:.1f} s (this run; resumed episodes are not run again)."
                    if wall_time_s is not None else "")
                 + (f" The episodes' own wall times sum to {summary['episode_wall_time_s']:.0f} s."
                    if summary.get("episode_wall_time_s") else ""))
    tasks = summary.get("tasks", {})
    present = {p for methods in tasks.values() for protos in methods.values() for p in protos}
    columns = ["test1", "test2"] + [p for p in _PROTO_LABEL if p in present and p not in ("test1", "test2")]
    lines += ["", "## Success rates (physics)", "",
              "Success rate [95 % Wilson interval] (successes/episodes), pooled over the seeds.", "",
              "| task | method | " + " | ".join(_PROTO_LABEL[p] for p in columns) + " |",
              "|---|---|" + "---|" * len(columns)]
    for task, methods in tasks.items():
        for m, protos in methods.items():
            cells = [rate_text(protos.get(proto), counts=True) for proto in columns]
            lines.append(f"| {task} | {m} | " + " | ".join(cells) + " |")
    lines += ["", "## Paired comparisons (exact McNemar test)", ""] + comparison_lines(summary)
    lines += ["", "## Beside the thesis (mean over positions, metres)", "",
              "| task | metric | thesis TP T1 | ours TP T1 | thesis ProMP T1 | ours ProMP T1 "
              "| thesis TP T2 | ours TP T2 | thesis ProMP T2 | ours ProMP T2 |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for task, metrics in THESIS.items():
        for metric, vals in metrics.items():
            name = TASK_POINT_NAME.get(task, "task-point error") if metric == "task_error_m" else "trajectory RMSE"
            cells = []
            for proto in ("test1", "test2"):
                for m in ("tp", "promp"):
                    cells += [_fmt(vals[(m, proto)]), _fmt(_mean(summary, task, m, proto, metric))]
            lines.append(f"| {task} | {name} | " + " | ".join(cells) + " |")
    lines += ["", "## Ordering of TP-inference and ProMP against the thesis", ""]
    rows = orderings(summary)
    lines += [ordering_sentence(r) for r in rows]
    measured = [r for r in rows if r["agrees"] is not None]
    if measured:
        n_ok = sum(r["agrees"] for r in measured)
        lines += ["", f"The ordering agrees with the thesis in {n_ok} of {len(measured)} measured comparisons."]
    phys = physics_sentences(summary)
    if phys:
        lines += ["", "What the thesis could only guess from the errors (success under 1 cm, failure over 2 cm), "
                  "physics measured here:", ""] + phys
    lines += ["", "## Failures by reason", ""]
    any_fail = False
    for task, methods in summary.get("tasks", {}).items():
        for m, protos in methods.items():
            for proto, st in protos.items():
                if st["failures"]:
                    any_fail = True
                    reasons = ", ".join(f"{k} ({v})" for k, v in st["failures"].items())
                    lines.append(f"- {task} / {m} / {_PROTO_LABEL.get(proto, proto)}: {reasons}")
    if not any_fail:
        lines.append("None.")
    if plots:
        lines += ["", "## Plots", ""]
        for name, rel in plots.items():
            lines += [f"### {name}", "", f"![{name}]({rel})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_report(results: Sequence[dict[str, Any]], out_dir: str | Path, *, seed: int = 0, plots: bool = True,
                 command: str | None = None, wall_time_s: float | None = None) -> dict[str, Path]:
    """Write ``summary.json``, the plots (into ``out_dir/plots``) and ``report.md``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    varied = robustness(results)
    if varied:  # cells of different --vary values are kept apart: the method label carries the value
        results = [{**r, "method": varied_label(r)} for r in results]
    summary = summarize(results)
    summary["orderings"] = orderings(summary)
    summary["robustness"] = varied
    summary["extrapolation"] = extra = extrapolation(results)
    if wall_time_s is not None:
        summary["wall_time_s"] = wall_time_s
    summary["episode_wall_time_s"] = float(sum(r.get("wall_time_s") or 0.0 for r in results))
    paths: dict[str, Path] = {"summary": out / "summary.json"}
    paths["summary"].write_text(json.dumps(jsonable(summary), indent=1, sort_keys=True, allow_nan=False) + "\n")
    rel: dict[str, str] = {}
    if plots and results:
        plot_dir = out / "plots"
        plot_dir.mkdir(exist_ok=True)
        made = _make_plots(results, summary, plot_dir, seed)
        p = plot_robustness(varied, plot_dir / "robustness.png")
        if p:
            made["success against the varied quantity"] = p
        for name, p in made.items():
            paths[name] = p
            rel[name] = str(p.relative_to(out))
    paths["report"] = out / "report.md"
    text = render_markdown(summary, rel, command=command, wall_time_s=wall_time_s)
    tail = robustness_lines(varied) + extrapolation_lines(extra)
    paths["report"].write_text(text + "\n".join(tail) + ("\n" if tail else ""))
    return paths


def _make_plots(results: Sequence[dict[str, Any]], summary: dict[str, Any], plot_dir: Path,
                seed: int) -> dict[str, Path]:
    made: dict[str, Path] = {}
    p = plot_success(summary, plot_dir / "success.png")
    if p:
        made["success rates"] = p
    for task in sorted({r["task"] for r in results}):
        rs = [r for r in results if r["task"] == task]
        for metric in ("task_error_m", "rmse_m"):
            p = plot_boxes(rs, task, metric, plot_dir / f"box_{task}_{metric}.png")
            if p:
                made[f"{task}: {METRIC_LABEL[metric]} per position"] = p
        model_methods = [m for m in _methods_of(rs) if m in _MODEL_METHODS]
        if not model_methods:
            continue
        # the model plot shows the Test 1 episode with the largest task error of the first method (Fig 6.3)
        cand = [r for r in rs if r["method"] == model_methods[0] and r.get("rmse_m") is not None]
        if cand:
            worst = max(cand, key=lambda r: (r.get("task_error_m") or r["rmse_m"] or 0.0))
            p = plot_model(task, int(worst["position"]), int(worst["demo"]), worst["protocol"], model_methods,
                           seed, plot_dir / f"model_{task}.png")
            if p:
                made[f"{task}: model and prediction"] = p
        pos = min(int(r["position"]) for r in rs)
        p = plot_jerk(task, pos, "test1", model_methods, seed, plot_dir / f"jerk_{task}.png")
        if p:
            made[f"{task}: jerk profiles"] = p
    return made
