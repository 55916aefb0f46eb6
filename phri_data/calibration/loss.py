"""How far simulated sessions are from real ones: one distance per task × behaviour metric.

For each task and metric m of `BEHAVIOUR_METRICS` (resolution δ_m, weight w_m), over the
sessions where the metric is defined:

* the log ratio of means, r = ln((mean_sim + δ) / (mean_real + δ)): the size of the behaviour
  (0 when the means agree; ±0.18 is ±20 %);
* the two-sample Kolmogorov–Smirnov statistic KS ∈ [0, 1] (`scipy.stats.ks_2samp`): the shape of
  its distribution over sessions, i.e. the spread across participants.

loss = mean over tasks of [Σ_m w_m (r² + KS) + realism penalty]. A metric that one side never
defines (e.g. onsets when one side never corrects) counts r² = KS = 1.

The realism penalty keeps the fit away from humans that match the sums by pushing unlike people
(`realism_penalty`): a simulated session pays for the share of its contact time at the force
limit above `FORCE_LIMIT_SHARE_MAX` and for an executed path longer than `PATH_RATIO_MAX` × the
planned one (hinges, so the loss stays continuous), weighted by `REALISM_WEIGHT`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from scipy import stats

from phri_data.calibration.behaviour import BEHAVIOUR_METRICS, BehaviourMetric

Summary = Mapping[str, float]

FORCE_LIMIT_SHARE_MAX: Final = 0.25
"""Realism: no simulated session spends more of its contact time at the force limit."""
PATH_RATIO_MAX: Final = 1.5
"""Realism: no simulated executed path is longer than this × the planned one."""
REALISM_WEIGHT: Final = 4.0
"""Weight of each realism hinge, per task: as much as effort and interaction time together."""


@dataclass(frozen=True)
class MetricDistance:
    """One task × metric: means (NaN: never defined), log ratio, KS and the weighted term."""

    task: str
    metric: str
    n_real: int
    n_sim: int
    mean_real: float
    mean_sim: float
    log_ratio: float
    ks: float
    term: float

    @property
    def ratio(self) -> float:
        """(mean_sim + δ) / (mean_real + δ)."""
        return math.exp(self.log_ratio)


def metric_distance(
    task: str, metric: BehaviourMetric, real: Sequence[Summary], sim: Sequence[Summary]
) -> MetricDistance:
    """The distance of one metric of one task (module docstring)."""
    a = _defined(real, metric.name)
    b = _defined(sim, metric.name)
    if a.size == 0 or b.size == 0:
        log_ratio = ks = 0.0 if a.size == b.size else 1.0
        return MetricDistance(
            task,
            metric.name,
            a.size,
            b.size,
            float(a.mean()) if a.size else math.nan,
            float(b.mean()) if b.size else math.nan,
            log_ratio,
            ks,
            metric.weight * (log_ratio**2 + ks),
        )
    log_ratio = math.log((float(b.mean()) + metric.delta) / (float(a.mean()) + metric.delta))
    ks = float(stats.ks_2samp(a, b).statistic)
    return MetricDistance(
        task,
        metric.name,
        a.size,
        b.size,
        float(a.mean()),
        float(b.mean()),
        log_ratio,
        ks,
        metric.weight * (log_ratio**2 + ks),
    )


def task_distances(
    real: Mapping[str, Sequence[Summary]], sim: Mapping[str, Sequence[Summary]]
) -> list[MetricDistance]:
    """Every task × metric distance, tasks in the order of `real`."""
    return [
        metric_distance(task, m, real[task], sim.get(task, ()))
        for task in real
        for m in BEHAVIOUR_METRICS
    ]


def total_loss(
    distances: Sequence[MetricDistance], sim: Mapping[str, Sequence[Summary]] | None = None
) -> float:
    """Mean over tasks of the summed weighted terms plus, given the simulated sessions, the
    realism penalty of each task."""
    tasks = {d.task for d in distances}
    penalty = sum(realism_penalty(rows) for rows in (sim or {}).values())
    return (sum(d.term for d in distances) + penalty) / max(len(tasks), 1)


def realism_penalty(sim: Sequence[Summary]) -> float:
    """REALISM_WEIGHT × [mean over sessions of max(0, f − 0.25)/0.75 + max(0, p/1.5 − 1)], f
    the share of contact at the force limit and p the path ratio (0 for realistic sessions)."""
    if not sim:
        return 0.0
    force = [
        max(0.0, float(r.get("at_force_limit_fraction", 0.0)) - FORCE_LIMIT_SHARE_MAX) for r in sim
    ]
    path = [max(0.0, float(r.get("path_ratio", 1.0)) / PATH_RATIO_MAX - 1.0) for r in sim]
    return REALISM_WEIGHT * (
        float(np.mean(force)) / (1.0 - FORCE_LIMIT_SHARE_MAX) + float(np.mean(path))
    )


def _defined(rows: Sequence[Summary], name: str) -> np.ndarray:
    values = np.array([float(r[name]) for r in rows], dtype=np.float64)
    return values[np.isfinite(values)]
