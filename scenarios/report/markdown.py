"""The text of ``report.md`` and the writing of a sweep's report (``summary.json``, plots, ``report.md``).

``report.md`` holds the success rates as ``0.98 [0.88, 1.00]``, the paired
tests, the measured figures beside the thesis' table (DESIGN.md, "The thesis
in numbers") and, per task and metric, whether the ordering of TP-inference
and ProMP agrees with the thesis; the robustness and extrapolation tables
when the records carry them.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from scenarios.episode.record import jsonable
from scenarios.report.plots import make_plots, plot_robustness
from scenarios.report.stats import comparison_sentence
from scenarios.report.summary import (
    PROTO_LABEL,
    TASK_POINT_NAME,
    THESIS,
    extrapolation,
    find_comparison,
    orderings,
    rate_text,
    robustness,
    summarize,
    varied_label,
)


def ordering_sentence(row: dict[str, Any]) -> str:
    """One plain sentence about an :func:`orderings` row."""
    name = TASK_POINT_NAME.get(row["task"], "task-point error") if row["metric"] == "task_error_m" else "RMSE"
    where = f"{row['task']}, {name}, {PROTO_LABEL[row['protocol']]}"
    thesis = "TP-inference lower than ProMP" if row["thesis_tp"] < row["thesis_promp"] else \
        "ProMP lower than TP-inference"
    if row["agrees"] is None:
        return f"- {where}: not measured here (thesis: {thesis})."
    ours = "TP-inference lower" if row["ours_tp"] < row["ours_promp"] else "ProMP lower"
    verdict = "agrees with" if row["agrees"] else "differs from"
    return (f"- {where}: {ours} (TP-inference {row['ours_tp']:.4f} m, ProMP {row['ours_promp']:.4f} m); "
            f"this {verdict} the thesis ({thesis}: TP-inference {row['thesis_tp']:.4f} m, "
            f"ProMP {row['thesis_promp']:.4f} m).")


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
            out.append(f"- {task}, {PROTO_LABEL[proto]}: success TP-inference {rate_text(tp)}, "
                       f"ProMP {rate_text(pm)}; {who}.")
    return out


def comparison_lines(summary: dict[str, Any]) -> list[str]:
    """The markdown table of the paired comparisons (exact McNemar, same episodes)."""
    rows = summary.get("comparisons", [])
    if not rows:
        return ["No two methods ran on the same episodes."]
    lines = ["Each pair of methods on the episodes both ran (same task, position, demonstration, protocol, "
             "seed): n pairs, the discordant counts (A succeeded and B failed, and the reverse) and the "
             "two-sided exact McNemar p-value (binomial test on the discordant pairs).", "", *COMPARISON_HEAD]
    return lines + [comparison_row(r) for r in rows]


#: The header of a table of paired comparisons (:func:`comparison_row`).
COMPARISON_HEAD: tuple[str, str] = ("| task | protocol | A | B | n | A rate | B rate | A only | B only | p | verdict |",
                                    "|---|---|---|---|---|---|---|---|---|---|---|")


def comparison_row(r: dict[str, Any], task: str | None = None, a: str | None = None, b: str | None = None) -> str:
    """One row of a table of paired comparisons (:func:`scenarios.report.stats.paired_comparisons`' row);
    ``task``, ``a``, ``b``: how to show the task and the methods (default: as named)."""
    return (f"| {task or r['task']} | {PROTO_LABEL.get(r['protocol'], r['protocol'])} | {a or r['a']} "
            f"| {b or r['b']} | {r['n']} | {r['a_success'] / r['n']:.2f} | {r['b_success'] / r['n']:.2f} "
            f"| {r['a_only']} | {r['b_only']} | {r['p_value']:.3g} | {comparison_sentence(r)} |")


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
        lines.append(f"| {r['task']} | {PROTO_LABEL.get(r['protocol'], r['protocol'])} | {r['method']} | "
                     f"{r['name']} = {r['value']:g} | {r['success_rate']:.2f} [{lo:.2f}, {hi:.2f}] "
                     f"({r['n_success']}/{r['n']}) | {done} |")
    return lines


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
        lines.append(f"| {r['task']} | {PROTO_LABEL.get(r['protocol'], r['protocol'])} | {r['method']} | "
                     f"{cell(r['unseen'])} | {cell(r['others'])} |")
    return lines


def _fmt(x: float | None, nd: int = 4) -> str:
    return "n/a" if x is None else f"{x:.{nd}f}"


def _mean(summary: dict[str, Any], task: str, method: str, proto: str, metric: str) -> float | None:
    return summary.get("tasks", {}).get(task, {}).get(method, {}).get(proto, {}).get(metric, {}).get("mean")


def thesis_lines(summary: dict[str, Any], tp: str = "tp", promp: str = "promp",
                 task_label: Callable[[str], str] = str) -> list[str]:
    """The table of the thesis' means beside ours (DESIGN.md, "The thesis in numbers"), [m]; ``tp`` and
    ``promp``: the methods of the summary that stand for TP-inference and ProMP."""
    lines = ["| task | metric | thesis TP T1 | ours TP T1 | thesis ProMP T1 | ours ProMP T1 "
             "| thesis TP T2 | ours TP T2 | thesis ProMP T2 | ours ProMP T2 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for task, metrics in THESIS.items():
        for metric, vals in metrics.items():
            name = TASK_POINT_NAME.get(task, "task-point error") if metric == "task_error_m" else "trajectory RMSE"
            cells = []
            for proto in ("test1", "test2"):
                for thesis_name, ours in (("tp", tp), ("promp", promp)):
                    cells += [_fmt(vals[(thesis_name, proto)]), _fmt(_mean(summary, task, ours, proto, metric))]
            lines.append(f"| {task_label(task)} | {name} | " + " | ".join(cells) + " |")
    return lines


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
    columns = ["test1", "test2"] + [p for p in PROTO_LABEL if p in present and p not in ("test1", "test2")]
    lines += ["", "## Success rates (physics)", "",
              "Success rate [95 % Wilson interval] (successes/episodes), pooled over the seeds.", "",
              "| task | method | " + " | ".join(PROTO_LABEL[p] for p in columns) + " |",
              "|---|---|" + "---|" * len(columns)]
    for task, methods in tasks.items():
        for m, protos in methods.items():
            cells = [rate_text(protos.get(proto), counts=True) for proto in columns]
            lines.append(f"| {task} | {m} | " + " | ".join(cells) + " |")
    lines += ["", "## Paired comparisons (exact McNemar test)", ""] + comparison_lines(summary)
    lines += ["", "## Beside the thesis (mean over positions, metres)", ""] + thesis_lines(summary)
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
                    lines.append(f"- {task} / {m} / {PROTO_LABEL.get(proto, proto)}: {reasons}")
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
        made = make_plots(results, summary, plot_dir, seed)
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


__all__ = ["COMPARISON_HEAD", "comparison_lines", "comparison_row", "extrapolation_lines", "ordering_sentence",
           "physics_sentences", "render_markdown", "robustness_lines", "thesis_lines", "write_report"]
