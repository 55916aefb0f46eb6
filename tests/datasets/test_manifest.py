"""dataset.json: atomic, sorted, checksummed; read_manifest refuses every malformed input."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pytest

from phri_data import __version__
from phri_data.errors import DatasetError
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store import manifest as mf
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


def test_write_then_read_round_trip(dataset: Path) -> None:
    written = write(dataset)
    text = (dataset / "dataset.json").read_text()
    obj = json.loads(text)
    assert text == json.dumps(obj, sort_keys=True, indent=2) + "\n"
    assert obj["format_version"] == FORMAT_VERSION
    assert obj["created_by"] == f"phri-data {__version__}"
    assert obj["sessions"] == ["b", "a"]  # order kept
    assert list(obj["files"]) == ["sessions/a.mcap", "sessions/b.mcap", "tables/steps/a.parquet"]
    blob = (dataset / "sessions" / "b.mcap").read_bytes()
    assert obj["files"]["sessions/b.mcap"] == {
        "sha256": hashlib.sha256(blob).hexdigest(),
        "bytes": len(blob),
    }
    back = mf.read_manifest(dataset)
    assert back == written
    assert back.generator == {"seed": 1, "task": "cup"} and back.sessions == ("b", "a")
    assert mf.verify_files(dataset, back) == []
    assert not any(is_temporary(p) for p in dataset.iterdir())


def test_precomputed_hashes_are_used(dataset: Path) -> None:
    sha = hashlib.sha256(b"a").hexdigest()
    m = write(dataset, files={"sessions/a.mcap": sha})
    assert m.files == {"sessions/a.mcap": mf.FileEntry(sha256=sha, bytes=1)}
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
    edit(dataset, format_version="2.0.0")
    with pytest.raises(DatasetError) as err:
        mf.read_manifest(dataset)
    assert "2.0.0" in str(err.value) and FORMAT_VERSION in str(err.value)
    assert "newer major" in str(err.value)
    monkeypatch.setattr(mf, "FORMAT_VERSION", "1.4.0")
    for ok in ("1.0.0", "1.3.9", "1.4.0", "1.7.2"):  # older and newer minors of major 1
        edit(dataset, format_version=ok)
        assert mf.read_manifest(dataset).format_version == ok
    monkeypatch.setattr(mf, "FORMAT_VERSION", "2.1.0")
    edit(dataset, format_version="1.9.0")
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
    ],
)
def test_bad_fields(dataset: Path, changes: dict[str, Any], message: str) -> None:
    write(dataset)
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
    with pytest.raises(DatasetError, match="not a file"):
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
