"""Learning curves over the episodes of campaigns (``curves.parquet``, ``plots/curve_<task>.png``).

A campaign (``phri record --episodes K``) is one participant meeting one learner K times, the
learner keeping what it learnt. For every task × learner × episode × metric of `CURVE_METRICS`,
`curve_rows` gives the mean over the campaigns (participants) with a bootstrap 95 % CI of the
mean (`statistics.bootstrap_ci`: BCa, the report's seed, so the same evaluation gives the same
bytes). Sessions that are not episodes of a campaign do not enter the curves.

`CURVES_SCHEMA`: mode, task, learner (strings), episode (int64), metric (string), n (int64,
campaigns with a value), mean, ci95_low, ci95_high (float64; CI null for n < 2).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa
from matplotlib.figure import Figure

from phri_data.evaluators.outputs import CURVES_FILE
from phri_data.evaluators.plots import COLORS, LABELS, save_figure
from phri_data.evaluators.statistics import N_RESAMPLES, bootstrap_ci

CURVE_METRICS: Final = ("episode_return", "final_distance", "effort_l2_Nm", "interaction_time_s")
"""What a learning curve shows per episode (docs/metrics.md)."""

CURVES_SCHEMA: Final = pa.schema(
    [
        ("mode", pa.string()),
        ("task", pa.string()),
        ("learner", pa.string()),
        ("episode", pa.int64()),
        ("metric", pa.string()),
        ("n", pa.int64()),
        ("mean", pa.float64()),
        ("ci95_low", pa.float64()),
        ("ci95_high", pa.float64()),
    ]
)


def curve_rows(
    metric_rows: Sequence[Mapping[str, Any]],
    episodes: Mapping[str, int],
    mode: str,
    learners: Sequence[str],
    n_resamples: int = N_RESAMPLES,
) -> list[dict[str, Any]]:
    """Rows of `CURVES_SCHEMA`, sorted by task, learner (in the given order), metric, episode.

    metric_rows: ``metrics.parquet`` rows; episodes: session id -> episode number of every
    session that is an episode of a campaign."""
    values: dict[tuple[str, str, str, int], list[float]] = {}
    for row in metric_rows:
        episode = episodes.get(str(row["session_id"]))
        if episode is None:
            continue
        for metric in CURVE_METRICS:
            value = row.get(metric)
            if value is not None and np.isfinite(value):
                key = (str(row["task"]), str(row["learner"]), metric, episode)
                values.setdefault(key, []).append(float(value))
    order = {name: i for i, name in enumerate(learners)}
    out = []
    for task, learner, metric, episode in sorted(
        values, key=lambda k: (k[0], order.get(k[1], len(order)), CURVE_METRICS.index(k[2]), k[3])
    ):
        x = values[(task, learner, metric, episode)]
        ci = bootstrap_ci(x, n_resamples=n_resamples)
        out.append(
            {
                "mode": mode,
                "task": task,
                "learner": learner,
                "episode": episode,
                "metric": metric,
                "n": len(x),
                "mean": float(np.mean(x)),
                "ci95_low": None if ci is None else ci[0],
                "ci95_high": None if ci is None else ci[1],
            }
        )
    return out


def curve_plot(path: Path, task: str, rows: Sequence[Mapping[str, Any]]) -> bool:
    """One panel per metric of `CURVE_METRICS`: mean over participants per episode, with its 95 %
    CI as a band, one line per learner; False if the task has no curve."""
    mine = [r for r in rows if r["task"] == task]
    metrics = [m for m in CURVE_METRICS if any(r["metric"] == m for r in mine)]
    if not metrics:
        return False
    learners = list(dict.fromkeys(str(r["learner"]) for r in mine))
    fig = Figure(figsize=(3.4 * len(metrics) + 0.6, 3.4), dpi=100, layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    for ax, metric in zip(axes, metrics, strict=True):
        for i, learner in enumerate(learners):
            pts = [r for r in mine if r["metric"] == metric and r["learner"] == learner]
            if not pts:
                continue
            color = COLORS[i % len(COLORS)]
            ep = np.array([r["episode"] for r in pts], dtype=np.float64)
            ax.plot(ep, [r["mean"] for r in pts], "o-", color=color, label=learner, ms=3)
            band = [r for r in pts if r["ci95_low"] is not None]
            if band:
                ax.fill_between(
                    [r["episode"] for r in band],
                    [r["ci95_low"] for r in band],
                    [r["ci95_high"] for r in band],
                    color=color,
                    alpha=0.2,
                    linewidth=0,
                )
        ax.set_xlabel("episode")
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{task}: learning over episodes (mean, 95 % CI over participants)")
    save_figure(fig, path)
    return True


def render_curves(rows: Sequence[Mapping[str, Any]], plots: Sequence[str]) -> list[str]:
    """Markdown lines: per task, the mean of each curve metric at the first and last episode
    per learner, and the curve plots (empty without campaigns)."""
    if not rows:
        return []
    lines = [
        "## Learning over episodes",
        "",
        "Mean over participants (campaigns), 95 % bootstrap CI in brackets "
        f"(`{CURVES_FILE}` has every episode).",
        "",
        "| task | learner | metric | first episode | last episode |",
        "|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["task"]), str(r["learner"]), str(r["metric"])), []).append(r)
    for (task, learner, metric), pts in groups.items():
        first, last = pts[0], pts[-1]
        lines.append(f"| {task} | {learner} | `{metric}` | {_cell(first)} | {_cell(last)} |")
    lines.append("")
    lines += [f"![learning curves]({p})" for p in plots if "/curve_" in p]
    return [*lines, ""] if plots else lines


def _cell(row: Mapping[str, Any]) -> str:
    text = f"e{row['episode']}: {row['mean']:.4g}"
    if row["ci95_low"] is not None:
        text += f" [{row['ci95_low']:.4g}, {row['ci95_high']:.4g}]"
    return text
