"""docs/tutorial.md from Python: record two short sessions, evaluate them, query the tables
with pandas and DuckDB, and save one session's Rerun view. About 20 s on 2 cores.

Usage: python examples/tutorial.py [OUT]     (default OUT: tutorial-out; rerunning replaces it)

Every step is a `phri_data.api` function, the same one the matching `phri` command runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import duckdb

from phri_data import api


def main(out: Path) -> None:
    """Write OUT/cup (dataset), OUT/cup-eval (evaluation) and OUT/cup.rrd (view)."""
    dataset, evaluation, rrd = out / "cup", out / "cup-eval", out / "cup.rrd"

    # 1. record: = phri record --task cup --learner map --sessions 2 --seed 2 --duration 3
    #    --arm impedance (3 s sessions on the stiff arm: short, and each has a correction)
    config = api.record_config(
        "cup", learner="map", sessions=2, seed=2, duration_s=3.0, arm="impedance"
    )
    recorded = api.record(config, dataset, jobs=2, overwrite=True)
    print(f"recorded {len(recorded.session_ids)} sessions into {recorded.out_dir}")

    # 2. evaluate: = phri evaluate OUT/cup --learners map,none --out OUT/cup-eval
    result = api.evaluate(dataset, "map,none", out=evaluation, overwrite=True)
    print(f"evaluated {len(result.metrics)} session x learner rows into {result.out_dir}")

    # 3. query: a table as pandas, one SQL query over the dataset, DuckDB over the evaluation
    sessions = api.dataframe(dataset, "sessions")
    print(sessions[["session_id", "n_corrections", "effort_l2_Nm", "final_regret"]].to_string())
    per_learner = api.query(
        dataset,
        "SELECT learner, count(*) AS sessions, avg(effort_l2_Nm) AS effort FROM sessions "
        "GROUP BY learner",
    )
    print(per_learner.to_pandas().to_string(index=False))
    summary = duckdb.sql(
        "SELECT learner, mean AS mean_final_regret FROM read_parquet(?) "
        "WHERE metric = 'final_regret' ORDER BY learner",
        params=[str(evaluation / "summary.parquet")],
    ).df()
    print(summary.to_string(index=False))

    # 4. view: = phri view OUT/cup --session ID --evaluation OUT/cup-eval --save OUT/cup.rrd
    view = api.view(dataset, session=recorded.session_ids[0], evaluation=evaluation, save=rrd)
    print(f"wrote {view.rrd_path}: session {view.session_id}, θ̂ of {', '.join(view.learners)}")
    print(f"open it with: rerun {view.rrd_path}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "tutorial-out"))
