"""Check a simulated human against every condition of a study, fitted or held out.

For each task and study condition of the dataset's participant sessions, the simulated
participants (`participants` per task, seeds ``SeedSequence([seed, i])``) run under the
condition's own learner (the sessions' ``learner`` column: CoRL 2017 A ``none``, B ``map``; HRI
2018 A ``map``, B ``map-onefeat``) and the study's profile. Participant i meets the same draws in
every condition: the comparison between conditions is paired, as in the studies.

Reported per task:

* the mean effort and interaction time of each condition, real and simulated, and their ratio
  (target for the fitted condition: within ±`MEAN_TOLERANCE`);
* the ratio between the first two conditions (e.g. none/map), real and simulated (target for
  a held-out comparison: the simulated ratio within ±`RATIO_TOLERANCE` of the real one);
* the simulated effect's significance: a paired t-test of ln((a + δ)/(b + δ)) over the
  simulated participants (δ = the metric's resolution), and whether it goes the study's way;
* the realism of each condition's simulated sessions: the largest share of a session's contact
  time at its force limit (check ≤ `FORCE_LIMIT_SHARE_MAX`) and the longest executed / planned
  EE path (check ≤ `PATH_RATIO_MAX`), next to the longest path of the real sessions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from scipy import stats

from phri_data.calibration.behaviour import BEHAVIOUR_METRICS
from phri_data.calibration.loss import FORCE_LIMIT_SHARE_MAX, PATH_RATIO_MAX
from phri_data.calibration.sessions import RealSession, SimulationJob, simulate

CHECKED_METRICS: Final = ("effort_l2_Nm", "interaction_time_s")
MEAN_TOLERANCE: Final = 0.20
"""A fitted condition's simulated mean within ±20 % of the real one (issue target)."""
RATIO_TOLERANCE: Final = 0.30
"""A held-out ratio between conditions within ±30 % of the study's (issue target)."""
ALPHA: Final = 0.05


@dataclass(frozen=True)
class ConditionMeans:
    """One task × condition × metric: real and simulated means."""

    task: str
    condition: str
    learner: str
    metric: str
    n_real: int
    n_sim: int
    real: float
    sim: float
    fitted: bool

    @property
    def ratio(self) -> float:
        """sim / real (NaN when the real mean is 0)."""
        return self.sim / self.real if self.real else math.nan

    @property
    def passed(self) -> bool:
        return abs(self.ratio - 1.0) <= MEAN_TOLERANCE


@dataclass(frozen=True)
class ConditionRatio:
    """One task × metric: the ratio first/second condition, real and simulated, with the
    simulated effect's paired t-test on the log scale."""

    task: str
    metric: str
    conditions: tuple[str, str]
    real: float
    sim: float
    p_value: float
    held_out: bool

    @property
    def same_direction(self) -> bool:
        return (self.real > 1.0) == (self.sim > 1.0)

    @property
    def within(self) -> bool:
        return abs(self.sim / self.real - 1.0) <= RATIO_TOLERANCE if self.real else False

    @property
    def significant(self) -> bool:
        return self.p_value < ALPHA and self.same_direction


@dataclass(frozen=True)
class ConditionRealism:
    """One task × condition: the largest share of a simulated session's contact time at its
    force limit, and the longest executed / planned EE path, simulated and real (× the plan)."""

    task: str
    condition: str
    sim_force_limit_share: float
    sim_path_ratio: float
    real_path_ratio: float

    @property
    def passed(self) -> bool:
        return (
            self.sim_force_limit_share <= FORCE_LIMIT_SHARE_MAX
            and self.sim_path_ratio <= PATH_RATIO_MAX
        )


@dataclass(frozen=True)
class Validation:
    """Every check of one human against one dataset."""

    means: tuple[ConditionMeans, ...]
    ratios: tuple[ConditionRatio, ...]
    profile: str
    participants: int
    seed: int
    realism: tuple[ConditionRealism, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (for the human-parameter file)."""
        return {
            "profile": self.profile,
            "participants_per_task": self.participants,
            "seed": self.seed,
            "means": [
                {
                    "task": m.task,
                    "condition": m.condition,
                    "learner": m.learner,
                    "metric": m.metric,
                    "real": _round(m.real),
                    "sim": _round(m.sim),
                    "fitted": m.fitted,
                }
                for m in self.means
            ],
            "ratios": [
                {
                    "task": r.task,
                    "metric": r.metric,
                    "conditions": "/".join(r.conditions),
                    "real": _round(r.real),
                    "sim": _round(r.sim),
                    "p": _round(r.p_value),
                    "held_out": r.held_out,
                }
                for r in self.ratios
            ],
            "realism": [
                {
                    "task": r.task,
                    "condition": r.condition,
                    "sim_force_limit_share": _round(r.sim_force_limit_share),
                    "sim_path_ratio": _round(r.sim_path_ratio),
                    "real_path_ratio": _round(r.real_path_ratio),
                }
                for r in self.realism
            ],
        }


def validate(
    real: Sequence[RealSession],
    learners: dict[str, str],
    *,
    human: str,
    overrides: tuple[tuple[str, float], ...],
    profile: str,
    participants: int,
    seed: int,
    fitted: Sequence[str],
    executor: Any,
    progress: Callable[[int, int], None] | None = None,
    known: Mapping[SimulationJob, dict[str, Any]] | None = None,
) -> Validation:
    """Simulate every task × condition of `real` (conditions' learners in `learners`) and
    compare (module docstring); `fitted` names the conditions the human was fitted on.
    `known`: sessions already simulated (e.g. the fit's best candidate), not run again."""
    tasks = list(dict.fromkeys(s.task for s in real))
    conditions = sorted({s.condition for s in real})
    jobs = [
        SimulationJob(task, learners[c], human, overrides, profile, seed, i)
        for task in tasks
        for c in conditions
        for i in range(participants)
    ]
    done = dict(known or {})
    todo = [job for job in jobs if job not in done]
    for k, (job, row) in enumerate(zip(todo, executor.map_ordered(simulate, todo), strict=True)):
        done[job] = row
        if progress is not None:
            progress(k + 1, len(todo))
    results = iter(done[job] for job in jobs)
    sim: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for task in tasks:
        for c in conditions:
            sim[task, c] = [next(results) for _ in range(participants)]
    means: list[ConditionMeans] = []
    ratios: list[ConditionRatio] = []
    realism: list[ConditionRealism] = []
    delta = {m.name: m.delta for m in BEHAVIOUR_METRICS}
    for task in tasks:
        sessions = {c: [s for s in real if s.task == task and s.condition == c] for c in conditions}
        present = [c for c in conditions if sessions[c]]
        for c in present:
            rows = sim[task, c]
            realism.append(
                ConditionRealism(
                    task,
                    c,
                    max(float(r["at_force_limit_fraction"]) for r in rows),
                    max(float(r["path_ratio"]) for r in rows),
                    max(s.metrics["path_ratio"] for s in sessions[c]),
                )
            )
        for metric in CHECKED_METRICS:
            observed = {c: [s.metrics[metric] for s in sessions[c]] for c in present}
            for c in present:
                values = observed[c]
                means.append(
                    ConditionMeans(
                        task,
                        c,
                        learners[c],
                        metric,
                        len(values),
                        participants,
                        float(np.mean(values)),
                        float(np.mean([r[metric] for r in sim[task, c]])),
                        c in fitted,
                    )
                )
            if len(present) < 2:
                continue
            a, b = present[0], present[1]
            real_a, real_b = np.mean(observed[a]), np.mean(observed[b])
            sim_a = np.array([r[metric] for r in sim[task, a]], dtype=np.float64)
            sim_b = np.array([r[metric] for r in sim[task, b]], dtype=np.float64)
            d = delta[metric]
            logs = np.log((sim_a + d) / (sim_b + d))
            p = float(stats.ttest_1samp(logs, 0.0).pvalue) if participants > 1 else math.nan
            ratios.append(
                ConditionRatio(
                    task,
                    metric,
                    (a, b),
                    float(real_a / real_b) if real_b else math.nan,
                    float(sim_a.mean() / sim_b.mean()) if sim_b.mean() else math.nan,
                    p if math.isfinite(p) else 1.0,
                    held_out=not (a in fitted and b in fitted),
                )
            )
    return Validation(tuple(means), tuple(ratios), profile, participants, seed, tuple(realism))


def validation_lines(v: Validation) -> list[str]:
    """Markdown tables of a validation, with each target's verdict."""
    lines = [
        "| task | condition | learner | metric | real mean | sim mean | sim / real | fitted | "
        f"within ±{MEAN_TOLERANCE:.0%} |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {m.task} | {m.condition} | {m.learner} | {m.metric} | {m.real:.4g} | {m.sim:.4g} "
        f"| {m.ratio:.2f} | {'yes' if m.fitted else 'held out'} | "
        f"{'yes' if m.passed else 'NO'} |"
        for m in v.means
    ]
    if v.ratios:
        lines += [
            "",
            "| task | metric | ratio | study | sim | sim / study | within "
            f"±{RATIO_TOLERANCE:.0%} | p (paired, sim) | significant, study's way |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {r.task} | {r.metric} | {'/'.join(r.conditions)} | {r.real:.3g} | {r.sim:.3g} "
            f"| {r.sim / r.real:.2f} | {'yes' if r.within else 'NO'} | {r.p_value:.2g} | "
            f"{'yes' if r.significant else 'NO'} |"
            for r in v.ratios
        ]
    if v.realism:
        lines += [
            "",
            "| task | condition | longest path, sim / real (× plan) | largest share at the "
            f"force limit, sim | within ≤ {PATH_RATIO_MAX} × and ≤ {FORCE_LIMIT_SHARE_MAX} |",
            "|---|---|---|---|---|",
        ]
        lines += [
            f"| {r.task} | {r.condition} | {r.sim_path_ratio:.2f} / {r.real_path_ratio:.2f} | "
            f"{r.sim_force_limit_share:.2f} | {'yes' if r.passed else 'NO'} |"
            for r in v.realism
        ]
    return lines


def _round(value: float) -> float | None:
    return None if not math.isfinite(value) else float(f"{value:.6g}")
