"""Scale query: "mean effort per learner and task" over 10,000 sessions and 10^7 steps rows.

Builds a synthetic dataset with pyarrow directly in a temporary folder: ``tables/sessions.parquet``
with ``--sessions`` rows (the real `SESSIONS_SCHEMA`, 6 tasks x 6 learners) and a steps table of
``--steps`` rows in the real `STEPS_SCHEMA` (1 kHz samples, 41 float64 per row), written as
``--files`` Parquet files of equal size (fewer, larger files than one per session, so that the
data is written in seconds; the query below does not read them either way), plus a
``dataset.json`` listing and hashing every file.

Times, median of ``--repeats``:

* the query through `phri dataset sql`'s machinery (`phri_data.datasets.sql.run_query`: the
  integrity check of the manifest and the sessions table, the DuckDB views, the read-only SELECT),
  which is answered from the per-session effort column of ``sessions.parquet``;
* a pyarrow full scan of the steps table (every column of every steps file), the least any
  answer computed from the joint data would cost.

Prints both times and their ratio (target <= 0.05; PASS/FAIL, exit status 0 either way).

    python benchmarks/query.py [--sessions 10000] [--steps 10000000] [--files 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.dataset as pds

from phri_data.datasets.sql import EFFORT_PER_LEARNER_AND_TASK, run_query
from phri_data.schema.sessions import SESSIONS_SCHEMA
from phri_data.store.manifest import write_manifest
from phri_data.store.tables import STEPS_SCHEMA, write_parquet

TARGET_RATIO = 0.05
TASKS = ("cup", "table", "laptop", "human", "transport", "reach")
LEARNERS = ("none", "map", "map-onefeat", "qmdp", "gp-q", "hierarchical")


def build(root: Path, n_sessions: int, n_steps: int, n_files: int, seed: int) -> list[str]:
    """Write the synthetic dataset; returns its session ids."""
    rng = np.random.default_rng(seed)
    ids = [f"synthetic-{i:06d}" for i in range(n_sessions)]
    sessions = {name: [None] * n_sessions for name in SESSIONS_SCHEMA.names}
    sessions.update(
        session_id=ids,
        index=list(range(n_sessions)),
        seed=[seed] * n_sessions,
        task=[TASKS[i % len(TASKS)] for i in range(n_sessions)],
        learner=[LEARNERS[(i // len(TASKS)) % len(LEARNERS)] for i in range(n_sessions)],
        human=["rational"] * n_sessions,
        duration_s=[n_steps / n_sessions / 1000.0] * n_sessions,
        n_steps=[n_steps // n_sessions] * n_sessions,
        source=["synthetic"] * n_sessions,
        effort_l2_Nm=rng.gamma(2.0, 20.0, n_sessions).tolist(),
        interaction_time_s=rng.uniform(0, 5, n_sessions).tolist(),
        regret=rng.uniform(0, 3, n_sessions).tolist(),
    )
    write_parquet(root / "tables" / "sessions.parquet", pa.table(sessions, schema=SESSIONS_SCHEMA))
    rows = n_steps // n_files
    per_session = max(1, n_steps // n_sessions)
    base = {  # one block of smooth joint motion + noisy torques, shifted per file
        f.name: rng.normal(size=(rows, f.type.list_size))
        for f in STEPS_SCHEMA
        if pa.types.is_fixed_size_list(f.type)
    }
    id_array = pa.array(ids, pa.string())
    for k in range(n_files):
        row = np.arange(rows, dtype=np.int64) + k * rows
        columns: list[pa.Array] = [
            id_array.take(pa.array(np.minimum(row // per_session, n_sessions - 1))),
            pa.array(row % per_session * 1_000_000),
        ]
        for f in STEPS_SCHEMA:
            if f.name in base:
                flat = (base[f.name] + 0.001 * k).reshape(-1)
                columns.append(pa.FixedSizeListArray.from_arrays(pa.array(flat), f.type.list_size))
        table = pa.Table.from_arrays(columns, schema=STEPS_SCHEMA)
        write_parquet(root / "tables" / "steps" / f"part-{k:04d}.parquet", table)
    write_manifest(root, name="synthetic", generator={"benchmark": "query"}, sessions=ids)
    return ids


def median_time(fn: object, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=10_000_000)
    parser.add_argument("--files", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="phri-query-") as tmp:
        root = Path(tmp) / "synthetic"
        t0 = time.perf_counter()
        build(root, args.sessions, args.steps, args.files, args.seed)
        size = sum(p.stat().st_size for p in root.rglob("*.parquet")) / 1e6
        print(
            f"built {args.sessions} sessions, {args.steps:,} steps rows in {args.files} files "
            f"({size:.0f} MB) in {time.perf_counter() - t0:.1f} s"
        )
        result = run_query(root, EFFORT_PER_LEARNER_AND_TASK)
        assert result.num_rows == len(TASKS) * len(LEARNERS), result.num_rows
        sql_s = median_time(lambda: run_query(root, EFFORT_PER_LEARNER_AND_TASK), args.repeats)
        steps = pds.dataset(root / "tables" / "steps", format="parquet")
        scanned: list[int] = []
        scan_s = median_time(lambda: scanned.append(steps.to_table().num_rows), args.repeats)
        assert scanned[-1] == args.steps // args.files * args.files
    ratio = sql_s / scan_s
    print(f"phri dataset sql (mean effort per learner and task): {sql_s * 1e3:.1f} ms")
    print(f"pyarrow full scan of the steps table:               {scan_s * 1e3:.1f} ms")
    verdict = "PASS" if ratio <= TARGET_RATIO else "FAIL"
    print(f"ratio {ratio:.4f} (target <= {TARGET_RATIO}) {verdict}")


if __name__ == "__main__":
    main()
