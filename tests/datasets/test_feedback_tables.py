"""The feedback tables (format 2.1.0): rows from records and back, DuckDB reads them, a dataset
without feedback has none (and reads as empty), and `phri dataset repair` rebuilds them from the
session MCAP's feedback topics, after which verify, the reader and `phri dataset sql` agree."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import duckdb
import numpy as np
import pytest

from phri_data.datasets.info import dataset_info, info_lines
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.datasets.reader import open_dataset
from phri_data.datasets.sql import run_query
from phri_data.datasets.subset import Part, write_subset
from phri_data.errors import DatasetError
from phri_data.faults import FAULT_ENV, FAULT_LOG_ENV, Stage
from phri_data.recorders.config import RecordConfig, session_config_from_dict
from phri_data.recorders.record import record_dataset
from phri_data.recorders.setup import build_session
from phri_data.recorders.sink import write_feedback
from phri_data.schema.feedback import (
    ComparisonRecord,
    DemonstrationRecord,
    EStopRecord,
    Feedback,
    feedback_time_ns,
)
from phri_data.store.feedback_tables import (
    FEEDBACK_TABLES,
    extend_rows,
    feedback_rows,
    read_feedback_table,
    write_feedback_tables,
)
from phri_data.store.manifest import read_manifest, write_manifest
from phri_data.store.mcapfile.decode import decode_session

MakeFeedback = Callable[..., list[Feedback]]
FEEDBACK_RELS = [t.rel for t in FEEDBACK_TABLES.values()]


def same(a: Feedback, b: Feedback) -> bool:
    """Equal records: same type, scalars, and arrays of the same dtype, shape and values."""
    if type(a) is not type(b):
        return False
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(y, np.ndarray):
            if not (x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y)):
                return False
        elif x != y:
            return False
    return True


def test_rows_round_trip_and_duckdb_reads_them(tmp_path: Path, make_feedback: MakeFeedback) -> None:
    first, second = make_feedback(seed=1), make_feedback(seed=2)[2:]  # s1: comparisons only
    rows = feedback_rows("s0", first)
    extend_rows(rows, feedback_rows("s1", second))
    assert write_feedback_tables(tmp_path, rows) == FEEDBACK_RELS
    for kind, spec in FEEDBACK_TABLES.items():
        back = read_feedback_table(tmp_path / spec.rel, kind)
        want = [("s0", r) for r in first] + [("s1", r) for r in second]
        want = [(sid, r) for sid, r in want if isinstance(r, spec.record)]
        assert [sid for sid, _ in back] == [sid for sid, _ in want]
        assert all(same(got, rec) for (_, got), (_, rec) in zip(back, want, strict=True))
    comparisons = tmp_path / FEEDBACK_TABLES["comparison"].rel
    got = duckdb.sql(
        "SELECT session_id, index, chosen, len(waypoints_a_rad) AS w_a, phi_b[1] AS phi_b0 "
        f"FROM read_parquet('{comparisons}') ORDER BY session_id, index"
    ).fetchall()
    picked = [(sid, r) for sid, recs in (("s0", first), ("s1", second)) for r in recs]
    want_rows = [
        (sid, r.index, r.chosen, len(r.waypoints_a_rad), float(r.phi_b[0]))
        for sid, r in picked
        if isinstance(r, ComparisonRecord)
    ]
    assert got == want_rows and len(got) == 4


def test_no_feedback_writes_no_table_and_reads_as_empty(tmp_path: Path) -> None:
    assert write_feedback_tables(tmp_path, {"estop": []}) == []
    assert not (tmp_path / "tables").exists()
    assert read_feedback_table(tmp_path / FEEDBACK_TABLES["estop"].rel, "estop") == []


def with_feedback(src: Path, dst: Path, feedback: list[Feedback]) -> None:
    """``dst``: the recorded session ``src`` written again by its own session setup (steps,
    plans, θ̂, events; no hand stream) with ``feedback`` added, as a protocol would write it."""
    decoded = decode_session(src)
    setup = build_session(session_config_from_dict(decoded.config))
    with setup.open_writer(dst) as w:
        steps = decoded.steps
        for lo in range(0, len(steps), 1000):
            w.write_steps(dataclasses.replace(steps, **_rows(steps, lo, lo + 1000)))
        for plan in decoded.plans:
            w.write_plan(plan)
        for theta in decoded.thetas:
            w.write_theta(theta)
        for event in decoded.events:
            w.write_event(event)
        for rec in sorted(feedback, key=feedback_time_ns):
            write_feedback(w, rec)


def _rows(block: object, lo: int, hi: int) -> dict[str, np.ndarray]:
    return {f.name: getattr(block, f.name)[lo:hi] for f in dataclasses.fields(block)}  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def repaired(
    small: Path, tmp_path_factory: pytest.TempPathFactory, make_feedback: MakeFeedback
) -> tuple[Path, str, list[Feedback]]:
    """The small dataset whose first session's MCAP gained feedback, then repaired."""
    root = tmp_path_factory.mktemp("fb") / "ds"
    shutil.copytree(small, root)
    sid = read_manifest(root).sessions[0]
    mcap = root / "sessions" / f"{sid}.mcap"
    feedback = make_feedback(seed=5)
    with_feedback(mcap, root / "new.mcap", feedback)
    (root / "new.mcap").replace(mcap)
    report = repair_dataset(root)
    assert not report.unfixed, report.unfixed
    return root, sid, feedback


def test_repair_rebuilds_the_tables_from_the_mcap(
    repaired: tuple[Path, str, list[Feedback]],
) -> None:
    root, sid, feedback = repaired
    files = read_manifest(root).files
    assert all(rel in files for rel in FEEDBACK_RELS)
    report = verify_dataset(root)
    assert report.ok, report.problems
    ds = open_dataset(root)
    back = ds.feedback(sid)
    assert len(back) == len(feedback)
    assert all(
        same(a, b) for a, b in zip(back, sorted(feedback, key=feedback_time_ns), strict=True)
    )
    other = ds.manifest.sessions[1]
    assert ds.feedback(other) == []
    assert ds.feedback_table("estops").num_rows == 1


def test_sql_views_of_the_feedback_tables(
    repaired: tuple[Path, str, list[Feedback]], small: Path
) -> None:
    root, sid, _ = repaired
    got = run_query(root, "SELECT session_id, reason FROM estops").to_pylist()
    assert got == [{"session_id": sid, "reason": "keep-out"}]
    query = "SELECT count(*) AS n FROM comparisons JOIN sessions USING (session_id)"
    assert run_query(root, query).to_pylist() == [{"n": 2}]
    empty = run_query(small, "SELECT * FROM comparisons")  # a dataset without feedback
    assert empty.num_rows == 0 and "phi_a" in empty.column_names


def test_verify_finds_a_table_out_of_step_with_the_mcap(
    repaired: tuple[Path, str, list[Feedback]], tmp_path: Path
) -> None:
    root, _, _ = repaired
    copy = tmp_path / "ds"
    shutil.copytree(root, copy)
    (copy / FEEDBACK_TABLES["estop"].rel).unlink()
    problems = [str(p) for p in verify_dataset(copy).problems]
    assert "tables/estops.parquet: listed in dataset.json but missing" in problems
    report = repair_dataset(copy)
    assert not report.unfixed and verify_dataset(copy).ok
    assert open_dataset(copy).feedback_table("estops").num_rows == 1


def test_a_dataset_without_feedback_has_no_feedback_table(small: Path) -> None:
    assert not any(rel in read_manifest(small).files for rel in FEEDBACK_RELS)
    assert not any((small / rel).exists() for rel in FEEDBACK_RELS)
    ds = open_dataset(small)
    assert ds.feedback_table("comparisons").num_rows == 0
    with pytest.raises(DatasetError, match="no feedback table 'votes'"):
        ds.feedback_table("votes")


def test_a_subset_keeps_the_feedback_of_its_sessions_only(
    repaired: tuple[Path, str, list[Feedback]], tmp_path: Path
) -> None:
    root, sid, feedback = repaired
    ds = open_dataset(root)
    other = ds.manifest.sessions[1]
    with_fb = write_subset([Part(ds, (sid,))], tmp_path / "a", name="a", generator={})
    without = write_subset([Part(ds, (other,))], tmp_path / "b", name="b", generator={})
    assert verify_dataset(with_fb).ok and verify_dataset(without).ok
    assert len(open_dataset(with_fb).feedback(sid)) == len(feedback)
    assert not any((without / rel).exists() for rel in FEEDBACK_RELS)
    assert not any(rel in read_manifest(without).files for rel in FEEDBACK_RELS)


def _phri(*args: str | Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    full = {k: v for k, v in os.environ.items() if k not in (FAULT_ENV, FAULT_LOG_ENV)}
    return subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**full, "RERUN_ANALYTICS": "0", **env},
        check=False,
    )


@pytest.fixture(scope="module")
def lost_table(
    repaired: tuple[Path, str, list[Feedback]], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, list[str]]:
    """A copy of the repaired dataset without its comparisons table, and the stages
    (``<stage> <path>`` lines) an uninterrupted repair of it passes."""
    damaged = tmp_path_factory.mktemp("lost") / "ds"
    shutil.copytree(repaired[0], damaged)
    (damaged / FEEDBACK_TABLES["comparison"].rel).unlink()
    reference = damaged.parent / "reference"
    shutil.copytree(damaged, reference)
    log = damaged.parent / "stages"
    done = _phri("dataset", "repair", reference, "--quiet", env={FAULT_LOG_ENV: str(log)})
    assert done.returncode == 0, done.stderr
    return damaged, log.read_text().splitlines()


@pytest.mark.parametrize("stage", [Stage.TMP_WRITTEN, Stage.AFTER_RENAME])
def test_a_kill_while_writing_a_feedback_table_loses_nothing(
    repaired: tuple[Path, str, list[Feedback]],
    lost_table: tuple[Path, list[str]],
    tmp_path: Path,
    stage: Stage,
) -> None:
    """Repair rewrites the lost comparisons table; SIGKILLed at the first and the last stage of
    that write, every other file stays as it was, and the next repair finishes the job."""
    rel = FEEDBACK_TABLES["comparison"].rel
    reached = [line for line in lost_table[1] if line.startswith(f"{stage} ")]
    n = 1 + next(i for i, line in enumerate(reached) if rel in line)
    damaged = tmp_path / "ds"
    shutil.copytree(lost_table[0], damaged)
    before = {p: p.read_bytes() for p in damaged.rglob("*") if p.is_file()}
    killed = _phri("dataset", "repair", damaged, "--quiet", env={FAULT_ENV: f"{stage}:{n}"})
    assert killed.returncode == -9, killed.stderr[-500:]
    for path, data in before.items():
        assert path.read_bytes() == data, path
    assert not repair_dataset(damaged).unfixed
    assert verify_dataset(damaged).ok
    assert (damaged / rel).read_bytes() == (repaired[0] / rel).read_bytes()


def test_info_counts_the_feedback_only_where_there_is_some(
    repaired: tuple[Path, str, list[Feedback]], small: Path
) -> None:
    info = dataset_info(repaired[0])
    assert info.feedback == {"comparisons": 2, "demonstrations": 1, "estops": 1}
    line = next(x for x in info_lines(info) if x.startswith("feedback"))
    assert line.endswith("comparisons (2), demonstrations (1), estops (1)")
    assert not any(x.startswith("feedback") for x in info_lines(dataset_info(small)))


def test_recorded_feedback_tables_are_what_the_mcap_regenerates(tmp_path: Path) -> None:
    """A recording with every feedback kind: its tables equal, byte for byte, the ones repair
    rebuilds from the MCAPs alone, and the reader gives the MCAP's records."""
    config = RecordConfig(
        task="cup",
        learner="rrc",
        human="rational",
        sessions=1,
        seed=1,
        duration_s=3.0,
        protocol="corrections+comparisons:2+estop:boltzmann+demonstration:1",
    )
    root = tmp_path / "ds"
    record_dataset([config], root, jobs=1)
    recorded = {rel: (root / rel).read_bytes() for rel in FEEDBACK_RELS}
    sid = read_manifest(root).sessions[0]
    decoded = decode_session(root / "sessions" / f"{sid}.mcap").feedback
    assert {type(r) for r in decoded} == {ComparisonRecord, DemonstrationRecord, EStopRecord}
    back = open_dataset(root).feedback(sid)
    assert len(back) == len(decoded) and all(same(a, b) for a, b in zip(back, decoded, strict=True))
    for rel in FEEDBACK_RELS:
        (root / rel).unlink()
    assert not repair_dataset(root).unfixed
    assert {rel: (root / rel).read_bytes() for rel in FEEDBACK_RELS} == recorded
    assert verify_dataset(root).ok


def test_repair_restores_a_feedback_table_that_was_never_listed(
    repaired: tuple[Path, str, list[Feedback]], tmp_path: Path
) -> None:
    """A dataset whose MCAP holds e-stops but whose manifest lists no e-stop table (a careless
    copy): verify says so, repair rebuilds and lists it."""
    root, sid, _ = repaired
    copy = tmp_path / "ds"
    shutil.copytree(root, copy)
    rel = FEEDBACK_TABLES["estop"].rel
    (copy / rel).unlink()
    old = read_manifest(copy)
    files = {r: e.sha256 for r, e in old.files.items() if r != rel}
    write_manifest(copy, name=old.name, generator=old.generator, sessions=old.sessions, files=files)
    problems = [str(p) for p in verify_dataset(copy).problems]
    assert problems == [f"{rel}: session {sid!r}: 1 /human/estop messages, the table is not listed"]
    assert not repair_dataset(copy).unfixed
    assert verify_dataset(copy).ok and rel in read_manifest(copy).files
    assert (copy / rel).read_bytes() == (root / rel).read_bytes()
