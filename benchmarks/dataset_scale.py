"""Dataset metadata at scale: `phri dataset info`, `sql` and the first check at 10^4-10^6 sessions.

Builds, for each of ``--sizes``, a synthetic dataset with pyarrow directly in a temporary folder
(seconds even at 10^6 sessions): ``tables/sessions.parquet`` with the real `SESSIONS_SCHEMA`
(6 tasks x 6 learners, a config_json of realistic length), empty ``corrections`` and ``plans``
tables, and the format 2.0.0 manifest: ``tables/files.parquet`` listing an MCAP and a steps
table per session (random sha256, realistic sizes) and the ``dataset.json`` head. **No MCAP and
no steps file is written, not even a placeholder**: none of the timed commands opens or stats a
per-session file (that is the design; `phri dataset verify` is the full check and is not timed
here). Then the same dataset with a format 1.x ``dataset.json`` (the lists inside the JSON,
still read by this package) for the sizes up to ``--legacy-max``.

Times (best of ``--repeats``, in-process unless said):

* ``info``: `dataset_info` (what `phri dataset info` calls), and once the command itself in a
  subprocess (Python start-up and imports included);
* ``sql``: `run_query(DIR, "SELECT count(*) FROM sessions")`;
* ``check``: `open_dataset` (the first check every command makes);
* the manifest's size (``dataset.json`` + ``tables/files.parquet``);
* whether ``steps`` queries need ``tables/steps/`` partitioned: one query on a task x learner
  cell over ``--steps-files`` small steps tables, flat against Hive-style ``task=/learner=``
  folders (DuckDB then opens only the cell's files).

Prints a table, the growth exponents log10(t(10N)/t(N)) and, as its last line, the ratios to
the targets at 10^5 sessions (info <= 1 s, first check <= 2 s) and the growth exponent of
info and the first check from 10^5 to 10^6 (<= 1.1), PASS/FAIL (exit status 0 either way).

    python benchmarks/dataset_scale.py [--sizes 10000,100000,1000000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from phri_data.datasets.info import dataset_info
from phri_data.datasets.reader import open_dataset
from phri_data.datasets.sql import run_query
from phri_data.schema.sessions import SESSIONS_SCHEMA
from phri_data.store.dataset_tables import CORRECTIONS_TABLE, PLANS_TABLE, SESSIONS_TABLE
from phri_data.store.file_table import FILE_TABLE_SCHEMA, FileTable
from phri_data.store.manifest import Manifest, sha256_file
from phri_data.store.paths import FILE_TABLE, MANIFEST_NAME
from phri_data.store.tables import CORRECTIONS_SCHEMA, PLANS_SCHEMA, STEPS_SCHEMA, write_parquet

TASKS = ("cup", "table", "laptop", "human", "transport", "reach")
LEARNERS = ("none", "map", "map-onefeat", "qmdp", "gp-q", "hierarchical")
INFO_TARGET_S, CHECK_TARGET_S, GROWTH_TARGET = 1.0, 2.0, 1.1
AT = 100_000


def build(root: Path, n: int, seed: int) -> None:
    """Write the synthetic 2.0.0 dataset of ``n`` sessions at ``root`` (module docstring)."""
    rng = np.random.default_rng(seed)
    ids = pa.array([f"synthetic-{i:07d}" for i in range(n)], pa.string())
    task = [TASKS[i % len(TASKS)] for i in range(n)]
    learner = [LEARNERS[(i // len(TASKS)) % len(LEARNERS)] for i in range(n)]
    config = json.dumps({"task": "cup", "learner": "map", "seed": 0, "pad": "x" * 400})
    columns: dict[str, pa.Array] = {name: pa.nulls(n, f.type) for name, f in _fields()}
    columns.update(
        session_id=ids,
        index=pa.array(np.arange(n)),
        seed=pa.array(np.full(n, seed)),
        task=pa.array(task),
        learner=pa.array(learner),
        human=pa.array(["rational"] * n),
        config_json=pa.array([config] * n),
        duration_s=pa.array(np.full(n, 20.0)),
        n_steps=pa.array(np.full(n, 20_000)),
        source=pa.array(["synthetic"] * n),
        effort_l2_Nm=pa.array(rng.gamma(2.0, 20.0, n)),
        interaction_time_s=pa.array(rng.uniform(0, 5, n)),
        regret=pa.array(rng.uniform(0, 3, n)),
    )
    write_parquet(root / SESSIONS_TABLE, pa.table(columns, schema=SESSIONS_SCHEMA))
    write_parquet(root / CORRECTIONS_TABLE, CORRECTIONS_SCHEMA.empty_table())
    write_parquet(root / PLANS_TABLE, PLANS_SCHEMA.empty_table())
    tables = sorted([SESSIONS_TABLE, CORRECTIONS_TABLE, PLANS_TABLE])
    # sorted by path, as the writer lists them: sessions/*.mcap, tables/{c,p,s}*, tables/steps/*
    paths = pa.concat_arrays(
        [
            _join("sessions/", ids, ".mcap"),
            pa.array(tables),
            _join("tables/steps/", ids, ".parquet"),
        ]
    )
    sizes = np.concatenate(
        [
            rng.integers(8_000_000, 9_000_000, n),  # ~20 s sessions: MCAP ~8.5 MB, steps ~4.5 MB
            [(root / t).stat().st_size for t in tables],
            rng.integers(4_000_000, 5_000_000, n),
        ]
    )
    owners = pa.concat_arrays([ids, pa.nulls(len(tables), pa.string()), ids])
    digests = bytearray(rng.bytes(32 * len(paths)))
    for k, t in enumerate(tables, start=n):  # the real tables get their real sha256
        digests[32 * k : 32 * (k + 1)] = bytes.fromhex(sha256_file(root / t))
    buffers = [None, pa.py_buffer(bytes(digests))]
    file_rows = pa.table(
        {
            "session_id": owners,
            "path": paths,
            "bytes": pa.array(sizes, pa.int64()),
            "sha256": pa.FixedSizeBinaryArray.from_buffers(pa.binary(32), len(paths), buffers),
        },
        schema=FILE_TABLE_SCHEMA,
    )
    session_rows = pa.table(
        {
            "session_id": ids,
            "path": pa.nulls(n, pa.string()),
            "bytes": pa.nulls(n, pa.int64()),
            "sha256": pa.nulls(n, pa.binary(32)),
        },
        schema=FILE_TABLE_SCHEMA,
    )
    write_parquet(root / FILE_TABLE, pa.concat_tables([session_rows, file_rows]))
    listed = FileTable(*(file_rows[c].combine_chunks() for c in ("path", "bytes", "sha256")))
    manifest = Manifest(
        name="synthetic", generator={"benchmark": "dataset_scale"}, sessions=(), files=listed
    )
    head = manifest.head(
        {
            "path": FILE_TABLE,
            "sha256": sha256_file(root / FILE_TABLE),
            "bytes": (root / FILE_TABLE).stat().st_size,
        }
    )
    head["session_count"] = n
    (root / MANIFEST_NAME).write_text(json.dumps(head, sort_keys=True, indent=2) + "\n")


def to_legacy(root: Path) -> None:
    """Rewrite the dataset's manifest as format 1.5.0 (lists inside dataset.json), as the
    writers of 1.x did (sorted keys, indent 2)."""
    ds = open_dataset(root)
    obj = {
        **{k: v for k, v in json.loads((root / MANIFEST_NAME).read_text()).items()},
        "format_version": "1.5.0",
        "sessions": list(ds.manifest.sessions),
        "files": {p: {"sha256": e.sha256, "bytes": e.bytes} for p, e in ds.manifest.files.items()},
    }
    for key in ("session_count", "file_count", "file_table"):
        del obj[key]
    (root / MANIFEST_NAME).write_text(json.dumps(obj, sort_keys=True, indent=2) + "\n")
    (root / FILE_TABLE).unlink()


def _join(prefix: str, ids: pa.Array, suffix: str) -> pa.Array:
    return pc.binary_join_element_wise(prefix, ids, suffix, "")


def _fields() -> list[tuple[str, pa.Field]]:
    return [(f.name, f) for f in SESSIONS_SCHEMA]


def steps_layouts(root: Path, n_files: int, rows: int, seed: int) -> dict[str, float]:
    """Seconds of one `steps` query that selects one task x learner cell (1/36 of the
    sessions), over ``n_files`` steps tables of ``rows`` rows each (the real `STEPS_SCHEMA`):
    the flat ``tables/steps/<id>.parquet`` layout (DuckDB opens every file) against a
    Hive-style ``tables/steps/task=<t>/learner=<l>/<id>.parquet`` (it opens the cell's)."""
    rng = np.random.default_rng(seed)
    block = {
        f.name: rng.normal(size=rows * f.type.list_size)
        for f in STEPS_SCHEMA
        if pa.types.is_fixed_size_list(f.type)
    }
    out = {}
    for layout in ("flat", "hive"):
        for i in range(n_files):
            task, learner = TASKS[i % len(TASKS)], LEARNERS[(i // len(TASKS)) % len(LEARNERS)]
            sid = f"synthetic-{i:07d}"
            columns = [pa.array([sid] * rows), pa.array(np.arange(rows) * 1_000_000)]
            for f in STEPS_SCHEMA:
                if f.name in block:
                    values = pa.array(block[f.name])
                    columns.append(pa.FixedSizeListArray.from_arrays(values, f.type.list_size))
            cell = "" if layout == "flat" else f"task={task}/learner={learner}/"
            path = root / layout / cell / f"{sid}.parquet"
            path.parent.mkdir(parents=True, exist_ok=True)  # no fsync: synthetic data
            pq.write_table(pa.Table.from_arrays(columns, schema=STEPS_SCHEMA), path)
        con = duckdb.connect(":memory:")
        if layout == "flat":  # the sessions table says which sessions are in the cell
            ids = [f"synthetic-{i:07d}" for i in range(0, n_files, len(TASKS) * len(LEARNERS))]
            where = "session_id IN (" + ", ".join(f"'{x}'" for x in ids) + ")"
            source = f"read_parquet('{root / layout}/*.parquet')"
        else:
            where = "task = 'cup' AND learner = 'none'"
            source = f"read_parquet('{root / layout}/*/*/*.parquet', hive_partitioning = true)"
        sql = f"SELECT count(*), avg(t_ns) FROM {source} WHERE {where}"
        want = rows * len(range(0, n_files, len(TASKS) * len(LEARNERS)))
        assert con.sql(sql).fetchall()[0][0] == want
        out[layout] = best_time(partial(_fetch, con, sql), 3)
        con.close()
    return out


def _fetch(con: duckdb.DuckDBPyConnection, sql: str) -> object:
    return con.sql(sql).fetchall()


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """The fastest of ``repeats`` runs (s): on a machine shared with other jobs, the least
    disturbed one."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def command_time(root: Path) -> float:
    """Wall time of ``phri dataset info DIR`` in a fresh interpreter."""
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", "dataset", "info", str(root)],
        check=True,
        capture_output=True,
        env=env,
    )
    return time.perf_counter() - t0


def measure(root: Path, n: int, repeats: int) -> dict[str, float]:
    info = dataset_info(root)
    assert info.sessions == n and sum(info.tasks.values()) == n, info
    count = run_query(root, "SELECT count(*) AS n FROM sessions").column("n")[0].as_py()
    assert count == n, count
    size = sum(
        (root / p).stat().st_size for p in (MANIFEST_NAME, FILE_TABLE) if (root / p).is_file()
    )
    return {
        "info": best_time(lambda: dataset_info(root), repeats),
        "command": command_time(root),
        "sql": best_time(lambda: run_query(root, "SELECT count(*) FROM sessions"), repeats),
        "check": best_time(lambda: open_dataset(root), repeats),
        "head": (root / MANIFEST_NAME).stat().st_size,
        "manifest": size,
    }


def exponent(t: dict[int, dict[str, float]], key: str, a: int, b: int) -> float:
    return math.log10(t[b][key] / t[a][key]) / math.log10(b / a)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,100000,1000000")
    parser.add_argument("--legacy-max", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps-files", type=int, default=3600, help="0: skip the steps layouts")
    parser.add_argument("--steps-rows", type=int, default=200)
    args = parser.parse_args()
    sizes = sorted(int(s) for s in args.sizes.split(","))
    new: dict[int, dict[str, float]] = {}
    old: dict[int, dict[str, float]] = {}
    for n in sizes:
        with tempfile.TemporaryDirectory(prefix="phri-scale-") as tmp:
            root = Path(tmp) / "synthetic"
            t0 = time.perf_counter()
            build(root, n, args.seed)
            print(
                f"built {n:>9,} sessions ({2 * n:,} files listed) "
                f"in {time.perf_counter() - t0:.1f} s",
                flush=True,
            )
            new[n] = measure(root, n, args.repeats)
            if n <= args.legacy_max:
                to_legacy(root)
                old[n] = measure(root, n, args.repeats)
    cells = ("sessions", "layout", "info s", "command s", "sql s", "check s", "dataset.json")
    widths = (9, -7, 7, 9, 6, 7, 12)
    head = "  ".join(
        f"{c:<{-w}}" if w < 0 else f"{c:>{w}}" for c, w in zip(cells, widths, strict=True)
    )
    head += f"  {'manifest':>10}"
    print(head)
    for label, t in (("2.0.0", new), ("1.5.0", old)):
        for n, r in t.items():
            print(
                f"{n:>9,}  {label:<7}  {r['info']:>7.3f}  {r['command']:>9.3f}  {r['sql']:>6.3f}  "
                f"{r['check']:>7.3f}  {_mb(r['head']):>12}  {_mb(r['manifest']):>10}"
            )
    for a, b in itertools.pairwise(sizes):
        growth = ", ".join(
            f"{k} {exponent(new, k, a, b):.2f}" for k in ("info", "sql", "check", "manifest")
        )
        print(f"growth exponent {a:,} -> {b:,} (2.0.0): {growth}")
    if args.steps_files:
        with tempfile.TemporaryDirectory(prefix="phri-steps-") as tmp:
            lt = steps_layouts(Path(tmp), args.steps_files, args.steps_rows, args.seed)
        print(
            f"steps query on one task x learner cell of {args.steps_files:,} steps tables "
            f"({args.steps_rows} rows each): flat {lt['flat']:.3f} s, Hive task=/learner= "
            f"{lt['hive']:.3f} s (ratio {lt['hive'] / lt['flat']:.3f})"
        )
    if AT not in new:
        print(f"ratio n/a: --sizes must include {AT} (targets are at 10^5 sessions) FAIL")
        return
    r_info, r_check = new[AT]["info"] / INFO_TARGET_S, new[AT]["check"] / CHECK_TARGET_S
    top = max(sizes)
    rise = max(exponent(new, "info", AT, top), exponent(new, "check", AT, top)) if top > AT else 0.0
    ok = r_info <= 1.0 and r_check <= 1.0 and rise <= GROWTH_TARGET
    print(
        f"ratio info@1e5/target {r_info:.3f} (<= 1, target {INFO_TARGET_S} s), "
        f"check@1e5/target {r_check:.3f} (<= 1, target {CHECK_TARGET_S} s), "
        f"growth 1e5->{top:.0e} {rise:.2f} (<= {GROWTH_TARGET}) {'PASS' if ok else 'FAIL'}"
    )


def _mb(n: float) -> str:
    return f"{n / 1e6:.2f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"


if __name__ == "__main__":
    main()
