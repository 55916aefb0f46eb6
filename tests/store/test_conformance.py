"""The MCAP conformance suite (foxglove/mcap, ``tests/conformance``) against the storage layer.

The suite's 416 valid files are generated once per test session by its own generator, vendored
in ``tests/conformance/`` (``scripts/generate-inputs.ts`` with @mcap/core and tsx from
``npm ci --prefix tests/foxglove``); ``tests/conformance/data.sha256`` holds the sha256 of every
original (the Git LFS pointers of foxglove/mcap), so the generated files are the suite's own.
What each file holds comes from the generator's inputs (``scripts/list-expected.ts``).

For every file: `scan_mcap` reads exactly its messages (topic, log time, payload, in file
order), `recover_mcap` writes a file holding exactly the same messages, and `check_mcap` finds
no damage, only the policy findings the file's features predict (a file without a Statistics
record: "summary has no Statistics record", ...). The project's own files, a recorded session
and its rebuild, have neither. Skipped without node or the npm packages (failed instead where
``PHRI_REQUIRE_TEST_TOOLS=1``).
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import pytest
from mcap.reader import make_reader

from phri_data.cli.main import main
from phri_data.datasets.integrity.verify import BASE_TOPICS, verify_dataset
from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.mcapfile.recovery import recover_mcap
from phri_data.store.mcapfile.scan import scan_mcap

TESTS = Path(__file__).resolve().parents[1]
CONFORMANCE = TESTS / "conformance"
FOXGLOVE = TESTS / "foxglove"
TSX = FOXGLOVE / "node_modules" / "tsx" / "dist" / "cli.mjs"

Message = tuple[str, int, int, int, bytes]
"""(topic, log time, publish time, sequence, payload)."""


@dataclass(frozen=True)
class Variant:
    """One file of the suite and what its generator wrote into it."""

    file: str
    features: frozenset[str]
    records: list[dict[str, Any]]

    def messages(self) -> list[Message]:
        topics = {r["id"]: r["topic"] for r in self.records if r["type"] == "Channel"}
        return [
            (
                topics[r["channelId"]],
                int(r["logTime"]),
                int(r["publishTime"]),
                r["sequence"],
                bytes(r["data"]),
            )
            for r in self.records
            if r["type"] == "Message"
        ]

    def of_type(self, kind: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["type"] == kind]

    def expected_policy(self) -> list[str]:
        """The policy findings `check_mcap` must report, from the file's features (the
        generator's TestFeatures: ch chunks, mx message indexes, st statistics, rsh / rch
        repeated schemas / channels, ax / mdx attachment / metadata indexes, chx chunk indexes,
        sum summary offsets, pad padded records)."""
        f, kinds = self.features, {r["type"] for r in self.records}
        out = []
        if "ch" in f and "Message" in kinds and "mx" not in f:
            out.append("chunk at byte N has no message indexes")
        if not f & {"st", "rsh", "rch", "ax", "mdx", "chx"}:  # nothing in the summary
            return [*out, "no summary section (unindexed file)"]
        wanted = {
            "summary has no Statistics record": "st" not in f,
            "no summary offset section": "sum" not in f,
            "summary has no Channel records": "Message" in kinds and "rch" not in f,
            "summary has no Schema records": "Schema" in kinds and "rsh" not in f,
            "summary has no chunk indexes": "ch" in f and "chx" not in f,
            "summary has no attachment indexes": "Attachment" in kinds and "ax" not in f,
            "summary has no metadata indexes": "Metadata" in kinds and "mdx" not in f,
        }
        return sorted(out + [text for text, applies in wanted.items() if applies])


@dataclass(frozen=True)
class Suite:
    data: Path
    variants: list[Variant]


def _tsx(node: str, work: Path, *args: str) -> str:
    run = subprocess.run(
        [node, str(TSX), *args], cwd=work, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    return run.stdout


@pytest.fixture(scope="module")
def suite(
    tmp_path_factory: pytest.TempPathFactory, missing_tool: Callable[[str], NoReturn]
) -> Suite:
    """The suite generated into a temporary folder (the vendored scripts beside a link to
    tests/foxglove's node_modules), and the generator's inputs of each file."""
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        missing_tool("node not found: install Node.js >= 20 to generate the conformance suite")
    if not TSX.is_file() or not (FOXGLOVE / "node_modules" / "@mcap" / "core").is_dir():
        missing_tool(f"{FOXGLOVE}/node_modules incomplete: run `npm ci --prefix tests/foxglove`")
    work = tmp_path_factory.mktemp("conformance")
    for part in ("scripts", "variants", "util"):
        shutil.copytree(CONFORMANCE / part, work / part)
    (work / "node_modules").symlink_to(FOXGLOVE / "node_modules", target_is_directory=True)
    _tsx(node, work, "scripts/generate-inputs.ts", "--data-dir", str(work / "data"))
    listed = json.loads(_tsx(node, work, "scripts/list-expected.ts"))
    variants = [Variant(v["file"], frozenset(v["features"]), v["records"]) for v in listed]
    return Suite(work / "data", variants)


def test_the_generator_writes_the_suite_byte_for_byte(suite: Suite) -> None:
    want = dict(
        reversed(line.split("  ", 1))  # type: ignore[misc]
        for line in (CONFORMANCE / "data.sha256").read_text().splitlines()
    )
    got = {
        p.relative_to(suite.data).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in suite.data.rglob("*.mcap")
    }
    assert len(want) == 416 and got == want
    assert sorted(v.file for v in suite.variants) == sorted(want)


def test_the_scanner_reads_every_file_exactly(suite: Suite) -> None:
    for v in suite.variants:
        scan = scan_mcap(suite.data / v.file)
        assert scan.complete and not scan.problems and not scan.damaged_chunks, v.file
        expected: dict[str, list[tuple[int, bytes]]] = {}
        for topic, log_time, _, _, payload in v.messages():
            expected.setdefault(topic, []).append((log_time, payload))
        assert scan.messages == expected, v.file
        assert scan.metadata == {r["name"]: r["metadata"] for r in v.of_type("Metadata")}, v.file
        attachments = [(a.name, a.media_type, a.data) for a in scan.attachments]
        assert attachments == [
            (r["name"], r["mediaType"], bytes(r["data"])) for r in v.of_type("Attachment")
        ], v.file


def _messages(path: Path) -> list[Message]:
    with path.open("rb") as f:
        return [
            (ch.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data))
            for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
        ]


def test_recovery_rebuilds_every_file_with_the_same_messages(suite: Suite, tmp_path: Path) -> None:
    out = tmp_path / "rebuilt.mcap"
    for v in suite.variants:
        report = recover_mcap(suite.data / v.file, out)
        assert report.lossless and not report.problems, v.file
        assert _messages(out) == v.messages(), v.file
        check = check_mcap(out.read_bytes(), v.file)
        assert check.valid, (v.file, check.problems)


def test_the_check_finds_no_damage_and_the_predicted_policy(suite: Suite) -> None:
    policy_files = 0
    for v in suite.variants:
        check = check_mcap((suite.data / v.file).read_bytes(), v.file)
        assert check.problems == [], (v.file, check.problems)
        policy = sorted(re.sub(r"byte \d+", "byte N", p) for p in check.policy)
        assert policy == v.expected_policy(), v.file
        policy_files += bool(policy)
        counts: dict[str, int] = {}
        for topic, *_ in v.messages():
            counts[topic] = counts.get(topic, 0) + 1
        assert {t: k for t, k in check.message_counts.items() if k} == counts, v.file
        assert check.metadata == {r["name"]: r["metadata"] for r in v.of_type("Metadata")}
        assert check.attachments == tuple(r["name"] for r in v.of_type("Attachment"))
    assert policy_files == 398  # only the 18 files with every index and a statistics record pass


def test_the_projects_own_files_have_neither_damage_nor_policy_findings(tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    args = ["record", "--task", "cup", "--learner", "none", "--sessions", "1", "--duration", "2"]
    assert main([*args, "--seed", "0", "--out", str(ds), "--quiet"]) == 0
    session = next((ds / "sessions").glob("*.mcap"))
    check = check_mcap(session.read_bytes(), session.name, BASE_TOPICS, profile="ros2")
    assert check.ok and not check.problems and not check.policy
    rebuilt = tmp_path / "rebuilt.mcap"
    assert recover_mcap(session, rebuilt).lossless
    again = check_mcap(rebuilt.read_bytes(), rebuilt.name, profile="ros2")
    assert again.findings == [] and again.message_counts == check.message_counts
    report = verify_dataset(ds)
    assert report.ok and not report.notes
