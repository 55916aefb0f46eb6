"""Deterministic crash tests: every writing command SIGKILLed at every write stage.

`phri_data.faults` kills the process at a named stage (``PHRI_FAULT=<stage>:<n>``). For each
command and each of its stages (`COMMAND_STAGES`), an uninterrupted reference run logs the
stages it passes (``PHRI_FAULT_LOG``); the test then kills fresh runs at chosen occurrences of
the stage (`Reference.occurrences`; ``PHRI_FAULT_TESTS=all``: at every one), and checks:

* the process died by SIGKILL (the stage was reached);
* record/import: every MCAP on disk is a byte prefix of the reference's, and a recorder killed
  after its k-th flush holds every 1 kHz sample of the k - 1 simulated seconds it flushed;
  `repair` then `verify` is clean; the manifest lists only sessions with a complete MCAP, each
  byte-identical to the reference (record: every such session; imported rows cannot be
  regenerated); the rows of the sessions listed before the kill are the reference's; nothing
  repair replaced or moved is lost (old bytes in ``.repair-backup/``, rebuilt MCAPs keep every
  message);
* repair: a second repair finishes the job: the result equals the uninterrupted repair's, and no
  byte of the damaged input is lost;
* merge/split: the inputs are byte-identical; the output is absent (a rerun then gives the
  reference) or complete (then equal to the reference, and repair + verify leave it clean).
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import tree_bytes

from phri_data.cli.main import main
from phri_data.datasets.integrity.checks import BACKUP_DIR, ROW_TABLES
from phri_data.datasets.integrity.manifest_check import lenient_manifest
from phri_data.datasets.integrity.regenerate import FINAL_STATE_COLUMNS
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.faults import COMMAND_STAGES, FAULT_ENV, FAULT_LOG_ENV, STAGES, Stage
from phri_data.store.manifest import commit_manifest, read_manifest
from phri_data.store.mcapfile.recovery import RECOVERY_METADATA
from phri_data.store.mcapfile.scan import has_footer, scan_mcap
from phri_data.store.paths import FILE_TABLE

RECORD = ["record", "--task", "cup", "--learner", "none", "--sessions", "2", "--seed", "3"]
RECORD += ["--duration", "2", "--quiet"]
RECORD_B = ["record", "--task", "cup", "--learner", "map", "--sessions", "2", "--seed", "3"]
RECORD_B += ["--duration", "2", "--quiet"]
IMPORT_ONLY = "corl2017-p01-cup-A*"
_TMP = re.compile(r"\.tmp-\d+$")
SIGKILLED = -9


@dataclass(frozen=True)
class Reference:
    """An uninterrupted run: its output folder and the stages it passed, in order."""

    out: Path
    trace: tuple[tuple[str, str], ...]

    def occurrences(self, stage: Stage) -> list[int]:
        """The n of ``PHRI_FAULT=<stage>:<n>`` to kill at: the last occurrence and the last one
        on another file than the last (record: the tables of the last commit, newer than its
        manifest; merge/split: a file before the last), where the most is at stake; every
        occurrence with ``PHRI_FAULT_TESTS=all`` (the first ones too, slower)."""
        paths = [p for s, p in self.trace if s == stage]
        assert paths, f"the reference run never reached {stage}"
        if os.environ.get("PHRI_FAULT_TESTS") == "all":
            return list(range(1, len(paths) + 1))
        other = [i for i, p in enumerate(paths, 1) if p != paths[-1]]
        return sorted({len(paths), *other[-1:]})


def _phri(*args: str | Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full = {**os.environ, "RERUN_ANALYTICS": "0", **(env or {})}
    for var in (FAULT_ENV, FAULT_LOG_ENV):
        if env is None or var not in env:
            full.pop(var, None)
    return subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env=full,
        check=False,
    )


def _reference(out: Path, *args: str | Path) -> Reference:
    log = out.parent / f"{out.name}.stages"
    r = _phri(*args, env={FAULT_LOG_ENV: str(log)})
    assert r.returncode == 0, r.stderr
    lines = log.read_text().splitlines()
    trace = tuple((line.split(" ", 1)[0], _relative(line.split(" ", 1)[1], out)) for line in lines)
    return Reference(out, trace)


def _relative(path: str, root: Path) -> str:
    """A logged path relative to the output folder (or its temporary sibling), without pids."""
    p = Path(re.sub(rf"^{re.escape(str(root))}\.tmp-\d+", str(root), path))
    return _TMP.sub(".tmp", (p.relative_to(root) if p.is_relative_to(root) else p).as_posix())


def _killed(stage: Stage, n: int, *args: str | Path) -> None:
    r = _phri(*args, env={FAULT_ENV: f"{stage}:{n}"})
    assert r.returncode == SIGKILLED, (stage, n, r.returncode, r.stderr[-2000:])


def _sid(rel: str) -> str:
    return _TMP.sub("", Path(rel).name).removesuffix(".mcap")


def _mcaps(root: Path) -> dict[str, bytes]:
    """Every session MCAP under ``root/sessions`` (temporary names too), by relative path."""
    folder = root / "sessions"
    if not folder.is_dir():
        return {}
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(folder.iterdir())
        if p.is_file() and ".mcap" in p.name
    }


def _assert_prefixes(root: Path, reference: Path, where: object) -> None:
    """Each MCAP the killed run left is a byte prefix of the reference session's file."""
    for rel, data in _mcaps(root).items():
        full = (reference / "sessions" / f"{_sid(rel)}.mcap").read_bytes()
        assert full[: len(data)] == data, (where, rel, len(data))


def _assert_kept(root: Path, before: dict[str, bytes], where: object) -> None:
    """Every file of ``before`` is still in ``root`` or, byte-identical, in a repair backup."""
    backups = sorted((root / BACKUP_DIR).glob("*")) if (root / BACKUP_DIR).is_dir() else []
    for rel, data in before.items():
        if rel.startswith(f"{BACKUP_DIR}/"):
            continue
        here = root / rel
        if here.is_file() and here.read_bytes() == data:
            continue
        kept = [b / rel for b in backups if (b / rel).is_file() and (b / rel).read_bytes() == data]
        assert kept, (where, rel, "lost")


def _assert_messages_kept(root: Path, before: dict[str, bytes], where: object) -> None:
    """A session MCAP repair rebuilt still holds every message the damaged file held."""
    for rel, data in before.items():
        if not data or _TMP.search(rel) or not (root / rel).is_file():
            continue
        old_file = root.parent / f"{root.name}.old.mcap"
        old_file.write_bytes(data)
        old, new = scan_mcap(old_file), scan_mcap(root / rel)
        old_file.unlink()
        for topic, messages in old.messages.items():
            assert new.messages.get(topic, [])[: len(messages)] == messages, (where, rel, topic)


def _assert_repaired(root: Path, reference: Path, where: object, *, adds: bool = True) -> None:
    """repair + verify clean; the manifest lists only complete sessions, each equal to the
    reference (with ``adds``: every complete one); nothing written before the kill is lost and
    the rows of every session it had listed are the reference's."""
    _assert_prefixes(root, reference, where)
    before = tree_bytes(root)
    mcaps = _mcaps(root)
    manifest_file = root / "dataset.json"
    listed = lenient_manifest(root).manifest if manifest_file.is_file() else None
    committed = list(listed.sessions) if listed is not None else []
    repair_dataset(root)
    report = verify_dataset(root)
    assert report.ok, (where, [str(p) for p in report.problems])
    manifest = read_manifest(root)
    complete = sorted(
        _sid(rel)
        for rel in _mcaps(root)
        if not _TMP.search(rel) and has_footer(root / rel) and not _recovered(root / rel)
    )
    if adds:
        assert sorted(manifest.sessions) == complete, where
    else:  # imported sessions cannot be regenerated: repair does not add them
        assert set(manifest.sessions) <= set(complete), where
    for sid in manifest.sessions:
        expected = (reference / "sessions" / f"{sid}.mcap").read_bytes()
        assert (root / "sessions" / f"{sid}.mcap").read_bytes() == expected, (where, sid)
    _assert_kept(root, before, where)
    _assert_messages_kept(root, mcaps, where)
    for rel in ROW_TABLES.values():
        mine, theirs = _rows(root / rel), _rows(reference / rel)
        for sid in manifest.sessions:
            skip = FINAL_STATE_COLUMNS if sid not in committed and "sessions" in rel else ()
            got = [{k: v for k, v in r.items() if k not in skip} for r in mine.get(sid, [])]
            want = [{k: v for k, v in r.items() if k not in skip} for r in theirs.get(sid, [])]
            assert got == want, (where, rel, sid, "committed" if sid in committed else "added")


def _rows(path: Path) -> dict[str, list[dict[str, object]]]:
    out: dict[str, list[dict[str, object]]] = {}
    for row in pq.read_table(path).to_pylist():
        out.setdefault(str(row["session_id"]), []).append(row)
    return out


def _recovered(path: Path) -> bool:
    return RECOVERY_METADATA in scan_mcap(path, topics=()).metadata


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def record_ref(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    out = tmp_path_factory.mktemp("fault-record") / "ref"
    return _reference(out, *RECORD, "--out", out)


@pytest.fixture(scope="module")
def record_b(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fault-record-b") / "map"
    assert main([*RECORD_B, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def merge_ref(
    tmp_path_factory: pytest.TempPathFactory, record_ref: Reference, record_b: Path
) -> Reference:
    out = tmp_path_factory.mktemp("fault-merge") / "merged"
    return _reference(out, "dataset", "merge", record_ref.out, record_b, "--out", out, "--quiet")


@pytest.fixture(scope="module")
def split_ref(tmp_path_factory: pytest.TempPathFactory, merge_ref: Reference) -> Reference:
    out = tmp_path_factory.mktemp("fault-split") / "parts"
    args = ("dataset", "split", merge_ref.out, "--by", "learner", "--out", out, "--quiet")
    return _reference(out, *args)


@pytest.fixture(scope="module")
def damaged(tmp_path_factory: pytest.TempPathFactory, record_ref: Reference) -> Path:
    """A recorder killed inside its second session whose manifest lists nothing yet (as the
    importer's first one), a table lost and a leftover temporary file."""
    out = tmp_path_factory.mktemp("fault-damaged") / "ds"
    chunks = [p for s, p in record_ref.trace if s == Stage.MCAP_CHUNK]
    second = chunks.index(chunks[-1]) + 2  # the second session's second chunk
    _killed(Stage.MCAP_CHUNK, second, *RECORD, "--out", out)
    commit_manifest(out, dataclasses.replace(read_manifest(out), sessions=(), files={}))
    (out / "tables" / "corrections.parquet").unlink()
    (out / "tables" / "plans.parquet.tmp-4242").write_bytes(b"PAR1 half-written")
    return out


@pytest.fixture(scope="module")
def repair_ref(tmp_path_factory: pytest.TempPathFactory, damaged: Path) -> Reference:
    out = tmp_path_factory.mktemp("fault-repair") / "ds"
    shutil.copytree(damaged, out)
    return _reference(out, "dataset", "repair", out, "--quiet")


@pytest.fixture(scope="module")
def import_ref(tmp_path_factory: pytest.TempPathFactory, shared_datasets: Path) -> Reference:
    out = tmp_path_factory.mktemp("fault-import") / "ref"
    folder = shared_datasets / "iact_corl2017"
    return _reference(out, "import", "iact-corl2017", folder, "--out", out, "--only", IMPORT_ONLY,
                      "--quiet")  # fmt: skip


# --------------------------------------------------------------------------- tests


def _stages(command: str) -> list[Stage]:
    return list(COMMAND_STAGES[command])


def test_every_stage_is_in_the_command_table() -> None:
    assert sorted({s for stages in COMMAND_STAGES.values() for s in stages}) == sorted(STAGES)


@pytest.mark.parametrize("command", sorted(COMMAND_STAGES))
def test_reference_runs_pass_exactly_the_listed_stages(
    command: str, request: pytest.FixtureRequest
) -> None:
    ref: Reference = request.getfixturevalue(f"{command}_ref")
    assert {s for s, _ in ref.trace} == {str(s) for s in COMMAND_STAGES[command]}


@pytest.mark.parametrize("stage", _stages("record"))
def test_record_killed_at(stage: Stage, record_ref: Reference, tmp_path: Path) -> None:
    for n in record_ref.occurrences(stage):
        out = tmp_path / f"{stage}-{n}"
        _killed(stage, n, *RECORD, "--out", out)
        if stage is Stage.MCAP_CHUNK:  # the k-th flush of its file: k - 1 seconds flushed
            paths = [p for s, p in record_ref.trace if s == stage][:n]
            k = paths.count(paths[-1])
            samples = scan_mcap(out / paths[-1], topics=["/joint_states"]).messages
            assert len(samples.get("/joint_states", [])) >= 1000 * (k - 1), (stage, n, k)
        _assert_repaired(out, record_ref.out, (stage, n))


@pytest.mark.parametrize("stage", _stages("import"))
def test_import_killed_at(
    stage: Stage, import_ref: Reference, shared_datasets: Path, tmp_path: Path
) -> None:
    folder = shared_datasets / "iact_corl2017"
    for n in import_ref.occurrences(stage):
        out = tmp_path / f"{stage}-{n}"
        _killed(stage, n, "import", "iact-corl2017", folder, "--out", out, "--only", IMPORT_ONLY,
                "--quiet")  # fmt: skip
        _assert_repaired(out, import_ref.out, (stage, n), adds=False)


@pytest.mark.parametrize("stage", _stages("repair"))
def test_repair_killed_at(
    stage: Stage, repair_ref: Reference, damaged: Path, tmp_path: Path
) -> None:
    original = tree_bytes(damaged)
    expected = _listed(repair_ref.out)
    for n in repair_ref.occurrences(stage):
        out = tmp_path / f"{stage}-{n}"
        shutil.copytree(damaged, out)
        _killed(stage, n, "dataset", "repair", out, "--quiet")
        _assert_kept(out, original, (stage, n))
        repair_dataset(out)
        report = verify_dataset(out)
        assert report.ok, ((stage, n), [str(p) for p in report.problems])
        assert _listed(out) == expected, (stage, n)
        _assert_kept(out, original, (stage, n))
        _assert_messages_kept(out, _mcaps(damaged), (stage, n))


def _listed(root: Path) -> dict[str, bytes]:
    """dataset.json, the file table and every file they list."""
    files = read_manifest(root).files
    return {rel: (root / rel).read_bytes() for rel in ["dataset.json", FILE_TABLE, *files]}


def _check_output(
    out: Path, reference: Path, rerun: Callable[[], None], datasets: list[Path], where: object
) -> None:
    """A killed merge/split left no output (a rerun gives the reference) or the complete one."""
    if not out.exists() or not any(out.iterdir()):
        rerun()
    assert tree_bytes(out) == tree_bytes(reference), where
    for ds in datasets:
        repair_dataset(ds)
        report = verify_dataset(ds)
        assert report.ok, (where, [str(p) for p in report.problems])
        assert not (ds / BACKUP_DIR).exists(), (where, "repair changed a complete dataset")


@pytest.mark.parametrize("stage", _stages("merge"))
def test_merge_killed_at(
    stage: Stage, merge_ref: Reference, record_ref: Reference, record_b: Path, tmp_path: Path
) -> None:
    inputs = {p: tree_bytes(p) for p in (record_ref.out, record_b)}
    for n in merge_ref.occurrences(stage):
        out = tmp_path / f"{stage}-{n}" / merge_ref.out.name  # the name goes into dataset.json
        args = ("dataset", "merge", record_ref.out, record_b, "--out", out, "--quiet")
        _killed(stage, n, *args)
        assert {p: tree_bytes(p) for p in inputs} == inputs, (stage, n, "an input changed")

        def rerun(args: tuple[str | Path, ...] = args) -> None:
            r = _phri(*args)
            assert r.returncode == 0, r.stderr

        _check_output(out, merge_ref.out, rerun, [out], (stage, n))


@pytest.mark.parametrize("stage", _stages("split"))
def test_split_killed_at(
    stage: Stage, split_ref: Reference, merge_ref: Reference, tmp_path: Path
) -> None:
    source = tree_bytes(merge_ref.out)
    parts = sorted(p.name for p in split_ref.out.iterdir())
    for n in split_ref.occurrences(stage):
        out = tmp_path / f"{stage}-{n}" / split_ref.out.name
        args = ("dataset", "split", merge_ref.out, "--by", "learner", "--out", out, "--quiet")
        _killed(stage, n, *args)
        assert tree_bytes(merge_ref.out) == source, (stage, n, "the input changed")

        def rerun(args: tuple[str | Path, ...] = args) -> None:
            r = _phri(*args)
            assert r.returncode == 0, r.stderr

        _check_output(out, split_ref.out, rerun, [out / p for p in parts], (stage, n))
