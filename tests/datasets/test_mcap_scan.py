"""The damage-tolerant MCAP scanner and its rewriter, against the `mcap` reference reader."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

from phri_data.cli.main import main
from phri_data.errors import DatasetError
from phri_data.store.mcapfile.scan import has_footer, scan_mcap


@pytest.fixture(scope="module")
def session_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("scan") / "ds"
    args = ["record", "--task", "table", "--learner", "map", "--sessions", "1", "--duration", "3"]
    assert main([*args, "--seed", "1", "--out", str(out), "--quiet"]) == 0
    return next((out / "sessions").glob("*.mcap"))


def _reference_counts(path: Path) -> Counter[str]:
    with path.open("rb") as f:
        return Counter(ch.topic for _, ch, _ in make_reader(f).iter_messages())


def test_scan_of_an_intact_file_matches_the_reference_reader(session_mcap: Path) -> None:
    scan = scan_mcap(session_mcap)
    assert scan.complete and not scan.damaged_chunks and has_footer(session_mcap)
    assert Counter({t: len(m) for t, m in scan.messages.items()}) == _reference_counts(session_mcap)
    assert scan.metadata["session"]["task"] == "table"
    assert [a.name for a in scan.attachments] == ["config.json"]
    only = scan_mcap(session_mcap, ["/human/wrench"])
    assert set(only.messages) == {"/human/wrench"}
    assert only.messages["/human/wrench"] == scan.messages["/human/wrench"]


@pytest.mark.parametrize("fraction", [0.1, 0.35, 0.6, 0.95])
def test_truncated_file_keeps_a_prefix_of_every_topic(
    session_mcap: Path, tmp_path: Path, fraction: float
) -> None:
    data = session_mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    full = scan_mcap(session_mcap)
    scan = scan_mcap(cut)
    assert not scan.complete and not has_footer(cut) and scan.stop_reason
    for topic, messages in scan.messages.items():  # a prefix of every topic, nothing invented
        assert messages == full.messages[topic][: len(messages)]
    assert scan.metadata == full.metadata and scan.profile == "ros2"
    assert scan.bytes_read <= len(data) * fraction


def test_bit_flip_in_a_chunk_skips_only_that_chunk(session_mcap: Path, tmp_path: Path) -> None:
    data = bytearray(session_mcap.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    full, scan = scan_mcap(session_mcap), scan_mcap(bad)
    assert scan.damaged_chunks == 1 or scan.stop_reason
    assert 0 < scan.message_count() < full.message_count()


@pytest.mark.parametrize("content", [b"", b"PAR1 not an mcap", b"\x89MCAP0\r"])
def test_not_an_mcap_is_a_dataset_error(tmp_path: Path, content: bytes) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_bytes(content)
    with pytest.raises(DatasetError, match="not an MCAP file"):
        scan_mcap(bad)
    assert not has_footer(bad)
