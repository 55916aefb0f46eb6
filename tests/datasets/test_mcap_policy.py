"""Damage and policy: `check_mcap` tells a valid MCAP that lacks what the project's writer always
writes (here: a Statistics record) from a damaged one, and `phri dataset verify` still holds its
own session files to that policy (a problem, exit status 1) until `repair` rebuilds them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from bad_corpus import S0, rehash
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from phri_data.cli.main import main
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import BASE_TOPICS, Problem, verify_dataset
from phri_data.store.mcapfile.check import check_mcap

SESSION = f"sessions/{S0}.mcap"


def _without_statistics(src: Path, dst: Path) -> None:
    """Rewrite ``src`` with the mcap library's writer, every record kept but no Statistics."""
    with src.open("rb") as f, dst.open("wb") as out:
        reader = make_reader(f)
        header = reader.get_header()
        writer = Writer(out, compression=CompressionType.ZSTD, use_statistics=False)
        writer.start(profile=header.profile, library=header.library)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {
            sid: writer.register_schema(s.name, s.encoding, s.data)
            for sid, s in sorted(summary.schemas.items())
        }
        channels = {
            cid: writer.register_channel(
                ch.topic, ch.message_encoding, schemas.get(ch.schema_id, 0), dict(ch.metadata)
            )
            for cid, ch in sorted(summary.channels.items())
        }
        for _, channel, m in reader.iter_messages(log_time_order=False):
            writer.add_message(channels[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        writer.finish()  # type: ignore[no-untyped-call]


@pytest.fixture()
def no_statistics(small: Path, tmp_path: Path) -> Path:
    """The small dataset with session S0's MCAP rewritten without a Statistics record (the
    manifest updated to match, so only the missing record is wrong)."""
    ds = tmp_path / "ds"
    shutil.copytree(small, ds)
    _without_statistics(small / SESSION, ds / SESSION)
    rehash(ds, SESSION)
    return ds


def test_a_missing_statistics_record_is_policy_not_damage(no_statistics: Path) -> None:
    data = (no_statistics / SESSION).read_bytes()
    check = check_mcap(data, SESSION, BASE_TOPICS, profile="ros2")
    assert check.valid and check.problems == []
    assert check.policy == ["summary has no Statistics record"]
    assert not check.ok and check.findings == check.policy
    assert check.message_counts["/joint_states"] == 3000  # 3 s at 1 kHz, every message kept


def test_verify_holds_its_own_session_files_to_the_policy(
    no_statistics: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = verify_dataset(no_statistics)
    assert report.problems == [Problem(SESSION, "summary has no Statistics record")]
    assert main(["dataset", "verify", str(no_statistics), "--quiet"]) == 1
    assert f"{SESSION}: summary has no Statistics record" in capsys.readouterr().out
    repaired = repair_dataset(no_statistics)
    assert not repaired.unfixed
    assert any(
        rel == SESSION and "summary has no Statistics record" in what
        for rel, what in repaired.actions
    )
    assert verify_dataset(no_statistics).ok
