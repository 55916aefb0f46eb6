"""Scientific check: the direction of the CoRL 2017 objective results, reproduced in simulation.

Bajcsy, Losey, O'Malley, Dragan, "Learning Robot Objectives from Physical Human Interaction",
CoRL 2017: with online learning (condition B, learner ``map``) participants spent less effort
and less interaction time than with impedance control only (condition A, ``none``), on the cup,
table and laptop tasks (effort none/map 2.7, 3.0, 4.8; interaction time 2.3, 2.2, 4.5).

`run_scientific_check` records `PARTICIPANTS` simulated participants per task (the `HUMAN`
``corl2017`` human, fitted to the study's condition-A participants by ``phri calibrate``,
participant parameters varied per session, ``learner none``, the study robot's ``corl2017``
profile) with `record_dataset`, then evaluates ``map`` and ``none`` closed-loop on those
participants (same seeds: paired).

**Effect size and criterion.** Participants differ in scale by orders of magnitude (one pushes
for 10 s, another for 1 s), so the effect is measured per participant as the ratio
r_i = (none_i + δ) / (map_i + δ), δ = `RESOLUTION[metric]` (one interaction sample, so that a
participant who never corrects under ``map`` gives a finite ratio). The effect size is the
geometric mean ratio exp(mean ln r_i) with its 95 % CI from the t distribution of ln r_i (a
paired t-test on the log scale). A task × metric passes when that CI lies above 1: ``map`` lower
than ``none``. This is the study's claim (a direction; the sizes are printed next to the study's
means, `STUDY_MEANS`). On the log scale one participant whom learning did not help weighs as
much as one it helped, instead of outweighing ten (as a difference of means or a Wilcoxon test
on differences does: both sat on a knife edge at n = 10 for table regret). The check also fails
when ``map`` does not move the task weight toward θ*: the mean final weight over the
participants must reach `LEARNED_FRACTION` of θ*_task.

Reported next to it, for reading: the ratio of means none/map (the study's form) with its paired
bootstrap BCa 95 % CI, the pairs ``map`` won, and the paired t and Wilcoxon p-values.
`benchmarks/scientific_check.py` runs the check over 5 disjoint seed blocks and prints its pass
rate and the smallest CI bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from scipy import stats

from phri_data.evaluators.reference import STUDY_CITATION, STUDY_MEANS, STUDY_RATIOS
from phri_data.evaluators.statistics import CONFIDENCE, paired_ratio_ci, paired_test

TASKS: Final = ("cup", "table", "laptop")
METRICS: Final = ("effort_l2_Nm", "interaction_time_s", "regret")
PARTICIPANTS: Final = 10
SEED: Final = 0
HUMAN: Final = "corl2017"
"""The simulated human: the rational human fitted to the CoRL 2017 condition-A participants."""
LEARNED_FRACTION: Final = 0.5
"""``map`` must learn at least this fraction of θ*_task on average (mean final weight)."""

RESOLUTION: Final[Mapping[str, float]] = {
    "effort_l2_Nm": 1.0,
    "interaction_time_s": 0.1,
    "regret": 0.01,
}
"""δ per metric, in its unit: effort 1 N·m (one interaction sample at the smallest joint
threshold, the wrist's 1 N·m), interaction time 0.1 s (one 10 Hz sample), regret 0.01 (below
every ``map`` regret seen over seed blocks 0–4, ≥ 0.08; it only keeps a zero finite)."""


@dataclass(frozen=True)
class MetricCheck:
    """One task × metric: means, effect sizes with 95 % CIs, p-values and the verdict.

    ``gm_ratio`` is the geometric mean of (none + δ) / (map + δ) over participants and
    ``gm_ci`` its 95 % t-interval (the criterion); ``ratio``/``ratio_ci`` the ratio of means
    none/map and its paired bootstrap CI; ``wins`` the pairs where ``map`` was lower.
    """

    task: str
    metric: str
    n_pairs: int
    mean_none: float
    mean_map: float
    gm_ratio: float | None
    gm_ci: tuple[float, float] | None
    ratio: float | None
    ratio_ci: tuple[float, float] | None
    wins: int
    t_p: float | None
    wilcoxon_p: float | None

    @property
    def passed(self) -> bool:
        """The 95 % CI of the geometric mean ratio none/map lies above 1."""
        return self.gm_ci is not None and self.gm_ci[0] > 1.0


@dataclass(frozen=True)
class LearnedWeight:
    """What ``map`` learned in closed loop on one task: the task weight θ*_task the simulated
    participants want and the mean over them of the final estimate θ̂_task (the task's second
    weight; the first, efficiency, is fixed)."""

    task: str
    theta_star: float
    mean_final: float
    n: int

    @property
    def passed(self) -> bool:
        """The mean final weight reaches `LEARNED_FRACTION` of θ*."""
        return self.mean_final >= LEARNED_FRACTION * self.theta_star


@dataclass(frozen=True)
class ScientificCheck:
    """All task × metric checks of one run, the weights ``map`` learned, and where its files
    are. The learned weights are reported, not checked."""

    checks: tuple[MetricCheck, ...]
    dataset_dir: Path
    evaluation_dir: Path
    participants: int = PARTICIPANTS
    seed: int = SEED
    learned: tuple[LearnedWeight, ...] = ()
    human: str = HUMAN

    @property
    def passed(self) -> bool:
        """Every task × metric check and every learned-weight check passed."""
        return (
            bool(self.checks)
            and all(c.passed for c in self.checks)
            and all(w.passed for w in self.learned)
        )

    @property
    def weakest(self) -> MetricCheck | None:
        """The check whose CI lower bound is closest to (or furthest below) 1."""
        return min(
            self.checks, key=lambda c: -math.inf if c.gm_ci is None else c.gm_ci[0], default=None
        )

    def failures(self) -> list[MetricCheck | LearnedWeight]:
        """The checks that did not pass."""
        failed: list[MetricCheck | LearnedWeight] = [c for c in self.checks if not c.passed]
        return failed + [w for w in self.learned if not w.passed]

    def text(self) -> str:
        """Markdown: effect sizes with CIs per task × metric, the study's ratio, the verdict."""
        lines = [
            f"# Scientific check: map vs none, closed-loop ({STUDY_CITATION})",
            "",
            f"{self.participants} simulated participants per task ({self.human}, varied, seed "
            f"{self.seed}; study profile), paired. Effect size: geometric mean over "
            "participants of (none + δ)/(map + δ) with its 95 % CI; pass = CI above 1. Also "
            "shown: the study's means in brackets, the ratio of means none/map (the study's "
            "form) with its paired bootstrap 95 % CI, the pairs map won, and paired t / "
            "Wilcoxon p.",
            "",
            "| task | metric | n | mean none (study) | mean map (study) | geo. ratio [95 % CI] "
            "| ratio of means [95 % CI] | study | map won | p(t) | p(W) | pass |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for c in self.checks:
            study = STUDY_RATIOS.get(c.task, {}).get(c.metric)
            means = STUDY_MEANS.get(c.task, {})
            s_none = means.get("none", {}).get(c.metric)
            s_map = means.get("map", {}).get(c.metric)
            lines.append(
                f"| {c.task} | {c.metric} | {c.n_pairs} "
                f"| {c.mean_none:.4g} ({_fmt(s_none, '.4g')}) "
                f"| {c.mean_map:.4g} ({_fmt(s_map, '.4g')}) "
                f"| {_with_ci(c.gm_ratio, c.gm_ci)} | {_with_ci(c.ratio, c.ratio_ci)} "
                f"| {_fmt(study, '.2g')} | {c.wins}/{c.n_pairs} | {_fmt(c.t_p, '.2g')} "
                f"| {_fmt(c.wilcoxon_p, '.2g')} | {'yes' if c.passed else 'NO'} |"
            )
        weakest = self.weakest
        if weakest is not None:
            bound = "none" if weakest.gm_ci is None else f"{weakest.gm_ci[0]:.3g}"
            lines += ["", f"weakest: {weakest.task} {weakest.metric}, CI lower bound {bound}"]
        if self.learned:
            lines += [
                "",
                "Weights map learned (mean final task weight over the participants; pass: at "
                f"least {LEARNED_FRACTION:g} θ*):",
                "",
                "| task | θ* | learned | learned / θ* | pass |",
                "|---|---|---|---|---|",
            ]
            lines += [
                f"| {w.task} | {w.theta_star:g} | {w.mean_final:.3g} | "
                f"{w.mean_final / w.theta_star:.2f} | {'yes' if w.passed else 'NO'} |"
                for w in self.learned
            ]
        lines += ["", f"verdict: {'PASS' if self.passed else 'FAIL'}"]
        return "\n".join(lines) + "\n"


def run_scientific_check(
    work_dir: str | Path,
    *,
    participants: int = PARTICIPANTS,
    seed: int = SEED,
    jobs: int = 2,
    tasks: Sequence[str] = TASKS,
    progress: Callable[[int, int], None] | None = None,
) -> ScientificCheck:
    """Record `participants` ``none`` sessions per task into ``work_dir/dataset``, evaluate
    ``map`` and ``none`` closed-loop into ``work_dir/evaluation`` and check them (module
    docstring); also writes ``work_dir/scientific_check.md``. `work_dir` must be new or empty."""
    from phri_data.evaluators.evaluate import evaluate
    from phri_data.recorders.config import RecordConfig
    from phri_data.recorders.record import record_dataset
    from phri_data.store.atomic import atomic_write_bytes

    root = Path(work_dir)
    dataset_dir, eval_dir = root / "dataset", root / "evaluation"
    configs = [
        RecordConfig(task=t, learner="none", human=HUMAN, sessions=participants, seed=seed)
        for t in tasks
    ]
    record_dataset(configs, dataset_dir, jobs=jobs, name="scientific-check")
    result = evaluate(
        dataset_dir, ["map", "none"], "closed-loop", eval_dir, jobs=jobs, progress=progress
    )
    check = ScientificCheck(
        checks=tuple(
            check_metric(result.metrics, task, metric) for task in tasks for metric in METRICS
        ),
        dataset_dir=dataset_dir,
        evaluation_dir=eval_dir,
        participants=participants,
        seed=seed,
        learned=learned_weights(eval_dir, result.metrics, tasks),
    )
    atomic_write_bytes(root / "scientific_check.md", check.text().encode("utf-8"))
    return check


def learned_weights(
    eval_dir: Path, metric_rows: Sequence[Mapping[str, Any]], tasks: Sequence[str]
) -> tuple[LearnedWeight, ...]:
    """Per task: θ*_task and the mean final θ̂_task of ``map`` (from ``thetas.parquet``)."""
    import pyarrow.parquet as pq

    from phri_data.evaluators.outputs import THETAS_FILE
    from phri_data.tasks import TASKS

    task_of = {str(r["session_id"]): str(r["task"]) for r in metric_rows}
    final: dict[str, tuple[float, float]] = {}
    for r in pq.read_table(eval_dir / THETAS_FILE).to_pylist():
        if r["learner"] == "map" and r["t_s"] >= final.get(r["session_id"], (-1.0, 0.0))[0]:
            final[r["session_id"]] = (r["t_s"], float(r["theta"][1]))
    out = []
    for task in tasks:
        values = [v for sid, (_, v) in final.items() if task_of.get(sid) == task]
        if values:
            star = float(TASKS.get(task).theta_star[1])
            out.append(LearnedWeight(task, star, float(np.mean(values)), len(values)))
    return tuple(out)


def check_metric(metric_rows: Sequence[Mapping[str, Any]], task: str, metric: str) -> MetricCheck:
    """The check of one task × metric from metrics.parquet rows (``none`` and ``map``)."""
    by_learner: dict[str, dict[str, float]] = {"none": {}, "map": {}}
    for row in metric_rows:
        value = row.get(metric)
        if row["task"] == task and row["learner"] in by_learner and value is not None:
            by_learner[str(row["learner"])][str(row["session_id"])] = float(value)
    keys = sorted(set(by_learner["none"]) & set(by_learner["map"]))
    none = np.array([by_learner["none"][k] for k in keys], dtype=np.float64)
    learned = np.array([by_learner["map"][k] for k in keys], dtype=np.float64)
    if not keys:
        nan = float("nan")
        return MetricCheck(task, metric, 0, nan, nan, None, None, None, None, 0, None, None)
    paired = paired_test(by_learner["map"], by_learner["none"])
    gm, gm_ci = geometric_mean_ratio(none, learned, RESOLUTION[metric])
    return MetricCheck(
        task=task,
        metric=metric,
        n_pairs=len(keys),
        mean_none=float(none.mean()),
        mean_map=float(learned.mean()),
        gm_ratio=gm,
        gm_ci=gm_ci,
        ratio=paired.ratio_baseline,
        ratio_ci=paired_ratio_ci(none, learned),
        wins=int(np.sum(learned < none)),
        t_p=paired.t_p,
        wilcoxon_p=paired.wilcoxon_p,
    )


def geometric_mean_ratio(
    baseline: np.ndarray[Any, np.dtype[np.float64]],
    values: np.ndarray[Any, np.dtype[np.float64]],
    delta: float,
    confidence: float = CONFIDENCE,
) -> tuple[float | None, tuple[float, float] | None]:
    """exp(mean ln((baseline + δ)/(values + δ))) over pairs (n,), and its t-interval.

    None where a shifted value is not positive (the log is undefined); no interval for n < 2.
    """
    b, x = baseline + delta, values + delta
    if b.size == 0 or np.any(b <= 0.0) or np.any(x <= 0.0):
        return None, None
    logs = np.log(b) - np.log(x)
    centre = float(np.exp(logs.mean()))
    if logs.size < 2:
        return centre, None
    half = float(stats.t.ppf(0.5 + confidence / 2, logs.size - 1)) * float(
        logs.std(ddof=1) / math.sqrt(logs.size)
    )
    return centre, (float(np.exp(logs.mean() - half)), float(np.exp(logs.mean() + half)))


def _with_ci(value: float | None, ci: tuple[float, float] | None) -> str:
    if value is None:
        return "-"
    if ci is None:
        return f"{value:.3g}"
    return f"{value:.3g} [{ci[0]:.3g}, {ci[1]:.3g}]"


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)
