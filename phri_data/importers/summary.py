"""The CoRL 2017 table of an imported dataset: effort, interaction time and cost per task for
methods A (impedance only) and B (online learning), next to the paper's ratios (`phri demo`).

Read through the dataset's read-only DuckDB view ``sessions`` (`phri_data.datasets.sql`;
metric columns of docs/metrics.md; the method is the study's letter in
``human_params_json``). Reference sessions (the optimal demonstrations) give the ``optimal``
line's cost. The study's ratios A/B are `phri_data.evaluators.reference`'s.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

from phri_data.datasets.sql import aligned_lines, run_query
from phri_data.evaluators.reference import STUDY_CITATION, STUDY_RATIOS

CORL_TASKS: Final = ("cup", "table", "laptop")
CORL_FOLDER: Final = "iact_corl2017"
SHARED_ENV: Final = "PHRI_SHARED_DATASETS"
"""Environment variable naming the folder that holds ``iact_corl2017/`` (as in the tests)."""

_SQL: Final = """
SELECT task, coalesce(json_extract_string(human_params_json, '$.method'), learner) AS method,
       count(*) AS n,
       round(avg(effort_l2_Nm), 1) AS effort_Nm,
       round(avg(effort_abs_Nm), 1) AS effort_abs_Nm,
       round(avg(interaction_time_s), 2) AS interaction_s,
       round(avg(task_cost), 2) AS task_cost
FROM sessions
WHERE task IN ('cup', 'table', 'laptop')
GROUP BY task, method
ORDER BY list_position(['cup', 'table', 'laptop'], any_value(task)), method
"""


def default_corl_folder(cwd: Path | None = None) -> Path:
    """Where `phri demo` looks for the CoRL 2017 logs: ``$PHRI_SHARED_DATASETS/iact_corl2017``,
    else ``../shared/datasets/iact_corl2017`` next to the current directory."""
    shared = os.environ.get(SHARED_ENV)
    base = Path(shared) if shared else (cwd or Path.cwd()).resolve().parent / "shared" / "datasets"
    return base / CORL_FOLDER


def corl_table(dataset_dir: Path) -> str:
    """The per-task table (text) with the A/B ratios here and in the paper."""
    result = run_query(dataset_dir, _SQL)
    names = result.column_names
    rows = [tuple(r.values()) for r in result.to_pylist()]
    lines = aligned_lines([names, *rows], right=True)
    means = {(r[0], r[1]): r for r in rows}
    lines += ["", f"ratio A / B (here vs {STUDY_CITATION}):"]
    for task in CORL_TASKS:
        a, b = means.get((task, "A")), means.get((task, "B"))
        if a is None or b is None or not b[3] or not b[5]:
            continue
        ref = STUDY_RATIOS[task]
        lines.append(
            f"  {task:<7} effort {a[3] / b[3]:.2f} (paper {ref['effort_l2_Nm']}), "
            f"interaction time {a[5] / b[5]:.2f} (paper {ref['interaction_time_s']})"
        )
    return "\n".join(lines)
