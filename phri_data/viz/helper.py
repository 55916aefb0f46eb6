"""`phri view`'s helper process: the task scene and the decoded streams, computed meanwhile.

Two parts of a session's recording need no rerun-sdk: the task scene (`task_scene`:
`phri_data.tasks.base.Task.scene`, forward kinematics with pinocchio) and the viewer's streams
(`phri_data.viz.streams.read_streams`: scan and decode the MCAP). `ViewHelper` starts ``python -m
phri_data.viz.helper SESSION.mcap`` as soon as the session is known: on the other core, while
this process imports rerun-sdk and Rerun converts the file, the helper reads the task from the
MCAP's metadata, computes both and writes them back pickled (the child of this process, so its
pickle is trusted). `ViewHelper.scene` and `ViewHelper.streams` take its answer; where the
helper failed, read another task or was not asked for this file (a damaged MCAP is rebuilt into
another file first), they compute here. The results are the same functions' either way, only
where they run differs. In a process that has imported the kinematics already (a notebook, a
second view) no helper is started.
"""

from __future__ import annotations

import contextlib
import pickle
import subprocess
import sys
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Final

from phri_data.errors import PhriDataError

if TYPE_CHECKING:
    from phri_data.tasks.base import Scene
    from phri_data.viz.streams import ScannedStreams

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


class ViewHelper:
    """``with ViewHelper(mcap) as helper: ... helper.streams(path) ... helper.scene(task)``:
    the helper process runs from construction to the first answer taken (or to leaving the
    block, which stops it if still running)."""

    def __init__(self, mcap_path: Path) -> None:
        self._path = mcap_path
        self._proc: subprocess.Popen[bytes] | None = None
        self._answer: dict[str, Any] | None = None
        if "phri_data.robot.kinematics" in sys.modules:  # imports paid: computing here is cheaper
            return
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "phri_data.viz.helper", str(mcap_path)],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
            )
        except OSError:  # no helper: everything is computed here
            self._proc = None

    def scene(self, task_name: str) -> Scene | None:
        """The scene of ``task_name``: the helper's when it computed that task's, else
        `task_scene` here."""
        answer = self._take()
        if answer.get("task") == task_name and "scene" in answer:
            scene: Scene | None = answer["scene"]
            return scene
        return task_scene(task_name)

    def streams(self, path: Path) -> ScannedStreams:
        """`read_streams` of ``path``: the helper's when it read that file, else here (another
        file, e.g. a damaged one's rebuilt copy, is read at once, without waiting)."""
        from phri_data.viz.streams import read_streams

        found = self._take().get("streams") if path == self._path else None
        if found is not None:
            streams: ScannedStreams = found
            return streams
        return read_streams(path)

    def _take(self) -> dict[str, Any]:
        if self._answer is None:
            self._answer = self._wait()
        return self._answer

    def _wait(self) -> dict[str, Any]:
        if self._proc is None:
            return {}
        proc, self._proc = self._proc, None
        try:
            out, _ = proc.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return {}
        if proc.returncode != 0:
            return {}
        try:
            value = pickle.loads(out)
        except Exception:  # a cut-off answer (killed helper): compute here
            return {}
        return value if isinstance(value, dict) else {}

    def close(self) -> None:
        """Stop the helper if it still runs (an error or a signal cut the view short)."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
            self._proc = None

    def __enter__(self) -> ViewHelper:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()


def answer(mcap: Path) -> dict[str, Any]:
    """What the helper computes for ``mcap``: ``{"streams": ScannedStreams | None, "task":
    str, "scene": Scene | None}``. The streams are left out (None) for a file without its
    footer (it is rebuilt and read by the caller) or one that does not decode (the caller
    reports why); the task is the MCAP's session metadata's, read through the summary ("" when
    it has none), and a task no registry knows has no scene."""
    from mcap.reader import make_reader

    from phri_data.store.mcapfile.scan import has_footer
    from phri_data.viz.streams import read_streams

    out: dict[str, Any] = {"streams": None}
    if has_footer(mcap):
        with contextlib.suppress(PhriDataError):  # the caller decodes it again and says why
            out["streams"] = read_streams(mcap)
    with open(mcap, "rb") as f:
        found = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    out["task"] = str(found.get("session", {}).get("task", ""))
    out["scene"] = task_scene(out["task"]) if out["task"] else None
    return out


def main(argv: list[str]) -> int:
    """``python -m phri_data.viz.helper SESSION.mcap``: `answer`, pickled, on stdout."""
    (mcap,) = argv
    sys.stdout.buffer.write(pickle.dumps(answer(Path(mcap)), protocol=pickle.HIGHEST_PROTOCOL))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
