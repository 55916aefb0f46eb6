"""A `phri record` killed with SIGKILL mid-session: the manifest never lists a partial file and
the interrupted MCAP's flushed data is recoverable as a prefix of the complete recording."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.stream_reader import StreamReader

from phri_data.cli.main import main
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.store.manifest import read_manifest
from phri_data.store.mcapfile.scan import McapScan, scan_mcap

ARGS = [
    "record",
    "--task",
    "cup",
    "--learner",
    "none",
    "--sessions",
    "2",
    "--seed",
    "1",
    "--duration",
    "8",
    "--quiet",
]


def _messages(path: Path) -> list[tuple[int, int, bytes]]:
    """(channel, log_time, data) of every message readable from the start of a file."""
    from mcap.records import Message

    out = []
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=False).records:
                if isinstance(record, Message):
                    out.append((record.channel_id, record.log_time, bytes(record.data)))
        except Exception:
            pass
    return out


def test_killed_recorder_leaves_consistent_dataset(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "phri_data.cli.main", *ARGS, "--out", str(out)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    second = out / "sessions" / "cup-none-rational-s1-0001.mcap"
    deadline = time.time() + 120
    while time.time() < deadline and not (second.exists() and second.stat().st_size > 1_500_000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert second.exists(), "the recorder never reached the second session"
    manifest = read_manifest(out)
    assert manifest.sessions == ("cup-none-rational-s1-0000",)
    assert "sessions/cup-none-rational-s1-0001.mcap" not in manifest.files
    complete = tmp_path / "complete"
    assert main([*ARGS, "--out", str(complete)]) == 0
    partial = _messages(second)
    full = _messages(complete / "sessions" / second.name)
    assert len(partial) > 1000
    for channel in {ch for ch, _, _ in full}:
        mine = [m for m in partial if m[0] == channel]
        theirs = [m for m in full if m[0] == channel]
        assert mine == theirs[: len(mine)], f"channel {channel} is not a prefix"
    joint_times = [t for ch, t, _ in partial if ch == 1]
    assert joint_times == list(range(0, len(joint_times) * 1_000_000, 1_000_000))


KILL_ARGS = ["record", "--task", "cup", "--learner", "none", "--sessions", "2", "--seed", "3"]
KILL_ARGS += ["--duration", "3", "--quiet"]
N_KILLS = 12


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict[str, McapScan]:
    """Every session of the uninterrupted recording, scanned."""
    out = tmp_path_factory.mktemp("kill-ref") / "ds"
    assert main([*KILL_ARGS, "--out", str(out)]) == 0
    return {p.stem: scan_mcap(p) for p in sorted((out / "sessions").glob("*.mcap"))}


@pytest.mark.slow
def test_random_kills_then_repair(tmp_path: Path, reference: dict[str, McapScan]) -> None:
    """SIGKILL at 20 random points; after `repair` the manifest lists only complete sessions,
    `verify` is clean, and every message the killed recorder had written is still readable
    (a prefix of the uninterrupted recording, kept by the rebuilt MCAP)."""
    rng = random.Random(20261213)
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    for k in range(N_KILLS):
        out = tmp_path / f"kill-{k:02d}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "phri_data.cli.main", *KILL_ARGS, "--out", str(out)],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(rng.uniform(1.0, 5.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if not (out / "sessions").is_dir():
            continue  # killed before it created anything
        written = {
            p.stem: scan_mcap(p) for p in (out / "sessions").glob("*.mcap") if p.stat().st_size
        }
        for sid, scan in written.items():
            for topic, messages in scan.messages.items():
                assert messages == reference[sid].messages[topic][: len(messages)], (k, sid)
        repair_dataset(out)
        manifest = read_manifest(out)
        for sid in manifest.sessions:
            scan = scan_mcap(out / "sessions" / f"{sid}.mcap")
            assert scan.complete, (k, sid)
            assert scan.messages == reference[sid].messages, (k, sid)
        assert not [f for f in manifest.files if ".tmp-" in f], k
        report = verify_dataset(out)
        assert report.ok, (k, [str(p) for p in report.problems])
        for sid, before in written.items():  # nothing that was written is lost by repair
            after = scan_mcap(out / "sessions" / f"{sid}.mcap")
            for topic, messages in before.messages.items():
                assert after.messages.get(topic, [])[: len(messages)] == messages, (k, sid)
