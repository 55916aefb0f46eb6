"""The feedback topics in a session MCAP (format 2.1.0): written by SessionMcapWriter, read back
exactly by the codec and by independent readers (mcap + mcap_ros2, `rerun mcap check`, the
dataset verifier), and absent, byte for byte, from a session without feedback."""

from __future__ import annotations

import dataclasses
import os
import shutil
import struct
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from twin_writer import twin_writer

from phri_data.datasets.integrity.verify import check_session_mcap
from phri_data.errors import RecorderError, SchemaError
from phri_data.recorders import mcap_chunks, mcap_writer
from phri_data.recorders.sink import write_feedback
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.feedback import (
    EStopRecord,
    Feedback,
    feedback_time_ns,
)
from phri_data.schema.feedback_codec import FEEDBACK_TOPICS, decode_feedback
from phri_data.schema.records import EventRecord, StepBlock
from phri_data.schema.topics import DEFERRED_TOPICS, TOPICS
from phri_data.store.mcapfile.recovery import recover_mcap

MakeFeedback = Callable[..., list[Feedback]]
RERUN = shutil.which("rerun")


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _steps(t0_ms: int, n: int, rng: np.random.Generator) -> StepBlock:
    quat = rng.normal(size=(n, 4))
    return StepBlock(
        t_ns=(t0_ms + np.arange(n, dtype=np.int64)) * 1_000_000,
        q_rad=rng.uniform(-3, 3, (n, 7)),
        qd_rad_s=rng.normal(size=(n, 7)),
        tau_cmd_Nm=rng.normal(size=(n, 7)),
        ee_pos_world_m=rng.normal(size=(n, 3)),
        ee_quat_world_xyzw=quat / np.linalg.norm(quat, axis=1, keepdims=True),
        wrench_ee_N=rng.normal(size=(n, 6)),
        tau_human_Nm=rng.normal(size=(n, 7)),
    )


def write_session(path: Path, kin: ArmKinematics, feedback: list[Feedback]) -> Path:
    """14 s of steps with one event per second and each feedback record written once the
    steps have passed its feedback time (as the session loop writes them)."""
    rng = np.random.default_rng(0)
    pending = sorted(feedback, key=feedback_time_ns)
    with twin_writer(path, kin, {"session_id": "s0"}) as w:
        for sec in range(14):
            w.write_steps(_steps(1000 * sec, 1000, rng))
            w.write_event(EventRecord(t_ns=sec * 10**9, kind="replan", detail={"index": sec}))
            while pending and feedback_time_ns(pending[0]) < (sec + 1) * 10**9:
                write_feedback(w, pending.pop(0))
            w.flush()
    assert not pending
    return path


@pytest.fixture(scope="module")
def with_feedback(
    tmp_path_factory: pytest.TempPathFactory, kin: ArmKinematics, make_feedback: MakeFeedback
) -> tuple[Path, list[Feedback]]:
    records = make_feedback(seed=1)
    return write_session(tmp_path_factory.mktemp("fb") / "s0.mcap", kin, records), records


def test_records_round_trip_through_the_file(with_feedback: tuple[Path, list[Feedback]]) -> None:
    path, records = with_feedback
    got: list[tuple[int, Feedback]] = []
    with path.open("rb") as f:
        reader = make_reader(f)
        for _, channel, msg in reader.iter_messages(topics=list(FEEDBACK_TOPICS.values())):
            got.append((msg.log_time, decode_feedback(channel.topic, msg.data)))
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert [t for t, _ in got] == [feedback_time_ns(r) for r in records]
    for (_, back), rec in zip(got, records, strict=True):
        assert type(back) is type(rec)
        for field in dataclasses.fields(rec):
            a, b = getattr(back, field.name), getattr(rec, field.name)
            assert np.array_equal(a, b) and np.asarray(a).dtype == np.asarray(b).dtype
    ids = {c.topic: c.id for c in summary.channels.values()}
    names = [t.name for t in TOPICS]
    assert all(ids[name] == names.index(name) + 1 for name in FEEDBACK_TOPICS.values())
    counts = summary.statistics.channel_message_counts
    assert counts[ids["/human/comparison"]] == 2 and counts[ids["/human/estop"]] == 1


def test_independent_readers_accept_the_file(with_feedback: tuple[Path, list[Feedback]]) -> None:
    path, _ = with_feedback
    with path.open("rb") as f:  # no summary: the Channel records between the chunks
        streamed = {
            ch.topic: dec.data
            for _, ch, _, dec in NonSeekingReader(
                f, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages(topics=["/human/demonstration"])
        }
    assert '"t_start_ns":2000000000' in streamed["/human/demonstration"]
    check = check_session_mcap(path.read_bytes(), path.name)
    assert check.ok, check.findings
    assert set(check.topics) >= DEFERRED_TOPICS


@pytest.mark.skipif(RERUN is None, reason="rerun CLI not installed")
def test_rerun_mcap_check_passes(with_feedback: tuple[Path, list[Feedback]]) -> None:
    assert RERUN is not None
    path, _ = with_feedback
    out = subprocess.run(
        [RERUN, "mcap", "check", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
        stdin=subprocess.DEVNULL,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "/human/comparison" in out.stdout


def test_without_feedback_the_file_is_the_2_0_0_bytes(
    tmp_path: Path, kin: ArmKinematics, monkeypatch: pytest.MonkeyPatch
) -> None:
    new = write_session(tmp_path / "new.mcap", kin, [])
    with new.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert not DEFERRED_TOPICS & {c.topic for c in summary.channels.values()}
    older = tuple(t for t in TOPICS if t.name not in DEFERRED_TOPICS)  # 2.0.0's topic table
    monkeypatch.setattr(mcap_writer, "TOPICS", older)
    monkeypatch.setattr(mcap_chunks, "TOPICS", older)
    old = write_session(tmp_path / "old.mcap", kin, [])
    assert new.read_bytes() == old.read_bytes()


def test_bad_feedback_names_the_file_and_field(
    tmp_path: Path, kin: ArmKinematics, make_feedback: MakeFeedback
) -> None:
    stop = next(r for r in make_feedback() if isinstance(r, EStopRecord))
    path = tmp_path / "bad.mcap"
    with twin_writer(path, kin) as w:
        with pytest.raises(SchemaError, match=r"bad\.mcap: EStopRecord\.reason = 'bored'"):
            w.write_estop(dataclasses.replace(stop, reason="bored"))
        w.write_estop(stop)
        with pytest.raises(RecorderError, match="earlier than the last one"):
            w.write_estop(dataclasses.replace(stop, index=1, t_ns=stop.t_ns - 1))
    assert check_session_mcap(path.read_bytes(), path.name).ok


def test_a_file_that_lost_its_summary_recovers_every_feedback_message(
    with_feedback: tuple[Path, list[Feedback]], tmp_path: Path
) -> None:
    """The Channel records written between chunks are what a crashed file's recovery (no
    summary to read them from) finds the feedback channels by."""
    path, records = with_feedback
    data = path.read_bytes()
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 20)[0]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:summary_start])
    out = tmp_path / "recovered.mcap"
    recover_mcap(cut, out)
    with out.open("rb") as f:
        got = [
            decode_feedback(channel.topic, msg.data)
            for _, channel, msg in make_reader(f).iter_messages(
                topics=list(FEEDBACK_TOPICS.values()), log_time_order=True
            )
        ]
    assert [type(r) for r in got] == [type(r) for r in records]
    assert [feedback_time_ns(r) for r in got] == [feedback_time_ns(r) for r in records]
    assert check_session_mcap(out.read_bytes(), out.name).ok
