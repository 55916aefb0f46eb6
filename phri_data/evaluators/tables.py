"""Arrow schemas of the evaluation outputs (written with the recorder's deterministic writer).

* ``metrics.parquet`` (`METRICS_SCHEMA`): one row per session × learner: `KEY_COLUMNS`
  (session_id, learner, task, mode), ``status`` (`STATUS_OK` or `STATUS_NOT_APPLICABLE`) and
  every `METRIC_COLUMNS` column under its docs/metrics.md name (null where the mode cannot report
  it honestly, or the learner does not apply); counts are int64, everything else float64.
* ``thetas.parquet`` (`THETAS_SCHEMA`): θ̂(t): session_id, learner, t_s (s; 0 after reset,
  then the end of every interaction sample), theta list<double> (F,) in the task's feature
  order (cost form).
* ``summary.parquet`` (`SUMMARY_SCHEMA`): one row per mode × task × learner × metric with at
  least one value; see `phri_data.evaluators.statistics` for every column.
"""

from __future__ import annotations

from typing import Final

import pyarrow as pa

from phri_data.metrics import KEY_COLUMNS, METRIC_COLUMNS

STATUS_OK: Final = "ok"
STATUS_NOT_APPLICABLE: Final = "not-applicable"
INT_METRICS: Final = ("n_corrections", "undo_count")

METRICS_SCHEMA: Final = pa.schema(
    [
        *[(name, pa.string()) for name in KEY_COLUMNS],
        ("status", pa.string()),
        *[(m, pa.int64() if m in INT_METRICS else pa.float64()) for m in METRIC_COLUMNS],
    ]
)

THETAS_SCHEMA: Final = pa.schema(
    [
        ("session_id", pa.string()),
        ("learner", pa.string()),
        ("t_s", pa.float64()),
        ("theta", pa.list_(pa.float64())),
    ]
)

_F64: Final = pa.float64()
SUMMARY_SCHEMA: Final = pa.schema(
    [
        ("mode", pa.string()),
        ("task", pa.string()),
        ("learner", pa.string()),
        ("metric", pa.string()),
        ("n", pa.int64()),
        ("mean", _F64),
        ("sd", _F64),
        ("ci95_low", _F64),
        ("ci95_high", _F64),
        ("iqm", _F64),
        ("baseline", pa.string()),
        ("n_pairs", pa.int64()),
        ("diff_mean", _F64),
        ("ratio_baseline", _F64),
        ("t_stat", _F64),
        ("t_p", _F64),
        ("wilcoxon_stat", _F64),
        ("wilcoxon_p", _F64),
        ("anova_learners", pa.string()),
        ("anova_n", pa.int64()),
        ("anova_F", _F64),
        ("anova_df_num", _F64),
        ("anova_df_den", _F64),
        ("anova_p", _F64),
    ]
)
