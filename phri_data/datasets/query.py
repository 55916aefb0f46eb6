"""Ready-made summaries of a dataset, through the read-only views of `phri_data.datasets.sql`."""

from __future__ import annotations

from pathlib import Path

from phri_data.datasets.sql import aligned_lines, run_query

EFFORT_BY_TASK_SQL = """
SELECT task, learner, count(*) AS n,
       round(avg(effort_l2_Nm), 1) AS effort_Nm,
       round(avg(interaction_time_s), 2) AS interaction_s,
       round(avg(regret), 3) AS regret,
       round(avg(theta_final[2]), 2) AS task_weight,
       round(any_value(theta_star[2]), 2) AS true_weight
FROM sessions
GROUP BY task, learner
ORDER BY task, learner
"""


def summarize_effort(dataset_dir: Path) -> str:
    """Mean effort, interaction time, regret and learned weight per task × learner, as text."""
    table = run_query(dataset_dir, EFFORT_BY_TASK_SQL)
    rows = [list(r.values()) for r in table.to_pylist()]
    return "\n".join(aligned_lines([table.column_names, *rows], right=True))
