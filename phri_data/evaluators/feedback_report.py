"""The feedback experiment's outputs: curves, paired statistics, a figure and a report.

Layout of ``--out DIR`` (`write_experiment`)::

    feedback_curves.parquet   one row per condition × task × participant × k (`CURVES_SCHEMA`)
    feedback_summary.parquet  mean and 95 % bootstrap CI over participants per condition × task
                              × k (`SUMMARY_SCHEMA`)
    report.md                 the paired comparison at K events and the figures
    plots/feedback_regret.png regret against the number of feedback events, a panel per task
    plots/feedback_<task>.png regret and θ angle against the number of feedback events
    experiment.json           the conditions, participants, seed, the package versions that
                              computed the numbers and the sha256 of every file; written last

The paired test compares each condition's regret after K events with the first condition's
(`statistics.paired_test`: paired t and Wilcoxon signed-rank over the same participants).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa
from matplotlib.figure import Figure

from phri_data.evaluators import statistics
from phri_data.evaluators.outputs import write_marker, write_table, write_text
from phri_data.evaluators.plots import COLORS, save_figure

CURVES_FILE: Final = "feedback_curves.parquet"
SUMMARY_FILE: Final = "feedback_summary.parquet"
REPORT_FILE: Final = "report.md"
MARKER: Final = "experiment.json"
OVERVIEW_PLOT: Final = "plots/feedback_regret.png"
SCORES: Final = ("regret", "theta_angle_rad")
LABELS: Final = {"regret": "regret (cost units)", "theta_angle_rad": "angle(θ̂, θ*) (rad)"}

CURVES_SCHEMA: Final = pa.schema(
    [
        ("condition", pa.string()),
        ("task", pa.string()),
        ("participant", pa.string()),
        ("events", pa.int64()),
        ("kind", pa.string()),
        ("t_s", pa.float64()),
        ("regret", pa.float64()),
        ("theta_angle_rad", pa.float64()),
    ]
)
SUMMARY_SCHEMA: Final = pa.schema(
    [
        ("condition", pa.string()),
        ("task", pa.string()),
        ("events", pa.int64()),
        ("score", pa.string()),
        ("n", pa.int64()),
        ("mean", pa.float64()),
        ("ci95_low", pa.float64()),
        ("ci95_high", pa.float64()),
    ]
)


def summary_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Mean and bootstrap CI of each score over participants per condition × task × k."""
    groups: dict[tuple[str, str, int], list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["condition"], row["task"], int(row["events"])), []).append(row)
    out = []
    for (condition, task, k), mine in groups.items():
        for score in SCORES:
            d = statistics.describe([float(r[score]) for r in mine])
            out.append(
                {
                    "condition": condition,
                    "task": task,
                    "events": k,
                    "score": score,
                    "n": d.n,
                    "mean": d.mean,
                    "ci95_low": d.ci_low,
                    "ci95_high": d.ci_high,
                }
            )
    return out


def feedback_plot(path: Path, task: str, summary: Sequence[Mapping[str, Any]]) -> None:
    """Regret and θ angle against the number of feedback events, one line per condition."""
    mine = [r for r in summary if r["task"] == task]
    fig = Figure(figsize=(10.0, 3.8), dpi=100, layout="constrained")
    axes = fig.subplots(1, len(SCORES), squeeze=False)[0]
    for ax, score in zip(axes, SCORES, strict=True):
        _curves(ax, [r for r in mine if r["score"] == score])
        ax.set_ylabel(LABELS[score])
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{task}: learning from every kind of feedback (mean, 95 % CI over participants)")
    save_figure(fig, path)


def overview_plot(path: Path, tasks: Sequence[str], summary: Sequence[Mapping[str, Any]]) -> None:
    """Regret against the number of feedback events, one panel per task (the README figure)."""
    fig = Figure(figsize=(3.6 * len(tasks) + 0.4, 3.6), dpi=100, layout="constrained")
    axes = fig.subplots(1, len(tasks), squeeze=False)[0]
    for ax, task in zip(axes, tasks, strict=True):
        _curves(ax, [r for r in summary if r["task"] == task and r["score"] == "regret"])
        ax.set_title(task)
    axes[0].set_ylabel(LABELS["regret"])
    axes[-1].legend(fontsize=6)
    fig.suptitle("regret against the number of feedback events (mean, 95 % CI over participants)")
    save_figure(fig, path)


def _curves(ax: Any, rows: Sequence[Mapping[str, Any]]) -> None:
    """One line (mean) and band (CI) per condition of `rows` (one task, one score)."""
    conditions = list(dict.fromkeys(str(r["condition"]) for r in rows))
    for i, condition in enumerate(conditions):
        pts = sorted((r for r in rows if r["condition"] == condition), key=lambda r: r["events"])
        color = COLORS[i % len(COLORS)]
        k = [int(r["events"]) for r in pts]
        ax.plot(k, [r["mean"] for r in pts], "o-", ms=3, color=color, label=condition)
        band = [r for r in pts if r["ci95_low"] is not None]
        if band:
            ax.fill_between(
                [int(r["events"]) for r in band],
                [r["ci95_low"] for r in band],
                [r["ci95_high"] for r in band],
                color=color,
                alpha=0.15,
                linewidth=0,
            )
    ax.set_xlabel("feedback events")
    ax.grid(alpha=0.3)


def report_text(
    rows: Sequence[Mapping[str, Any]], tasks: Sequence[str], max_events: int, plots: Sequence[str]
) -> str:
    """Markdown: per task, each condition's regret after `max_events` events against the first
    condition's (paired over participants), then the figures."""
    lines = [f"# Learning from every kind of feedback (regret after {max_events} events)", ""]
    for task in tasks:
        last = [r for r in rows if r["task"] == task and int(r["events"]) == max_events]
        conditions = list(dict.fromkeys(str(r["condition"]) for r in last))
        if not conditions:
            continue
        by = {c: _regret_by_participant(last, c) for c in conditions}
        base = conditions[0]
        lines += [
            f"## {task}",
            "",
            f"| condition | n | mean regret | 95 % CI | − {base} | paired t p | Wilcoxon p |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in conditions:
            d = statistics.describe(list(by[c].values()))
            test = statistics.paired_test(by[c], by[base])
            lines.append(
                f"| {c} | {d.n} | {_num(d.mean)} | {_ci(d.ci_low, d.ci_high)} | "
                f"{_num(test.diff_mean)} | {_num(test.t_p)} | {_num(test.wilcoxon_p)} |"
            )
        lines.append("")
    lines += [f"![{Path(p).stem}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def write_experiment(
    out_dir: Path,
    rows: Sequence[Mapping[str, Any]],
    tasks: Sequence[str],
    max_events: int,
    facts: Mapping[str, Any],
) -> list[str]:
    """Write every output of the module docstring into `out_dir`; returns their names."""
    summary = summary_rows(rows)
    files = [write_table(out_dir, CURVES_FILE, rows, CURVES_SCHEMA)]
    files.append(write_table(out_dir, SUMMARY_FILE, summary, SUMMARY_SCHEMA))
    plots = [OVERVIEW_PLOT]
    overview_plot(out_dir / OVERVIEW_PLOT, tasks, summary)
    for task in tasks:
        name = f"plots/feedback_{task}.png"
        feedback_plot(out_dir / name, task, summary)
        plots.append(name)
    files += plots
    files.append(write_text(out_dir, REPORT_FILE, report_text(rows, tasks, max_events, plots)))
    files.append(write_marker(out_dir, facts, files, MARKER))
    return files


def clear_experiment(out_dir: Path) -> None:
    """Remove what a previous experiment wrote into `out_dir` (only its files)."""
    for name in (CURVES_FILE, SUMMARY_FILE, REPORT_FILE, MARKER):
        (out_dir / name).unlink(missing_ok=True)
    for plot in (out_dir / "plots").glob("feedback_*.png"):  # the overview's name included
        plot.unlink()


def _regret_by_participant(rows: Sequence[Mapping[str, Any]], condition: str) -> dict[str, float]:
    return {str(r["participant"]): float(r["regret"]) for r in rows if r["condition"] == condition}


def _num(value: float | None) -> str:
    return "–" if value is None or not np.isfinite(value) else f"{value:.3g}"


def _ci(low: float | None, high: float | None) -> str:
    return "–" if low is None or high is None else f"[{low:.3g}, {high:.3g}]"
