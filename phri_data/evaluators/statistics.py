"""Statistics of an evaluation (docs/metrics.md): per learner × task × metric, and across learners.

* `describe`: n, mean, SD (ddof = 1), bootstrap 95 % CI of the mean (`scipy.stats.bootstrap`,
  BCa, 9,999 resamples, generator seeded with `BOOTSTRAP_SEED`: the same data give the same
  interval), IQM (interquartile mean, `scipy.stats.trim_mean(x, 0.25)`, Agarwal et al., NeurIPS
  2021). Constant data get the degenerate CI [x, x]; fewer than 2 values no SD and no CI.
* `paired_test`: a learner against the baseline (``none``), paired by session: mean difference
  (learner − baseline), the ratio of means baseline / learner (e.g. effort none/map), paired t
  (`scipy.stats.ttest_rel`) and Wilcoxon signed-rank (`scipy.stats.wilcoxon`, two-sided,
  zero differences dropped). A test that is undefined (fewer than 2 pairs, all differences
  zero) is null.
* `rm_anova`: one-way repeated-measures ANOVA across learners (`statsmodels` ``AnovaRM``,
  subject = session) over the learners with complete data (a value on every session of the
  task); null unless at least 2 learners and 2 sessions qualify. With 2 learners F equals the
  paired t squared.

Null results are None (never NaN) so that Parquet and the report show them as missing.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray
from scipy import stats

Array = NDArray[np.float64]

BOOTSTRAP_SEED: Final = 0
N_RESAMPLES: Final = 9999
CONFIDENCE: Final = 0.95
IQM_TRIM: Final = 0.25


@dataclass(frozen=True)
class Description:
    """Summary of one sample: n, mean, sd, CI bounds and IQM (None where undefined)."""

    n: int
    mean: float | None
    sd: float | None
    ci_low: float | None
    ci_high: float | None
    iqm: float | None


@dataclass(frozen=True)
class PairedTest:
    """A learner against the baseline on the sessions both have values for."""

    n_pairs: int
    diff_mean: float | None
    ratio_baseline: float | None
    t_stat: float | None
    t_p: float | None
    wilcoxon_stat: float | None
    wilcoxon_p: float | None


@dataclass(frozen=True)
class AnovaResult:
    """Repeated-measures ANOVA across `learners` on `n_subjects` sessions."""

    learners: tuple[str, ...]
    n_subjects: int
    F: float | None
    df_num: float | None
    df_den: float | None
    p: float | None


def iqm(values: Sequence[float] | Array) -> float:
    """Interquartile mean: the mean of the middle 50 % (`scipy.stats.trim_mean(x, 0.25)`)."""
    return float(stats.trim_mean(np.asarray(values, dtype=np.float64), IQM_TRIM))


def bootstrap_ci(
    values: Sequence[float] | Array,
    *,
    seed: int = BOOTSTRAP_SEED,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[float, float] | None:
    """Bootstrap CI (BCa) of the mean of `values` (n,); None for n < 2; [x, x] if constant."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return None
    if np.ptp(x) == 0.0:
        return float(x[0]), float(x[0])
    return _bca((x,), np.mean, False, seed, n_resamples, confidence)


def paired_ratio_ci(
    baseline: Sequence[float] | Array,
    values: Sequence[float] | Array,
    *,
    seed: int = BOOTSTRAP_SEED,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[float, float] | None:
    """Bootstrap CI (BCa, pairs resampled together) of mean(baseline) / mean(values).

    `baseline` and `values` are (n,) paired samples (element i of both from one session), e.g.
    effort of ``none`` and of ``map``; the ratio is the study's effect-size form ("effort
    none/map 2.7"). None for n < 2 or a non-finite bound; [r, r] when both are constant.
    """
    b = np.asarray(baseline, dtype=np.float64)
    x = np.asarray(values, dtype=np.float64)
    if b.shape != x.shape:
        raise ValueError(f"paired samples differ in shape: {b.shape} vs {x.shape}")
    if b.size < 2 or x.mean() == 0.0:
        return None
    if np.ptp(b) == 0.0 and np.ptp(x) == 0.0:
        r = float(b[0] / x[0])
        return (r, r) if math.isfinite(r) else None

    def ratio(b_: Array, x_: Array, axis: int = -1) -> Array:
        with np.errstate(divide="ignore", invalid="ignore"):
            out: Array = b_.mean(axis=axis) / x_.mean(axis=axis)
        return out

    return _bca((b, x), ratio, True, seed, n_resamples, confidence)


def _bca(
    samples: tuple[Array, ...],
    statistic: Callable[..., Any],
    paired: bool,
    seed: int,
    n_resamples: int,
    confidence: float,
) -> tuple[float, float] | None:
    """`scipy.stats.bootstrap` BCa interval of a vectorised `statistic`; None if not finite."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.bootstrap(
            samples,
            statistic,
            paired=paired,
            n_resamples=n_resamples,
            confidence_level=confidence,
            method="BCa",
            vectorized=True,
            rng=np.random.default_rng(seed),
        )
    low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(low) and math.isfinite(high)):
        return None
    return low, high


def describe(
    values: Sequence[float] | Array,
    *,
    seed: int = BOOTSTRAP_SEED,
    n_resamples: int = N_RESAMPLES,
) -> Description:
    """n, mean, SD, bootstrap CI and IQM of `values` (n,) (see the module docstring)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return Description(0, None, None, None, None, None)
    ci = bootstrap_ci(x, seed=seed, n_resamples=n_resamples)
    return Description(
        n=int(x.size),
        mean=float(x.mean()),
        sd=float(x.std(ddof=1)) if x.size > 1 else None,
        ci_low=None if ci is None else ci[0],
        ci_high=None if ci is None else ci[1],
        iqm=iqm(x),
    )


def paired_test(values: Mapping[str, float], baseline: Mapping[str, float]) -> PairedTest:
    """Learner `values` vs `baseline` values, both keyed by session id, on their common keys."""
    keys = sorted(set(values) & set(baseline))
    x = np.array([values[k] for k in keys], dtype=np.float64)
    b = np.array([baseline[k] for k in keys], dtype=np.float64)
    n = len(keys)
    if n == 0:
        return PairedTest(0, None, None, None, None, None, None)
    ratio = _finite(b.mean() / x.mean()) if x.mean() != 0.0 else None
    diff = x - b
    t_stat = t_p = w_stat = w_p = None
    if n >= 2 and np.any(diff != 0.0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t = stats.ttest_rel(x, b)
            t_stat, t_p = _finite(t.statistic), _finite(t.pvalue)
            try:
                w = stats.wilcoxon(x, b, zero_method="wilcox", alternative="two-sided")
                w_stat, w_p = _finite(w.statistic), _finite(w.pvalue)
            except ValueError:
                w_stat = w_p = None
    return PairedTest(n, float(diff.mean()), ratio, t_stat, t_p, w_stat, w_p)


def rm_anova(
    by_learner: Mapping[str, Mapping[str, float]], sessions: Sequence[str]
) -> AnovaResult | None:
    """RM-ANOVA over the learners of `by_learner` (learner -> session -> value) that have a
    value for every one of `sessions`; None unless ≥ 2 such learners and ≥ 2 sessions."""
    complete = sorted(name for name, vals in by_learner.items() if all(s in vals for s in sessions))
    if len(complete) < 2 or len(sessions) < 2:
        return None
    import pandas as pd  # type: ignore[import-untyped]
    from statsmodels.stats.anova import AnovaRM  # type: ignore[import-untyped]

    frame = pd.DataFrame(
        {
            "session": [s for _ in complete for s in sessions],
            "learner": [name for name in complete for _ in sessions],
            "value": [float(by_learner[name][s]) for name in complete for s in sessions],
        }
    )
    values = frame["value"].to_numpy()
    if np.ptp(values) == 0.0:
        return AnovaResult(tuple(complete), len(sessions), None, None, None, None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = AnovaRM(frame, depvar="value", subject="session", within=["learner"]).fit()
    row = table.anova_table.iloc[0]
    return AnovaResult(
        learners=tuple(complete),
        n_subjects=len(sessions),
        F=_finite(row["F Value"]),
        df_num=_finite(row["Num DF"]),
        df_den=_finite(row["Den DF"]),
        p=_finite(row["Pr > F"]),
    )


def summary_rows(
    metric_rows: Sequence[Mapping[str, Any]],
    metric_names: Sequence[str],
    *,
    baseline: str = "none",
    seed: int = BOOTSTRAP_SEED,
    n_resamples: int = N_RESAMPLES,
) -> list[dict[str, Any]]:
    """summary.parquet rows of metrics.parquet rows (one per mode × task × learner × metric
    with at least one non-null value), in task, metric, learner order."""
    out: list[dict[str, Any]] = []
    modes = sorted({str(r["mode"]) for r in metric_rows})
    tasks = sorted({str(r["task"]) for r in metric_rows})
    for mode in modes:
        for task in tasks:
            rows = [r for r in metric_rows if r["mode"] == mode and r["task"] == task]
            sessions = sorted({str(r["session_id"]) for r in rows})
            learners = sorted({str(r["learner"]) for r in rows})
            for metric in metric_names:
                by_learner = {
                    name: {
                        str(r["session_id"]): float(r[metric])
                        for r in rows
                        if r["learner"] == name and r.get(metric) is not None
                    }
                    for name in learners
                }
                anova = rm_anova({k: v for k, v in by_learner.items() if v}, sessions)
                for name in learners:
                    if by_learner[name]:
                        out.append(
                            _summary_row(
                                (mode, task, name, metric),
                                by_learner,
                                baseline,
                                anova,
                                seed,
                                n_resamples,
                            )
                        )
    return out


def _summary_row(
    key: tuple[str, str, str, str],
    by_learner: Mapping[str, Mapping[str, float]],
    baseline: str,
    anova: AnovaResult | None,
    seed: int,
    n_resamples: int,
) -> dict[str, Any]:
    mode, task, name, metric = key
    vals = by_learner[name]
    d = describe([vals[s] for s in sorted(vals)], seed=seed, n_resamples=n_resamples)
    paired = None
    if name != baseline and by_learner.get(baseline):
        paired = paired_test(vals, by_learner[baseline])
    return {
        "mode": mode,
        "task": task,
        "learner": name,
        "metric": metric,
        "n": d.n,
        "mean": d.mean,
        "sd": d.sd,
        "ci95_low": d.ci_low,
        "ci95_high": d.ci_high,
        "iqm": d.iqm,
        "baseline": baseline if paired is not None else None,
        "n_pairs": None if paired is None else paired.n_pairs,
        "diff_mean": None if paired is None else paired.diff_mean,
        "ratio_baseline": None if paired is None else paired.ratio_baseline,
        "t_stat": None if paired is None else paired.t_stat,
        "t_p": None if paired is None else paired.t_p,
        "wilcoxon_stat": None if paired is None else paired.wilcoxon_stat,
        "wilcoxon_p": None if paired is None else paired.wilcoxon_p,
        "anova_learners": None if anova is None else ",".join(anova.learners),
        "anova_n": None if anova is None else anova.n_subjects,
        "anova_F": None if anova is None else anova.F,
        "anova_df_num": None if anova is None else anova.df_num,
        "anova_df_den": None if anova is None else anova.df_den,
        "anova_p": None if anova is None else anova.p,
    }


def _finite(value: Any) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None
