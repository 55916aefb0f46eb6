"""The manifest (format 2.0.0: the dataset.json head and tables/files.parquet; format 1.x: lists
inside dataset.json, still read): atomic, sorted, checksummed; read_manifest refuses every
malformed input in one line naming the file, the field or row and the value."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from phri_data import __version__
from phri_data.errors import DatasetError
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store import file_table as ft
from phri_data.store import manifest as mf
from phri_data.store import paths
from phri_data.store.atomic import atomic_write_bytes, is_temporary, temporary_path


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    (tmp_path / "sessions").mkdir()
    (tmp_path / "tables" / "steps").mkdir(parents=True)
    (tmp_path / "sessions" / "b.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 50)
    (tmp_path / "sessions" / "a.mcap").write_bytes(b"a")
    (tmp_path / "tables" / "steps" / "a.parquet").write_bytes(b"PAR1")
    (tmp_path / "tables" / "steps" / "a.parquet.tmp-123").write_bytes(b"leftover")
    return tmp_path


def write(dataset: Path, **over: Any) -> mf.Manifest:
    kwargs: dict[str, Any] = {
        "name": "demo",
        "generator": {"seed": 1, "task": "cup"},
        "sessions": ["b", "a"],
    }
    kwargs.update(over)
    return mf.write_manifest(dataset, **kwargs)


def edit(dataset: Path, **changes: Any) -> None:
    obj = json.loads((dataset / "dataset.json").read_text())
    obj.update(changes)
    (dataset / "dataset.json").write_text(json.dumps(obj))


def legacy(dataset: Path) -> None:
    """Rewrite the dataset's manifest as a format 1.5.0 dataset.json (as 1.x writers did)."""
    m = mf.read_manifest(dataset)
    head = json.loads((dataset / "dataset.json").read_text())
    for key in ("session_count", "file_count", "file_table"):
        del head[key]
    files = {p: {"sha256": e.sha256, "bytes": e.bytes} for p, e in m.files.items()}
    head.update(format_version="1.5.0", sessions=list(m.sessions), files=files)
    (dataset / "dataset.json").write_text(json.dumps(head, sort_keys=True, indent=2) + "\n")
    (dataset / paths.FILE_TABLE).unlink()


def replace_table(dataset: Path, table: pa.Table) -> None:
    """Write ``table`` as the file table and make the head name it (a self-consistent edit)."""
    path = dataset / paths.FILE_TABLE
    pq.write_table(table, path)
    ref = {"path": paths.FILE_TABLE, "sha256": mf.sha256_file(path), "bytes": path.stat().st_size}
    edit(dataset, file_table=ref)


def test_write_then_read_round_trip(dataset: Path) -> None:
    written = write(dataset)
    text = (dataset / "dataset.json").read_text()
    obj = json.loads(text)
    assert text == json.dumps(obj, sort_keys=True, indent=2) + "\n"
    assert obj["format_version"] == FORMAT_VERSION
    assert obj["created_by"] == f"phri-data {__version__}"
    assert obj["session_count"] == 2 and obj["file_count"] == 3
    assert "sessions" not in obj and "files" not in obj  # the lists are in the file table
    table = (dataset / paths.FILE_TABLE).read_bytes()
    assert obj["file_table"] == {
        "path": "tables/files.parquet",
        "sha256": hashlib.sha256(table).hexdigest(),
        "bytes": len(table),
    }
    rows = pq.read_table(dataset / paths.FILE_TABLE).to_pylist()
    assert [(r["session_id"], r["path"]) for r in rows] == [
        ("b", None),  # sessions first, in order
        ("a", None),
        ("a", "sessions/a.mcap"),  # then files, sorted by path
        ("b", "sessions/b.mcap"),
        ("a", "tables/steps/a.parquet"),
    ]
    blob = (dataset / "sessions" / "b.mcap").read_bytes()
    assert rows[3]["sha256"] == hashlib.sha256(blob).digest() and rows[3]["bytes"] == len(blob)
    back = mf.read_manifest(dataset)
    assert back == written and isinstance(back.files, ft.FileTable)
    assert back.generator == {"seed": 1, "task": "cup"} and back.sessions == ("b", "a")
    assert back.files["sessions/b.mcap"] == ft.FileEntry(
        hashlib.sha256(blob).hexdigest(), len(blob)
    )
    assert ft.total_bytes(back.files, ".mcap") == len(blob) + 1
    assert mf.verify_files(dataset, back) == []
    assert not any(is_temporary(p) for p in dataset.iterdir())
    assert mf.scan_files(dataset) == sorted(written.files)  # the manifest lists not itself


def test_a_legacy_manifest_reads_as_the_same_manifest(dataset: Path) -> None:
    written = write(dataset)
    legacy(dataset)
    back = mf.read_manifest(dataset)
    assert back.legacy and back.format_version == "1.5.0"
    assert (back.sessions, dict(back.files)) == (written.sessions, dict(written.files))


def test_file_table_changed_since_the_head_is_one_line(dataset: Path) -> None:
    write(dataset)
    write(dataset, sessions=["a"])  # a crash between the two writes of the next commit:
    head = (dataset / "dataset.json").read_text()
    write(dataset)
    (dataset / "dataset.json").write_text(head)  # the old head, the new table
    with pytest.raises(DatasetError, match=r"files\.parquet: \d+ bytes, dataset\.json says|sha256"):
        mf.read_manifest(dataset)
    (dataset / paths.FILE_TABLE).unlink()
    with pytest.raises(DatasetError, match=r"named by dataset\.json but unreadable"):
        mf.read_manifest(dataset)


def _rows(dataset: Path) -> list[dict[str, Any]]:
    return pq.read_table(dataset / paths.FILE_TABLE).to_pylist()


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (
            {"session_id": None, "path": "../x.parquet", "bytes": 1, "sha256": b"0" * 32},
            "file path",
        ),
        ({"session_id": None, "path": "/etc/passwd", "bytes": 1, "sha256": b"0" * 32}, "file path"),
        ({"session_id": None, "path": "tables/x", "bytes": -1, "sha256": b"0" * 32}, "not a size"),
        ({"session_id": None, "path": "tables/x", "bytes": 1, "sha256": None}, "sha256 is null"),
        ({"session_id": "a", "path": "sessions/a.mcap", "bytes": 1, "sha256": b"0" * 32}, "dupl"),
        ({"session_id": "b", "path": None, "bytes": None, "sha256": None}, "duplicate session"),
        ({"session_id": "../b", "path": None, "bytes": None, "sha256": None}, "is not valid"),
        (
            {"session_id": "b", "path": "sessions/c.mcap", "bytes": 1, "sha256": b"0" * 32},
            "not the",
        ),
        (
            {"session_id": None, "path": "sessions/c.mcap", "bytes": 1, "sha256": b"0" * 32},
            "not the",
        ),
    ],
)
def test_a_bad_file_table_row_is_one_line(dataset: Path, row: dict[str, Any], message: str) -> None:
    write(dataset)
    table = pa.Table.from_pylist([*_rows(dataset), row], schema=ft.FILE_TABLE_SCHEMA)
    replace_table(dataset, table)
    with pytest.raises(DatasetError, match=message) as err:
        mf.read_manifest(dataset)
    assert "files.parquet: row 5" in str(err.value) and "\n" not in str(err.value)


def test_a_file_table_of_another_shape_or_count_is_refused(dataset: Path) -> None:
    write(dataset)
    rows = _rows(dataset)
    replace_table(dataset, pa.Table.from_pylist(rows).drop_columns(["bytes"]))
    with pytest.raises(DatasetError, match="missing column 'bytes'"):
        mf.read_manifest(dataset)
    replace_table(dataset, pa.Table.from_pylist(rows[1:], schema=ft.FILE_TABLE_SCHEMA))
    with pytest.raises(DatasetError, match=r"'session_count' = 2 but .* lists 1"):
        mf.read_manifest(dataset)
    (dataset / paths.FILE_TABLE).write_bytes(b"PAR1 not really")
    replace_table_ref = {
        "path": paths.FILE_TABLE,
        "sha256": mf.sha256_file(dataset / paths.FILE_TABLE),
    }
    edit(dataset, file_table={**replace_table_ref, "bytes": 15})
    with pytest.raises(DatasetError, match="not a readable Parquet file"):
        mf.read_manifest(dataset)
    edit(dataset, file_table={**replace_table_ref, "path": "../files.parquet", "bytes": 15})
    with pytest.raises(DatasetError, match="file path"):
        mf.read_manifest(dataset)


def test_precomputed_hashes_are_used(dataset: Path) -> None:
    sha = hashlib.sha256(b"a").hexdigest()
    m = write(dataset, files={"sessions/a.mcap": sha})
    assert m.files == {"sessions/a.mcap": ft.FileEntry(sha256=sha, bytes=1)}
    with pytest.raises(DatasetError, match="is not 64 lowercase hex digits"):
        write(dataset, files={"sessions/a.mcap": "ABC"})


def test_verify_files_reports_changes(dataset: Path) -> None:
    m = write(dataset)
    (dataset / "sessions" / "a.mcap").write_bytes(b"b")  # same size, other content
    (dataset / "tables" / "steps" / "a.parquet").unlink()
    (dataset / "sessions" / "b.mcap").write_bytes(b"short")
    assert mf.verify_files(dataset, m) == [
        "sessions/a.mcap: sha256 differs from the manifest",
        f"sessions/b.mcap: 5 bytes, manifest says {m.files['sessions/b.mcap'].bytes}",
        "tables/steps/a.parquet: missing",
    ]


def test_sha256_file_streams(tmp_path: Path) -> None:
    p = tmp_path / "big.bin"
    data = bytes(range(256)) * 4099
    p.write_bytes(data)
    assert mf.sha256_file(p, chunk_bytes=1000) == hashlib.sha256(data).hexdigest()
    with pytest.raises(DatasetError, match="cannot read for checksum"):
        mf.sha256_file(tmp_path / "nope")


def test_missing_and_invalid_json(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"dataset\.json: not found"):
        mf.read_manifest(tmp_path)
    (tmp_path / "dataset.json").write_text('{"format_version": "1.0.0",')
    with pytest.raises(DatasetError, match=r"dataset\.json: invalid JSON at line 1"):
        mf.read_manifest(tmp_path)
    (tmp_path / "dataset.json").write_text("[1, 2]")
    with pytest.raises(DatasetError, match="top level must be a JSON object"):
        mf.read_manifest(tmp_path)


def test_format_version_rules(dataset: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(dataset)
    edit(dataset, format_version="3.0.0")
    with pytest.raises(DatasetError) as err:
        mf.read_manifest(dataset)
    assert "3.0.0" in str(err.value) and FORMAT_VERSION in str(err.value)
    assert "newer major" in str(err.value)
    for ok in ("2.0.0", "2.0.7", "2.3.1"):  # this major: older and newer minors
        edit(dataset, format_version=ok)
        assert mf.read_manifest(dataset).format_version == ok
    edit(dataset, format_version="0.9.0")
    with pytest.raises(DatasetError, match="older major"):
        mf.read_manifest(dataset)
    write(dataset)
    legacy(dataset)
    for ok in ("1.0.0", "1.3.9", "1.5.0", "1.7.2"):  # the legacy major: every minor
        edit(dataset, format_version=ok)
        assert mf.read_manifest(dataset).format_version == ok
    monkeypatch.setattr(mf, "FORMAT_VERSION", "3.1.0")
    edit(dataset, format_version="2.0.0")
    with pytest.raises(DatasetError, match="older major"):
        mf.read_manifest(dataset)
    for bad in ("1.0", "v1.0.0", "1.0.0-rc1", "01.0.0"):
        edit(dataset, format_version=bad)
        with pytest.raises(DatasetError, match=r"is not MAJOR\.MINOR\.PATCH"):
            mf.read_manifest(dataset)
    edit(dataset, format_version=1)
    with pytest.raises(DatasetError, match="'format_version' must be a str"):
        mf.read_manifest(dataset)


@pytest.mark.parametrize(
    "rel",
    [
        "/etc/passwd",
        "../outside.mcap",
        "sessions/../../x",
        "C:\\data\\x.mcap",
        "C:x",
        "sessions\\a.mcap",
        "./sessions/a.mcap",
        "sessions//a.mcap",
        "",
    ],
)
def test_file_paths_must_stay_inside(dataset: Path, rel: str) -> None:
    write(dataset)
    legacy(dataset)
    edit(dataset, files={rel: {"sha256": "0" * 64, "bytes": 1}})
    with pytest.raises(DatasetError, match="file path"):
        mf.read_manifest(dataset)
    with pytest.raises(DatasetError, match="file path"):
        write(dataset, files=[rel])


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"files": {"a": {"sha256": "xyz", "bytes": 1}}}, "is not 64 hex digits"),
        ({"files": {"a": {"sha256": "0" * 64, "bytes": -1}}}, "is not a size"),
        ({"files": {"a": {"sha256": "0" * 64, "bytes": True}}}, "is not a size"),
        ({"files": {"a": "nope"}}, "must be an object"),
        ({"sessions": ["a", "a"]}, "duplicate session ids"),
        ({"sessions": ["a", 3]}, "not a non-empty string"),
        ({"sessions": "a"}, "'sessions' must be a list"),
        ({"generator": []}, "'generator' must be a dict"),
        ({"format_version": "2.0.0"}, "missing field 'file_table'"),
    ],
)
def test_bad_fields(dataset: Path, changes: dict[str, Any], message: str) -> None:
    write(dataset)
    legacy(dataset)  # the lists of a 1.x manifest; the head's own fields are those of 2.x
    edit(dataset, **changes)
    with pytest.raises(DatasetError, match=message):
        mf.read_manifest(dataset)


def test_missing_field_and_unknown_fields(dataset: Path) -> None:
    write(dataset)
    edit(dataset, future_field={"x": 1})
    m = mf.read_manifest(dataset)
    assert m.extra == {"future_field": {"x": 1}}
    obj = json.loads((dataset / "dataset.json").read_text())
    del obj["name"]
    (dataset / "dataset.json").write_text(json.dumps(obj))
    with pytest.raises(DatasetError, match="missing field 'name'"):
        mf.read_manifest(dataset)


def test_write_errors(dataset: Path) -> None:
    with pytest.raises(DatasetError, match="not a data file"):
        write(dataset, files=["sessions/none.mcap"])
    with pytest.raises(DatasetError, match="generator config is not JSON"):
        write(dataset, generator={"x": float("nan")})
    with pytest.raises(DatasetError, match="duplicate session ids"):
        write(dataset, sessions=["a", "a"])
    assert not (dataset / "dataset.json").exists()


def test_atomic_write_bytes_replaces_whole_file(tmp_path: Path) -> None:
    p = tmp_path / "f.json"
    atomic_write_bytes(p, b"one")
    atomic_write_bytes(p, b"two")
    assert p.read_bytes() == b"two"
    assert temporary_path(p).name.startswith("f.json.tmp-") and is_temporary(temporary_path(p))
    assert [q.name for q in tmp_path.iterdir()] == ["f.json"]
    with pytest.raises(DatasetError, match="does not exist"):
        atomic_write_bytes(tmp_path / "no" / "f.json", b"x")
