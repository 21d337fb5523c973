"""Plots of a sweep (matplotlib, Agg; imported inside the functions: a heavy optional library).

Box plots of task-point error and RMSE per position for Test 1 and Test 2
(thesis Fig 6.2, 6.5), a model plot with the demonstrations and the predicted
trajectory (Fig 6.3, B.1), jerk profiles (Fig 6.6), success rates per task and
method, and success against a swept quantity (``eval --vary`` / ``--observe``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios import episode as protocol
from scenarios.methods import REGISTRY
from scenarios.report.summary import METHOD_ORDER, METRIC_LABEL, PROTO_LABEL, method_color, methods_of

#: Methods drawn in the model and jerk plots (those that learn a model; not the oracle).
MODEL_METHODS = tuple(name for name, e in REGISTRY.items() if e.learns)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_boxes(results: Sequence[dict[str, Any]], task: str, metric: str, path: Path) -> Path | None:
    """Box plot of ``metric`` per position, one panel per protocol present (Test 1 and Test 2: Fig 6.2, 6.5)."""
    rs = [r for r in results if r["task"] == task and r.get(metric) is not None]
    if not rs:
        return None
    plt = _plt()
    methods = methods_of(rs)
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
        ax.set_title(f"{task}: {PROTO_LABEL.get(proto, proto)}")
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
                     key=lambda m: (list(METHOD_ORDER) + [m]).index(m))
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
        ax.set_title(f"success rate, {PROTO_LABEL.get(proto, proto)} (95 % Wilson)")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("success rate")
    axes[0][-1].legend(loc="upper right", ncol=min(len(methods), 4), fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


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
        axes[0][j].set_title(f"{task}, {PROTO_LABEL.get(proto, proto)}")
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


def plot_model(task: str, position: int, demo: int, protocol_name: str, methods: Sequence[str], seed: int,
               path: Path) -> Path | None:
    """Demonstrations (black), the test demonstration (red) and each method's prediction (Fig 6.3, B.1).

    Four panels over normalised time: human x and y, robot x and y; the
    predictions carry a 2-sigma band where the method gives a covariance.
    """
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
    fig.suptitle(f"{task}, position {position}, demonstration {demo}, {PROTO_LABEL[protocol_name]}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_jerk(task: str, position: int, protocol_name: str, methods: Sequence[str], seed: int,
              path: Path) -> Path | None:
    """Jerk profiles per trajectory at one position: the demonstrations and each method (Fig 6.6)."""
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
        ax.set_title(f"{m}, {PROTO_LABEL[protocol_name]}")
    for ax in axes:
        ax.set_xlabel("normalised time")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("jerk [m/s^3]")
    fig.suptitle(f"{task}, position {position}: jerk per trajectory")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def make_plots(results: Sequence[dict[str, Any]], summary: dict[str, Any], plot_dir: Path,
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
        model_methods = [m for m in methods_of(rs) if m in MODEL_METHODS]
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


__all__ = ["MODEL_METHODS", "make_plots", "plot_boxes", "plot_jerk", "plot_model", "plot_robustness", "plot_success"]
