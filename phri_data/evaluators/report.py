"""``report.md``: the evaluation as Markdown (tables per task, RM-ANOVA, study comparison, plots).

Every number comes from ``summary.parquet`` (the report adds none of its own), formatted with
4 significant digits (p-values 2). Nothing machine- or time-dependent is printed, so the same
evaluation gives the same report byte for byte.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from phri_data.evaluators.reference import STUDY_CITATION, STUDY_RATIOS
from phri_data.evaluators.study_logs import render_comparison


@dataclass(frozen=True)
class ReportInput:
    """What the report shows (all plain values; see `phri_data.evaluators.evaluate`)."""

    dataset: str
    dataset_name: str
    mode: str
    learners: tuple[str, ...]
    baseline: str | None
    metric_names: tuple[str, ...]
    metric_rows: Sequence[Mapping[str, Any]]
    summary: Sequence[Mapping[str, Any]]
    skipped: Mapping[str, str] = field(default_factory=dict)
    plots: Sequence[str] = ()
    study_rows: Sequence[Mapping[str, Any]] = ()
    """`phri_data.evaluators.study_logs.comparison_rows` (imported study logs only)."""
    study_citations: Sequence[str] = ()
    references: int = 0
    """Imported reference sessions left out (optimal demonstrations, no interaction)."""
    study_sessions: Sequence[str] = ()
    """Markdown lines of `phri_data.evaluators.study_agreement.render` (replay vs the study
    robot, session by session)."""
    profiles: Sequence[str] = ()
    """The learner profiles the sessions were replayed under."""
    twins: Sequence[str] = ()
    """Markdown lines of `phri_data.evaluators.twins.render_twins` (closed loop with twins)."""
    curves: Sequence[str] = ()
    """Markdown lines of `phri_data.evaluators.curves.render_curves` (campaigns of episodes)."""


def render_report(r: ReportInput) -> str:
    """The Markdown text of report.md."""
    tasks = sorted({str(row["task"]) for row in r.metric_rows})
    sessions = {str(row["session_id"]) for row in r.metric_rows}
    lines = [
        "# phri-data evaluation",
        "",
        f"- dataset: `{r.dataset}` ({r.dataset_name})",
        f"- mode: **{r.mode}** (docs/metrics.md)",
        f"- learners: {', '.join(r.learners)}; paired tests against "
        f"{'`' + r.baseline + '`' if r.baseline else '(no baseline among the learners)'}",
        f"- sessions evaluated: {len(sessions)} (tasks: {', '.join(tasks) or '-'}); "
        f"skipped as invalid: {len(r.skipped)}",
        *([f"- learner profiles: {', '.join(r.profiles)}"] if r.profiles else []),
        "",
        "Statistics: mean ± SD (ddof 1); 95 % CI = bootstrap BCa of the mean (9,999 resamples, "
        "seeded); IQM = interquartile mean; Δ = mean paired difference learner − baseline; "
        "ratio = mean(baseline) / mean(learner) over the pairs; p(t) paired t-test, "
        "p(W) Wilcoxon signed-rank, both two-sided, paired by session.",
    ]
    if r.mode == "replay":
        lines += [
            "",
            "Replay scores only what the learner learned and planned from the logged samples; "
            "effort, interaction time, corrections, costs and executed regret are null.",
        ]
    if r.references:
        lines += [
            "",
            f"Reference sessions (optimal demonstrations without interaction) left out: "
            f"{r.references}.",
        ]
    lines += _skipped(r.skipped)
    lines += _not_applicable(r.metric_rows)
    for task in tasks:
        lines += _task_section(r, task)
    lines += _study_comparison(r)
    lines += render_comparison(r.study_rows, r.study_citations)
    lines += list(r.study_sessions)
    lines += list(r.twins)
    lines += list(r.curves)
    if r.plots:
        lines += ["", "## Plots", ""]
        lines += [f"![{p}]({p})" for p in r.plots]
    return "\n".join(lines) + "\n"


def _skipped(skipped: Mapping[str, str]) -> list[str]:
    if not skipped:
        return []
    out = ["", "## Skipped sessions (invalid)", ""]
    out += [f"- `{sid}`: {' '.join(msg.split())}" for sid, msg in sorted(skipped.items())]
    return out


def _not_applicable(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    counts: dict[tuple[str, str], int] = {}
    for row in rows:
        if row["status"] != "ok":
            key = (str(row["learner"]), str(row["task"]))
            counts[key] = counts.get(key, 0) + 1
    if not counts:
        return []
    out = ["", "## Not applicable", ""]
    out += [
        f"- `{learner}` does not apply to task `{task}` ({n} sessions; metrics null)"
        for (learner, task), n in sorted(counts.items())
    ]
    return out


def _task_section(r: ReportInput, task: str) -> list[str]:
    n_sessions = len({row["session_id"] for row in r.metric_rows if row["task"] == task})
    rows = [s for s in r.summary if s["task"] == task]
    out = ["", f"## Task `{task}` ({n_sessions} sessions)", ""]
    if not rows:
        return [*out, "No learner applies to this task: no metrics."]
    out += [
        "| metric | learner | n | mean ± SD | 95 % CI | IQM | Δ vs baseline | ratio "
        "| p(t) | p(W) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for metric in r.metric_names:
        for s in (s for s in rows if s["metric"] == metric):
            sd = f" ± {_num(s['sd'])}" if s["sd"] is not None else ""
            ci = (
                f"[{_num(s['ci95_low'])}, {_num(s['ci95_high'])}]"
                if s["ci95_low"] is not None
                else "-"
            )
            out.append(
                f"| {metric} | {s['learner']} | {s['n']} | {_num(s['mean'])}{sd} | {ci} | "
                f"{_num(s['iqm'])} | {_num(s['diff_mean'])} | {_num(s['ratio_baseline'])} | "
                f"{_p(s['t_p'])} | {_p(s['wilcoxon_p'])} |"
            )
    anova = {}
    for s in rows:
        if s["anova_learners"] is not None:
            anova[s["metric"]] = s
    out += ["", "Repeated-measures ANOVA across learners (subject = session):", ""]
    if not anova:
        out.append("not computed: fewer than 2 learners with complete data.")
        return out
    out += ["| metric | learners | n | F (df) | p |", "|---|---|---|---|---|"]
    for metric in r.metric_names:
        if metric in anova:
            s = anova[metric]
            df = f"({_num(s['anova_df_num'])}, {_num(s['anova_df_den'])})"
            f_text = "-" if s["anova_F"] is None else f"{_num(s['anova_F'])} {df}"
            out.append(
                f"| {metric} | {s['anova_learners']} | {s['anova_n']} | {f_text} | "
                f"{_p(s['anova_p'])} |"
            )
    return out


def _study_comparison(r: ReportInput) -> list[str]:
    if r.baseline != "none" or "map" not in r.learners:
        return []
    found = {
        (s["task"], s["metric"]): s
        for s in r.summary
        if s["learner"] == "map" and s["task"] in STUDY_RATIOS and s["ratio_baseline"] is not None
    }
    tasks = [t for t in STUDY_RATIOS if any((t, m) in found for m in STUDY_RATIOS[t])]
    if not tasks:
        return []
    out = [
        "",
        f"## Comparison with {STUDY_CITATION} (ratios none / map)",
        "",
        "| task | effort (here) | effort (study) | p(t), p(W) | interaction time (here) | "
        "interaction time (study) | p(t), p(W) |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        cells = [task]
        for metric in ("effort_l2_Nm", "interaction_time_s"):
            s = found.get((task, metric))
            cells.append(_num(None if s is None else s["ratio_baseline"]))
            cells.append(_num(STUDY_RATIOS[task][metric]))
            cells.append("-" if s is None else f"{_p(s['t_p'])}, {_p(s['wilcoxon_p'])}")
        out.append("| " + " | ".join(cells) + " |")
    return out


def _num(value: Any) -> str:
    return "-" if value is None else f"{float(value):.4g}"


def _p(value: Any) -> str:
    return "-" if value is None else f"{float(value):.2g}"
