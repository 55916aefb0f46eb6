"""The /human/advice channel (added in 1.5.0): every new session file has it, and a session
file without it (an older format's) still passes `check_session_mcap`; other channels stay
required (the feedback channels of 2.1.0 appear only with feedback)."""

from __future__ import annotations

from pathlib import Path

import pytest

from phri_data.datasets.integrity.verify import EXPECTED_TOPICS, check_session_mcap
from phri_data.recorders import mcap_chunks, mcap_writer
from phri_data.recorders.config import SessionConfig
from phri_data.recorders.session import run_session
from phri_data.schema.topics import DEFERRED_TOPICS, OPTIONAL_TOPICS, TOPICS


def _record(path: Path) -> bytes:
    cfg = SessionConfig(
        session_id="cup-none-rational-s0-0000",
        index=0,
        task="cup",
        learner="none",
        human="rational",
        seed=0,
        duration_s=0.5,
    )
    run_session(cfg, path)
    return path.read_bytes()


def test_a_new_file_has_every_channel(tmp_path: Path) -> None:
    check = check_session_mcap(_record(tmp_path / "new.mcap"), "new.mcap")
    assert check.ok, check.findings
    assert "/human/advice" in check.topics
    assert set(EXPECTED_TOPICS) - set(check.topics) == DEFERRED_TOPICS  # no feedback recorded
    assert {"/human/advice"} | DEFERRED_TOPICS == OPTIONAL_TOPICS


@pytest.mark.parametrize(
    ("left_out", "finding"),
    [
        ("/human/advice", None),
        ("/plan/deformed", "channel /plan/deformed (nav_msgs/msg/Path) is missing"),
    ],
)
def test_only_an_optional_channel_may_be_missing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, left_out: str, finding: str | None
) -> None:
    """A file written by a writer whose topic table lacks one channel (as 1.4.0's lacked
    /human/advice)."""
    older = tuple(t for t in TOPICS if t.name != left_out)
    monkeypatch.setattr(mcap_writer, "TOPICS", older)
    monkeypatch.setattr(mcap_chunks, "TOPICS", older)
    check = check_session_mcap(_record(tmp_path / "old.mcap"), "old.mcap")
    assert left_out not in check.topics
    assert check.findings == ([] if finding is None else [finding])
