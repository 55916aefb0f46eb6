"""Fuzzing the MCAP and manifest readers: whatever the bytes, the only exception is PhriDataError.

Hypothesis mutates a small valid session MCAP (bit flips, truncation, inserted and overwritten
bytes) and generates arbitrary JSON / bytes for ``dataset.json``; the case counts are bounded so
the module runs in seconds. A recovered file must always be a valid MCAP. With atheris installed
(``pip install atheris``), a coverage-guided run of `check_mcap` is added (a few seconds).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path
from typing import Any

import pytest
from corpus_source import small_source
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phri_data.datasets.integrity.manifest_check import lenient_manifest
from phri_data.datasets.integrity.verify import BASE_TOPICS
from phri_data.datasets.reader import open_intact
from phri_data.errors import PhriDataError
from phri_data.store.manifest import read_manifest
from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.mcapfile.decode import decode_session
from phri_data.store.mcapfile.recovery import recover_mcap

FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.fixture(scope="module")
def seed_mcap(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """A valid, small (~3 chunks) session MCAP: the first 300 kB of a recording, recovered."""
    source = next((small_source(tmp_path_factory) / "sessions").glob("*.mcap"))
    work = tmp_path_factory.mktemp("fuzz")
    (work / "cut.mcap").write_bytes(source.read_bytes()[:300_000])
    recover_mcap(work / "cut.mcap", work / "seed.mcap")
    data = (work / "seed.mcap").read_bytes()
    assert check_mcap(data, "seed").ok
    return data


@st.composite
def mutated(draw: st.DrawFn, seed: bytes) -> bytes:
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "cut", "insert", "overwrite", "head"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "cut":
            del data[at:]
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        elif op == "overwrite":
            chunk = draw(st.binary(min_size=1, max_size=64))
            data[at : at + len(chunk)] = chunk
        elif data:  # damage the record heads near the start (header, schemas, channels)
            data[draw(st.integers(0, min(len(data), 600) - 1))] = draw(st.integers(0, 255))
    return bytes(data)


def _only_phri_errors(call: Any, *args: Any) -> Any:
    try:
        return call(*args)
    except PhriDataError:
        return None


@FUZZ
@given(data=st.data())
def test_mcap_readers_raise_only_phri_data_errors(seed_mcap: bytes, data: st.DataObject) -> None:
    blob = data.draw(mutated(seed_mcap))
    check = _only_phri_errors(check_mcap, blob, "fuzz", BASE_TOPICS, "ros2")
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.mcap", Path(tmp) / "out.mcap"
        src.write_bytes(blob)
        report = _only_phri_errors(recover_mcap, src, dst)
        if report is not None:  # whatever was salvaged is a valid, indexed MCAP
            assert check_mcap(dst.read_bytes(), "recovered").ok
        _only_phri_errors(decode_session, src)
    if check is not None and check.ok:
        assert blob.endswith(b"\x89MCAP0\r\n")


@settings(max_examples=40, deadline=None, derandomize=True)
@given(blob=st.binary(max_size=2048))
def test_random_bytes_are_not_an_mcap(blob: bytes) -> None:
    check = check_mcap(blob, "random")
    assert not check.ok or blob.startswith(b"\x89MCAP0\r\n")


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
FIELD_VALUES = {
    "format_version": st.sampled_from(
        ["1.0.0", "1.9.3", "2.0.0", "2.4.1", "3.0.0", "0.1.0", "1.0", "x"]
    )
    | JSON,
    "files": st.dictionaries(
        st.sampled_from(["tables/sessions.parquet", "../x", "/abs", "a\\b", "./a", ""])
        | st.text(max_size=10),
        st.fixed_dictionaries({"sha256": st.sampled_from(["0" * 64, "z"]) | JSON, "bytes": JSON})
        | JSON,
        max_size=3,
    )
    | JSON,
    "sessions": st.lists(st.sampled_from(["a", "a", "../b", ""]) | JSON, max_size=3) | JSON,
    "name": JSON,
    "created_by": JSON,
    "generator": JSON,
    "file_table": st.fixed_dictionaries(
        {
            "path": st.sampled_from(["tables/files.parquet", "../x", "", "dataset.json"]) | JSON,
            "sha256": st.sampled_from(["0" * 64, "z"]) | JSON,
            "bytes": JSON,
        }
    )
    | JSON,
    "session_count": JSON,
    "file_count": JSON,
}


@settings(max_examples=80, deadline=None, derandomize=True)
@given(
    obj=st.fixed_dictionaries({}, optional=FIELD_VALUES) | JSON,
    raw=st.none() | st.binary(max_size=200),
)
def test_manifest_readers_raise_only_phri_data_errors(obj: Any, raw: bytes | None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "dataset.json"
        path.write_bytes(raw if raw is not None else json.dumps(obj).encode())
        _only_phri_errors(read_manifest, tmp)
        _only_phri_errors(open_intact, tmp)
        lenient_manifest(tmp)  # never raises: reports problems instead


ATHERIS_HARNESS = textwrap.dedent(
    """
    import sys
    import mcap.reader, numpy, zstandard  # imported first: only phri_data is instrumented
    import atheris
    with atheris.instrument_imports(include=["phri_data.datasets"]):
        from phri_data.store.mcapfile.check import check_mcap
        from phri_data.errors import PhriDataError

    def one(data: bytes) -> None:
        try:
            check_mcap(data, "atheris")
        except PhriDataError:
            pass

    atheris.Setup(sys.argv, one)
    atheris.Fuzz()
    """
)


def test_atheris_coverage_guided_check_mcap(seed_mcap: bytes, tmp_path: Path) -> None:
    pytest.importorskip("atheris")
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    (corpus / "seed.mcap").write_bytes(seed_mcap)
    result = subprocess.run(
        [
            sys.executable,
            "-c",
            ATHERIS_HARNESS,
            "-max_total_time=3",
            "-runs=20000",
            "-seed=1",
            f"-max_len={len(seed_mcap) + 64}",
            str(corpus),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
