"""The task scene of a `phri view` recording, computed in a helper process meanwhile.

A task's scene (`phri_data.tasks.base.Task.scene`: table, keep-out disc, human, start and goal
EE poses by forward kinematics) needs the task's module and the arm's kinematics, which import
pinocchio: about as much to import as everything else `phri view` needs but
rerun-sdk. `SceneWorker` starts ``python -m phri_data.viz.helper SESSION.mcap`` as soon as the
session is known; it reads the session's task from the MCAP's metadata and prints the scene as
JSON (floats as ``repr``, so exactly), on the other core while this process imports rerun-sdk
and reads the MCAP. `SceneWorker.scene` then takes its answer, or, if the helper failed or read
another task (a damaged file), computes the scene here (`task_scene`): the scene is always
`Task.scene`'s, only where it is computed differs. In a process that has imported the
kinematics already (a notebook, a second view) no helper is started.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Final

from phri_data.errors import PhriDataError

if TYPE_CHECKING:
    from phri_data.tasks.base import Scene

WAIT_S: Final = 120.0
"""Longest wait for the helper's answer (generous: a loaded machine) before computing here."""


def task_scene(task_name: str) -> Scene | None:
    """The scene of the registered task ``task_name``; None for a task no registry knows (an
    unknown or empty name in the session's metadata)."""
    from phri_data.robot.kinematics import ArmKinematics
    from phri_data.tasks import TASKS

    try:
        task = TASKS.get(task_name)
    except PhriDataError:
        return None
    return task.scene(ArmKinematics())


class SceneWorker:
    """``with SceneWorker(mcap) as worker: ... worker.scene(task)``: the helper process runs
    from construction to `scene` (or to leaving the block, which stops it if still running)."""

    def __init__(self, mcap_path: Path) -> None:
        self._proc: subprocess.Popen[str] | None = None
        if "phri_data.robot.kinematics" in sys.modules:  # imports paid: computing here is cheaper
            return
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "phri_data.viz.helper", str(mcap_path)],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
        except OSError:  # no helper: the scene is computed here
            self._proc = None

    def scene(self, task_name: str) -> Scene | None:
        """The scene of ``task_name``: the helper's when it computed that task's, else
        `task_scene` here."""
        answer = self._answer()
        if answer is not None and answer.get("task") == task_name:
            return scene_from_json(answer.get("scene"))
        return task_scene(task_name)

    def _answer(self) -> dict[str, Any] | None:
        if self._proc is None:
            return None
        proc, self._proc = self._proc, None
        try:
            out, _ = proc.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return None
        if proc.returncode != 0:
            return None
        try:
            value = json.loads(out)
        except json.JSONDecodeError:
            return None
        return value if isinstance(value, dict) else None

    def close(self) -> None:
        """Stop the helper if it still runs (an error or a signal cut the view short)."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
            self._proc = None

    def __enter__(self) -> SceneWorker:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()


def scene_to_json(scene: Scene | None) -> dict[str, Any] | None:
    """``scene`` as JSON-able fields (tuples as lists); None stays None."""
    return None if scene is None else dataclasses.asdict(scene)


def scene_from_json(fields: Any) -> Scene | None:
    """The `Scene` of `scene_to_json`'s fields (lists back to tuples); None for None."""
    from phri_data.tasks.base import Scene

    if fields is None:
        return None
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
    return Scene(**values)


def main(argv: list[str]) -> int:
    """``python -m phri_data.viz.helper SESSION.mcap``: print ``{"task": ..., "scene": ...}``
    (the task from the MCAP's session metadata, read through the summary's metadata index, ""
    when it has none; a file without a summary fails, and `SceneWorker` computes instead)."""
    from mcap.reader import make_reader

    (mcap,) = argv
    with open(mcap, "rb") as f:
        found = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    task_name = str(found.get("session", {}).get("task", ""))
    scene = task_scene(task_name) if task_name else None
    print(json.dumps({"task": task_name, "scene": scene_to_json(scene)}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
