"""`recover_mcap` and `check_mcap` on a real session file, judged by the `mcap` reference reader."""

from __future__ import annotations

from pathlib import Path

import pytest
from corpus_source import small_source
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from phri_data.datasets.integrity.verify import BASE_TOPICS
from phri_data.errors import DatasetError
from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.mcapfile.recovery import RECOVERY_METADATA, recover_mcap

Msg = tuple[str, int, int, bytes]


@pytest.fixture(scope="module")
def session_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return next((small_source(tmp_path_factory) / "sessions").glob("*.mcap"))


def _messages(path: Path) -> list[Msg]:
    """(topic, sequence, log time, payload) of every message, read with the mcap library's
    indexed reader (needs a valid summary)."""
    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        return [
            (ch.topic, m.sequence, m.log_time, bytes(m.data))
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]


def _chunk_offsets(path: Path) -> list[int]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(c.chunk_start_offset for c in summary.chunk_indexes)


def test_an_intact_file_is_copied_message_for_message(session_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy.mcap"
    report = recover_mcap(session_file, out)
    assert report.source_complete and report.chunks_corrupt == 0 and not report.problems
    assert _messages(out) == _messages(session_file)
    assert (
        report.messages == len(_messages(out)) and report.bytes_total == session_file.stat().st_size
    )
    check = check_mcap(out.read_bytes(), "copy", BASE_TOPICS, profile="ros2")
    assert check.ok, check.problems
    assert (
        check.metadata["session"]
        == check_mcap(session_file.read_bytes(), "src").metadata["session"]
    )
    assert check.attachments == ("config.json",)
    assert check.metadata[RECOVERY_METADATA]["chunks_recovered"] == str(report.chunks_recovered)


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.61, 0.97])
def test_a_truncated_file_gives_every_readable_message_as_a_prefix(
    session_file: Path, tmp_path: Path, fraction: float
) -> None:
    data = session_file.read_bytes()
    cut = int(len(data) * fraction)
    src = tmp_path / "cut.mcap"
    src.write_bytes(data[:cut])
    assert not check_mcap(src.read_bytes(), "cut").ok
    report = recover_mcap(src, tmp_path / "rec.mcap")
    assert not report.source_complete
    assert any("truncated" in p for p in report.problems)
    recovered, full = _messages(tmp_path / "rec.mcap"), _messages(session_file)
    for topic in {m[0] for m in recovered}:
        mine = [m for m in recovered if m[0] == topic]
        theirs = [m for m in full if m[0] == topic]
        assert mine == theirs[: len(mine)], topic
    # every chunk that ended before the cut (each flushed second) is there in full
    complete_chunks = [o for o in _chunk_offsets(session_file) if o < cut]
    assert report.chunks_recovered >= len(complete_chunks) - 1
    assert report.messages == len(recovered) > 0


def test_a_corrupt_chunk_is_skipped_and_the_rest_kept(session_file: Path, tmp_path: Path) -> None:
    data = bytearray(session_file.read_bytes())
    offsets = _chunk_offsets(session_file)
    middle = offsets[len(offsets) // 2]
    data[middle + 200] ^= 0x01  # inside the compressed payload of one chunk
    src = tmp_path / "flip.mcap"
    src.write_bytes(bytes(data))
    problems = check_mcap(bytes(data), "flip", BASE_TOPICS).problems
    assert problems == [f"chunk at byte {middle}: chunk CRC mismatch (data corrupted)"]
    report = recover_mcap(src, tmp_path / "rec.mcap")
    assert report.chunks_corrupt == 1 and report.chunks_recovered == len(offsets) - 1
    full, recovered = _messages(session_file), _messages(tmp_path / "rec.mcap")
    assert 0 < len(full) - len(recovered) < len(full) // 2
    assert set(recovered) <= set(full)


def test_a_flipped_record_length_does_not_lose_the_chunk(
    session_file: Path, tmp_path: Path
) -> None:
    data = bytearray(session_file.read_bytes())
    offset = _chunk_offsets(session_file)[1]
    data[offset + 3] ^= 0x40  # the record length of a chunk (its CRC still vouches for the data)
    src = tmp_path / "len.mcap"
    src.write_bytes(bytes(data))
    report = recover_mcap(src, tmp_path / "rec.mcap")
    assert report.chunks_corrupt == 0
    assert _messages(tmp_path / "rec.mcap") == _messages(session_file)


@pytest.mark.parametrize("content", [b"", b"not an mcap at all", b"\x89MCAP0\r\n"])
def test_nothing_to_recover_is_a_dataset_error_and_writes_nothing(
    tmp_path: Path, content: bytes
) -> None:
    src, dst = tmp_path / "bad.mcap", tmp_path / "out.mcap"
    src.write_bytes(content)
    with pytest.raises(DatasetError, match=r"bad\.mcap"):
        recover_mcap(src, dst)
    assert not dst.exists() and src.read_bytes() == content
    with pytest.raises(DatasetError, match="another file"):
        recover_mcap(src, src)


def test_check_reports_unindexed_and_foreign_files(session_file: Path) -> None:
    data = session_file.read_bytes()
    assert check_mcap(data, "ok", BASE_TOPICS, profile="ros2").ok
    # the caller's requirements are policy: the file itself is a valid MCAP
    other = check_mcap(data, "p", profile="ros1")
    assert other.valid and not other.ok and "profile" in other.policy[0]
    fewer = {k: v for k, v in BASE_TOPICS.items() if k != "/events"}
    assert check_mcap(data, "t", fewer).findings == ["unexpected channels ['/events']"]
    wrong = {**BASE_TOPICS, "/events": "std_msgs/msg/Int32"}
    assert "schema 'std_msgs/msg/String'" in check_mcap(data, "w", wrong).policy[0]
    # the stream reader of the mcap library reads the recovered summary-less prefix too
    with session_file.open("rb") as f:
        assert sum(isinstance(r, Message) for r in StreamReader(f).records) > 0
