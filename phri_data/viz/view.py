"""`phri view`: find the session, build its recording, then save it, stream it to the native
viewer or serve the web viewer.

* ``PATH`` is a session MCAP, or a dataset folder plus ``--session ID`` (optional when the
  dataset holds exactly one session).
* ``DATASET --campaign ID`` views every episode of a campaign on one time axis
  (`view_campaign`, `phri_data.viz.campaign`).
* Without ``--save``/``--serve`` the recording is streamed, chunk by chunk as it is built, to
  the native viewer (`phri_data.viz.recording.NativeViewer`): started (detached) as
  ``rerun --port P --bind 127.0.0.1`` on ``--grpc-port`` unless a viewer already listens
  there, so it opens at once and nothing is written to disk. On Linux without
  ``DISPLAY``/``WAYLAND_DISPLAY`` that is refused, before any work, with a hint to use
  ``--save``.
* ``--serve`` writes the recording to a private temporary folder (`private_folder`:
  ``tempfile.mkdtemp``, mode 0700, one per run, removed when the command exits) and hosts the
  web viewer and its gRPC server with the ``rerun`` CLI bound to 127.0.0.1 only (``--bind``
  says otherwise); it prints the URL once both listen; see `phri_data.viz.serve` for ports,
  signals and clean-up.

Heavy modules (rerun-sdk, pyarrow, the dataset reader, the tasks for the scene) are imported
where they are used, so the command pays only for what it shows.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import socket
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final

from phri_data.errors import ViewerError

if TYPE_CHECKING:
    from phri_data.viz.campaign import CampaignResult
    from phri_data.viz.recording import NativeViewer, RrdResult, Target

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
        from phri_data.datasets.integrity.checks import mcap_rel
        from phri_data.datasets.reader import open_dataset

        ds = open_dataset(path)
        ids = [entry.session_id for entry in ds]
        if session_id is None:
            if len(ids) != 1:
                # here only: it imports rerun-sdk, which the helper process should overlap
                from phri_data.viz.campaign import campaign_ids, shown_ids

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


def native_viewer(grpc_port: int = DEFAULT_GRPC_PORT) -> NativeViewer:
    """Where a recording streams to without ``--save``/``--serve``: the native viewer on
    127.0.0.1:``grpc_port`` (0: a new viewer on a free port). `ViewerError` without a display
    (checked first, so a headless machine is told before any work is done)."""
    from phri_data.viz.recording import NativeViewer

    if not has_display():
        raise ViewerError(
            "no display found (DISPLAY and WAYLAND_DISPLAY are unset), so the Rerun viewer "
            "cannot open here; use --save out.rrd and open it with `rerun out.rrd` on a machine "
            "with a display, or --serve for the web viewer"
        )
    if not 0 <= grpc_port <= 65535:
        raise ViewerError(f"--grpc-port {grpc_port}: a port is 0 (any free port) to 65535")
    return NativeViewer(rerun_cli(), grpc_port or _free_port())


def view(
    path: Path,
    session_id: str | None,
    evaluation: Path | None,
    save: Path | None,
    scratch: Path | None = None,
    stream_to: NativeViewer | None = None,
) -> tuple[RrdResult, SessionSource]:
    """Build the recording of the session at ``path``: to ``save``, else streamed to
    ``stream_to``, else to ``scratch/recording.rrd`` (a `private_folder`; one of the three
    is required)."""
    from phri_data.viz.helper import ViewHelper

    source = resolve_source(path, session_id)
    target = _target(evaluation, save, scratch, stream_to)
    with ViewHelper(source.mcap_path) as helper:  # before importing rerun-sdk: in parallel
        from phri_data.viz.recording import build_rrd

        def build(to: Target) -> RrdResult:
            return build_rrd(source.mcap_path, to, evaluation, helper.scene, helper.streams)

        if not isinstance(target, Path):
            return build(target), source
        from phri_data.store.atomic import atomic_path

        with atomic_path(target, make_parents=True) as tmp:
            result = build(tmp)
    return dataclasses.replace(result, rrd_path=target), source


def view_campaign(
    path: Path,
    campaign_id: str,
    evaluation: Path | None,
    save: Path | None,
    scratch: Path | None = None,
    stream_to: NativeViewer | None = None,
) -> CampaignResult:
    """Build the recording of every episode of campaign ``campaign_id`` of the dataset
    ``path`` on one time axis (`phri_data.viz.campaign`); to ``save``, ``stream_to`` or
    ``scratch`` as `view`."""
    from phri_data.viz.campaign import build_campaign_rrd, resolve_campaign

    campaign = resolve_campaign(path, campaign_id)
    target = _target(evaluation, save, scratch, stream_to)
    if not isinstance(target, Path):
        return build_campaign_rrd(campaign, target, evaluation)
    from phri_data.store.atomic import atomic_path

    with atomic_path(target, make_parents=True) as tmp:
        result = build_campaign_rrd(campaign, tmp, evaluation)
    return dataclasses.replace(result, rrd_path=target)


def _target(
    evaluation: Path | None,
    save: Path | None,
    scratch: Path | None,
    stream_to: NativeViewer | None,
) -> Target:
    """Check ``evaluation`` and ``save``; where the recording goes (``save``, else
    ``stream_to``, else an .rrd in ``scratch``)."""
    if evaluation is not None and not evaluation.is_dir():
        raise ViewerError(f"{evaluation}: --evaluation must be a `phri evaluate` output folder")
    if save is not None and save.suffix != ".rrd":
        raise ViewerError(f"{save}: --save must name an .rrd file")
    if save is not None:
        return save
    if stream_to is not None:
        return stream_to
    if scratch is not None:
        return scratch / "recording.rrd"  # a private folder per run: any fixed name will do
    raise ValueError("view() needs save, stream_to or scratch")


def _free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as sock:
        sock.bind((LOCALHOST, 0))
        return int(sock.getsockname()[1])
