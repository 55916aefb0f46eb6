"""The task scene and the streams `phri view` draws are the same whether the helper process
computed them (`python -m phri_data.viz.helper`) or, when the helper could not, this process."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.exceptions import McapError

from phri_data.viz.helper import ViewHelper, answer, task_scene
from phri_data.viz.streams import ScannedStreams, read_streams


@pytest.fixture(scope="module")
def laptop_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from phri_data.cli.main import main

    out = tmp_path_factory.mktemp("helper") / "ds"
    args = ["record", "--task", "laptop", "--learner", "map", "--sessions", "1", "--quiet"]
    assert main([*args, "--duration", "3", "--out", str(out)]) == 0
    (mcap,) = (out / "sessions").glob("*.mcap")
    return mcap


def _same_streams(a: ScannedStreams, b: ScannedStreams) -> None:
    assert a.streams is not None and a.messages > 1000
    assert pickle.dumps(a) == pickle.dumps(b)  # every array, bit for bit


def test_helper_answers_the_task_scene_and_the_streams(laptop_mcap: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "phri_data.viz.helper", str(laptop_mcap)],
        capture_output=True,
        check=True,
        timeout=120,
    )
    found = pickle.loads(res.stdout)
    assert found["task"] == "laptop" and found["scene"] == task_scene("laptop")
    _same_streams(found["streams"], read_streams(laptop_mcap))


def test_a_file_without_its_footer_is_left_to_this_process(
    laptop_mcap: Path, tmp_path: Path
) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(laptop_mcap.read_bytes()[:-2000])
    with pytest.raises(McapError):  # no summary to read the task from: the helper fails
        answer(cut)
    assert answer(laptop_mcap)["streams"] is not None


def test_a_failed_helper_falls_back_to_this_process(laptop_mcap: Path, tmp_path: Path) -> None:
    """A file the helper cannot read: scene and streams are computed here (a fresh
    interpreter, where the helper starts); in a process that imported the kinematics no
    helper starts at all; a file the helper was not asked for is read here."""
    bad = tmp_path / "notes.mcap"
    bad.write_text("not an MCAP\n")
    probe = (
        "import sys\n"
        "from pathlib import Path\n"
        "from phri_data.viz.helper import ViewHelper, task_scene\n"
        "with ViewHelper(Path(sys.argv[1])) as helper:\n"
        "    assert helper._proc is not None\n"
        "    assert helper.scene('cup') == task_scene('cup')\n"
        "    assert helper.streams(Path(sys.argv[2])).messages > 1000\n"
        "print('fell back')\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", probe, str(bad), str(laptop_mcap)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0 and res.stdout.strip() == "fell back", res.stderr
    with ViewHelper(bad) as helper:
        assert helper._proc is None  # kinematics imported in this process
        assert helper.scene("cup") == task_scene("cup")
        _same_streams(helper.streams(laptop_mcap), read_streams(laptop_mcap))
    assert task_scene("no-such-task") is None
