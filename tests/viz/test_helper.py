"""The task scene `phri view` draws is `Task.scene`'s, whether the helper process computed it
(`python -m phri_data.viz.helper`) or, when the helper could not, this process."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS
from phri_data.viz.helper import SceneWorker, scene_from_json, scene_to_json, task_scene


def test_json_round_trip_is_exact_for_every_task() -> None:
    kin = ArmKinematics()
    for name in TASKS.names():
        scene = TASKS.get(name).scene(kin)
        assert scene_from_json(json.loads(json.dumps(scene_to_json(scene)))) == scene, name
    assert task_scene("no-such-task") is None and scene_from_json(None) is None


def test_helper_reads_the_task_from_the_session_metadata(tmp_path: Path) -> None:
    from phri_data.cli.main import main

    out = tmp_path / "ds"
    args = ["record", "--task", "laptop", "--sessions", "1", "--duration", "1", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    (mcap,) = (out / "sessions").glob("*.mcap")
    res = subprocess.run(
        [sys.executable, "-m", "phri_data.viz.helper", str(mcap)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    answer = json.loads(res.stdout)
    assert answer["task"] == "laptop"
    assert scene_from_json(answer["scene"]) == task_scene("laptop")


def test_a_failed_helper_falls_back_to_this_process(tmp_path: Path) -> None:
    """A file the helper cannot read: the scene is computed here (a fresh interpreter, where
    the helper starts); in a process that imported the kinematics no helper starts at all."""
    bad = tmp_path / "notes.mcap"
    bad.write_text("not an MCAP\n")
    probe = (
        "import sys\n"
        "from pathlib import Path\n"
        "from phri_data.viz.helper import SceneWorker, task_scene\n"
        "with SceneWorker(Path(sys.argv[1])) as worker:\n"
        "    assert worker._proc is not None\n"
        "    assert worker.scene('cup') == task_scene('cup')\n"
        "print('fell back')\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", probe, str(bad)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0 and res.stdout.strip() == "fell back", res.stderr
    with SceneWorker(bad) as worker:
        assert worker._proc is None  # kinematics imported in this process
        assert worker.scene("cup") == task_scene("cup")
