"""`phri view`: find the session, build its .rrd, then save, spawn a viewer or serve the web
viewer.

* ``PATH`` is a session MCAP, or a dataset folder plus ``--session ID`` (optional when the
  dataset holds exactly one session).
* ``DATASET --campaign ID`` views every episode of a campaign on one time axis
  (`view_campaign`, `phri_data.viz.campaign`).
* Without ``--save`` the recording is written to a private temporary folder
  (`private_folder`: ``tempfile.mkdtemp``, mode 0700, one per run) that is removed when the
  command exits.
* Without ``--save``/``--serve`` the native viewer is spawned (detached) and reads the
  recording from its standard input, an open descriptor of the file: the viewer keeps the data
  after the folder is removed. On Linux without ``DISPLAY``/``WAYLAND_DISPLAY`` that is
  refused with a hint to use ``--save``.
* ``--serve`` hosts the web viewer and its gRPC server with the ``rerun`` CLI bound to
  127.0.0.1 only (``--bind`` says otherwise) and prints the URL once both listen; see
  `phri_data.viz.serve` for ports, signals and clean-up.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from phri_data.datasets.integrity.checks import mcap_rel
from phri_data.datasets.reader import open_dataset
from phri_data.errors import ViewerError
from phri_data.store.atomic import atomic_path
from phri_data.viz.campaign import (
    CampaignResult,
    build_campaign_rrd,
    campaign_ids,
    resolve_campaign,
    shown_ids,
)
from phri_data.viz.recording import RrdResult, build_rrd

LOCALHOST: Final = "127.0.0.1"
DEFAULT_WEB_PORT: Final = 9090
DEFAULT_GRPC_PORT: Final = 9876


@dataclass(frozen=True)
class SessionSource:
    """The MCAP to view and, when it came from a dataset, the dataset folder."""

    mcap_path: Path
    dataset_dir: Path | None


def resolve_source(path: Path, session_id: str | None) -> SessionSource:
    """The session MCAP named by ``path`` (file, or dataset folder + ``session_id``)."""
    if path.is_dir():
        ds = open_dataset(path)
        ids = [entry.session_id for entry in ds]
        if session_id is None:
            if len(ids) != 1:
                campaigns = campaign_ids(ds)
                hint = f" or --campaign ID ({shown_ids(campaigns)})" if campaigns else ""
                raise ViewerError(
                    f"{path}: dataset holds {len(ids)} sessions; pass --session ID "
                    f"({shown_ids(ids)}){hint}"
                )
            session_id = ids[0]
        ds.session(session_id)
        mcap = path / mcap_rel(session_id)
        if not mcap.is_file():
            raise ViewerError(f"{mcap}: session {session_id!r} has no MCAP file")
        return SessionSource(mcap, path)
    if not path.exists():
        raise ViewerError(f"{path}: no such file or dataset folder")
    if session_id is not None:
        raise ViewerError(f"{path}: --session applies to a dataset folder, not to an MCAP file")
    return SessionSource(path, None)


@contextlib.contextmanager
def private_folder() -> Iterator[Path]:
    """A new folder only this user can read (``tempfile.mkdtemp``), removed on leaving."""
    folder = Path(tempfile.mkdtemp(prefix="phri-view-"))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def has_display() -> bool:
    """False on Linux/BSD without an X11 or Wayland display (a headless machine)."""
    if sys.platform.startswith(("win", "darwin")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_cli() -> str:
    """Path of the ``rerun`` executable that ships with rerun-sdk."""
    here = Path(sys.executable).parent / "rerun"
    found = str(here) if here.is_file() else shutil.which("rerun")
    if not found:
        raise ViewerError("the `rerun` command of rerun-sdk is not on PATH (pip install rerun-sdk)")
    return found


def spawn_viewer(rrd: Path) -> None:
    """Open ``rrd`` in the native Rerun viewer (detached), which reads it from its standard
    input: the file may be deleted as soon as this returns."""
    if not has_display():
        raise ViewerError(
            "no display found (DISPLAY and WAYLAND_DISPLAY are unset), so the Rerun viewer "
            "cannot open here; use --save out.rrd and open it with `rerun out.rrd` on a machine "
            "with a display, or --serve for the web viewer"
        )
    with rrd.open("rb") as data:  # the child holds its own descriptor of the file
        subprocess.Popen(
            [rerun_cli(), "-"],
            start_new_session=True,
            stdin=data,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )


def view(
    path: Path,
    session_id: str | None,
    evaluation: Path | None,
    save: Path | None,
    scratch: Path | None = None,
) -> tuple[RrdResult, SessionSource]:
    """Build the recording of the session at ``path``; to ``save``, else to
    ``scratch/recording.rrd`` (a `private_folder`; one of the two is required)."""
    source = resolve_source(path, session_id)
    target = _target(evaluation, save, scratch)
    with atomic_path(target, make_parents=True) as tmp:
        result = build_rrd(source.mcap_path, tmp, evaluation)
    return dataclasses.replace(result, rrd_path=target), source


def view_campaign(
    path: Path,
    campaign_id: str,
    evaluation: Path | None,
    save: Path | None,
    scratch: Path | None = None,
) -> CampaignResult:
    """Build the recording of every episode of campaign ``campaign_id`` of the dataset
    ``path`` on one time axis (`phri_data.viz.campaign`); to ``save`` or ``scratch`` as
    `view`."""
    campaign = resolve_campaign(path, campaign_id)
    target = _target(evaluation, save, scratch)
    with atomic_path(target, make_parents=True) as tmp:
        result = build_campaign_rrd(campaign, tmp, evaluation)
    return dataclasses.replace(result, rrd_path=target)


def _target(evaluation: Path | None, save: Path | None, scratch: Path | None) -> Path:
    """Check ``evaluation`` and ``save``; the .rrd to write (``save``, else in ``scratch``)."""
    if evaluation is not None and not evaluation.is_dir():
        raise ViewerError(f"{evaluation}: --evaluation must be a `phri evaluate` output folder")
    if save is not None and save.suffix != ".rrd":
        raise ViewerError(f"{save}: --save must name an .rrd file")
    if save is not None:
        return save
    if scratch is not None:
        return scratch / "recording.rrd"  # a private folder per run: any fixed name will do
    raise ValueError("view() needs save or scratch")
