"""Every kind of MCAP the project writes opens in Foxglove's own reader stack, an independent
client: ``tests/foxglove/read_mcap.mjs`` (@mcap/core McapIndexedReader with @mcap/support's
decompression, @foxglove/rosmsg schema parsing, @foxglove/rosmsg2-serialization CDR decoding)
reads every message of every file through the chunk and message indexes, and its messages per
topic must be what the Python scan (`scan_mcap`, file order, no index) finds.

Covered: simulated sessions of every task and learner kind over many seeds (the three sessions
an older writer cut with a chunk end time before its last message included), imported CoRL 2017
and HRI 2018 study sessions, files rebuilt by `phri dataset repair` (a killed recording, and each
damage of `chunk_damage`), merged and split datasets, a session with feedback. Needs node and
``npm ci --prefix tests/foxglove``; skipped (saying so) without them.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import pytest
from bad_corpus import rehash
from chunk_damage import DAMAGE
from test_feedback_tables import with_feedback

from phri_data.cli.main import main
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.schema.feedback import Feedback
from phri_data.store.mcapfile.scan import scan_mcap

FOXGLOVE = Path(__file__).resolve().parents[1] / "foxglove"
SCRIPT = FOXGLOVE / "read_mcap.mjs"

SIMULATED = {
    # (task, learner, human, seed, sessions, duration s): short sessions, many participants
    "table-map": ("table", "map", "rational", 0, 3, 3.0),
    "laptop-map": ("laptop", "map", "rational", 5, 1, 4.5),
    "cup-map": ("cup", "map", "rational", 7, 1, 5.5),
    "cup-none": ("cup", "none", "rational", 1, 4, 2.0),
    "human-qmdp": ("human", "qmdp", "rational", 2, 2, 2.0),
    "cup-table-onefeat": ("cup-table", "map-onefeat", "rational", 3, 2, 2.0),
    "laptop-none-novice": ("laptop", "none", "novice", 8, 2, 2.0),
    "transport-gp-q": ("transport", "gp-q", "rational", 4, 1, 2.0),
    "reach-hierarchical": ("reach", "hierarchical", "rational", 6, 1, 2.0),
}
KNOWN_REJECTED = (
    "table-map-rational-s0-0000",  # chunk end time 1.990 s, last message 1.999 s
    "laptop-map-rational-s5-0000",  # 3.990 s / 3.999 s
    "cup-map-rational-s7-0000",  # 4.990 s / 4.999 s
)
"""Sessions whose files Foxglove rejected before the writer kept exact chunk times."""


@pytest.fixture(scope="module")
def node(missing_tool: Callable[[str], NoReturn]) -> str:
    exe = shutil.which("node") or shutil.which("nodejs")
    if exe is None:
        missing_tool("node not found: install Node.js >= 20 to run the Foxglove reader")
    if not (FOXGLOVE / "node_modules" / "@mcap" / "core").is_dir():
        missing_tool(f"{FOXGLOVE / 'node_modules'} missing: run `npm ci --prefix tests/foxglove`")
    return exe


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each SIMULATED configuration recorded by `phri record` into its own dataset."""
    root = tmp_path_factory.mktemp("foxglove-sim")
    out = {}
    for name, (task, learner, human, seed, sessions, duration) in SIMULATED.items():
        out[name] = root / name
        args = ["record", "--task", task, "--learner", learner, "--human", human]
        args += ["--seed", str(seed), "--sessions", str(sessions), "--duration", str(duration)]
        assert main([*args, "--quiet", "--out", str(out[name])]) == 0, name
    return out


def foxglove_read(node: str, paths: list[Path]) -> list[dict[str, Any]]:
    """read_mcap.mjs's JSON line for each of ``paths`` (one node process)."""
    run = subprocess.run(
        [node, str(SCRIPT), *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    results = [json.loads(line) for line in run.stdout.splitlines()]
    assert [r["file"] for r in results] == [str(p) for p in paths], run.stderr
    assert run.returncode == (0 if all(r["ok"] for r in results) else 1), run.stderr
    return results


def assert_foxglove_opens(node: str, paths: list[Path]) -> None:
    """Foxglove's reader opens every file and sees what the Python scan sees."""
    assert paths
    results = foxglove_read(node, paths)
    rejected = [f"{Path(r['file']).name}: {r['error']}" for r in results if not r["ok"]]
    assert not rejected, "Foxglove's reader rejects:\n" + "\n".join(rejected)
    for path, result in zip(paths, results, strict=True):
        scan = scan_mcap(path)
        assert scan.complete and not scan.damaged_chunks, path
        python = {topic: len(messages) for topic, messages in scan.messages.items() if messages}
        foxglove = {topic: n for topic, n in result["topics"].items() if n}
        assert foxglove == python, path.name
        assert result["messages"] == sum(python.values())
        assert (result["metadata"], result["attachments"]) == (
            len(scan.metadata),
            len(scan.attachments),
        ), path.name


def mcaps(*datasets: Path) -> list[Path]:
    """Every MCAP under ``datasets`` (backups included), sorted."""
    return sorted(p for d in datasets for p in d.rglob("*.mcap"))


def test_simulated_sessions_open(node: str, simulated: dict[str, Path]) -> None:
    paths = mcaps(*simulated.values())
    assert {p.stem for p in paths} >= set(KNOWN_REJECTED)
    assert len(paths) == sum(config[4] for config in SIMULATED.values())
    assert_foxglove_opens(node, paths)


def test_imported_study_sessions_open(node: str, shared_datasets: Path, tmp_path: Path) -> None:
    corl, hri = tmp_path / "corl", tmp_path / "hri"
    only = "corl2017-p02-table-*,corl2017-p05-laptop-*,corl2017-optimal-cup"
    assert main(["import", "iact-corl2017", str(shared_datasets / "iact_corl2017"),
                 "--out", str(corl), "--only", only, "--quiet"]) == 0  # fmt: skip
    assert main(["import", "iact-hri2018", str(shared_datasets / "iact_hri2018"),
                 "--out", str(hri), "--only", "hri2018-p03-*", "--quiet"]) == 0  # fmt: skip
    paths = mcaps(corl, hri)
    assert len(paths) >= 6 and any("optimal" in p.stem for p in paths)
    assert_foxglove_opens(node, paths)


@pytest.mark.parametrize("kind", sorted(DAMAGE))
def test_repaired_chunk_damage_opens(
    node: str, simulated: dict[str, Path], tmp_path: Path, kind: str
) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(simulated["cup-none"], ds)
    path = sorted((ds / "sessions").glob("*.mcap"))[1]
    DAMAGE[kind](path)
    rehash(ds, path.relative_to(ds).as_posix())
    if kind != "index-duplicate":  # a repeated index entry still yields as many messages
        (result,) = foxglove_read(node, [path])
        assert not result["ok"], result  # the reader does see the damage
    assert not verify_dataset(ds).ok
    assert main(["dataset", "repair", str(ds), "--quiet"]) == 0
    assert verify_dataset(ds).ok
    assert_foxglove_opens(node, [path])


def test_repaired_killed_recording_opens(
    node: str, simulated: dict[str, Path], tmp_path: Path
) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(simulated["table-map"], ds)
    path = sorted((ds / "sessions").glob("*.mcap"))[0]
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 6 // 10])  # killed mid-session
    report = repair_dataset(ds)  # the session stays incomplete (its lost seconds are reported)
    assert any("rebuilt" in what for rel, what in report.actions if rel.endswith(path.name))
    assert_foxglove_opens(node, sorted((ds / "sessions").glob("*.mcap")))


def test_merged_and_split_sessions_open(
    node: str, simulated: dict[str, Path], tmp_path: Path
) -> None:
    merged, parts = tmp_path / "merged", tmp_path / "parts"
    inputs = [str(simulated[name]) for name in ("cup-none", "cup-map", "human-qmdp")]
    assert main(["dataset", "merge", *inputs, "--out", str(merged), "--quiet"]) == 0
    assert main(["dataset", "split", str(merged), "--by", "learner", "--out", str(parts),
                 "--quiet"]) == 0  # fmt: skip
    paths = mcaps(merged, parts)
    assert len(paths) == 2 * (4 + 1 + 2)
    assert_foxglove_opens(node, paths)


def test_feedback_topics_open(
    node: str, small: Path, tmp_path: Path, make_feedback: Callable[..., list[Feedback]]
) -> None:
    """A session with every feedback kind (format 2.1.0: channels added at first use)."""
    mcap = tmp_path / "feedback.mcap"
    with_feedback(next((small / "sessions").glob("*.mcap")), mcap, make_feedback(seed=5))
    assert_foxglove_opens(node, [mcap])
    topics = foxglove_read(node, [mcap])[0]["topics"]
    assert (topics["/human/comparison"], topics["/human/demonstration"]) == (2, 1)
    assert topics["/human/estop"] == 1
