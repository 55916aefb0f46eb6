"""Build the Rerun recording (.rrd) of one session MCAP (`build_rrd`).

1. A file without its footer (a killed recorder) is first rebuilt with every readable message
   into a temporary indexed MCAP (`phri_data.store.mcapfile.recovery.recover_mcap`): Rerun's
   importer alone turns such a file into an empty recording that exits 0. The (rebuilt) file
   is then scanned once for the viewer's topics and they are decoded
   (`phri_data.viz.streams.read_streams`; for `phri view`, by its helper process meanwhile,
   `phri_data.viz.helper`).
2. Rerun's own MCAP reader (``rerun.chunk.McapReader``, the same code as ``rerun mcap
   convert``) brings the robot from ``/robot_description`` + ``/tf``, the EE pose and the
   joint plots, on the session-time duration timeline (`phri_data.viz.timeline.send_mcap`).
3. `phri_data.viz.layers` adds force arrows (or, for a session without a wrench, ‖τ_H‖), the
   hand and its prediction, the paths, the task scene, θ̂ per learner (also from an
   evaluation's ``thetas.parquet``), events, the feedback records (comparisons, demonstrations,
   e-stops: `phri_data.viz.feedback_layers`) and the metadata panel, all as columns on the same
   timeline, and `phri_data.viz.blueprint` lays them out.

Steps 1-3 of one session are `send_session` + `send_session_layers`, which a campaign view
(`phri_data.viz.campaign`) calls once per episode, shifted in time.

Where the recording goes (`open_recording`): an .rrd file (``--save``, and the file
``--serve`` hands to the web viewer), or straight to a native viewer (`NativeViewer`): the
stream connects over gRPC to the viewer listening on its port, which rerun-sdk spawns first
(detached) unless one already listens there; every chunk is sent as soon as it is built, no
file is written.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np
import rerun as rr

from phri_data.errors import ViewerError
from phri_data.store.mcapfile.scan import has_footer
from phri_data.viz import feedback_layers, layers
from phri_data.viz.blueprint import default_blueprint
from phri_data.viz.helper import task_scene
from phri_data.viz.streams import ScannedStreams, SessionStreams, read_streams
from phri_data.viz.timeline import send_mcap

if TYPE_CHECKING:
    from collections.abc import Callable

    from phri_data.store.mcapfile.recovery import RecoveryReport
    from phri_data.tasks.base import Scene

    SceneSource = Callable[[str], Scene | None]
    """Task name -> its scene (None: no scene): `task_scene` or a `ViewHelper`'s."""
    StreamSource = Callable[[Path], ScannedStreams]
    """MCAP path -> its decoded streams: `read_streams` or a `ViewHelper`'s."""

APPLICATION_ID: Final = "phri-data"


def describe_recovery(report: RecoveryReport, seconds: float) -> str:
    """One line: how much of a damaged MCAP `recover_mcap` kept."""
    share = 100.0 * report.bytes_read / max(report.bytes_total, 1)
    lost = f", {report.chunks_corrupt} damaged chunk(s) skipped" if report.chunks_corrupt else ""
    tail = (
        f", {report.messages_unverified} of them from a cut-off last chunk"
        if report.messages_unverified
        else ""
    )
    return (
        f"recovered {report.messages} messages in {report.chunks_recovered} complete chunks"
        f"{tail} ({seconds:.1f} s of session, {share:.0f} % of the file's bytes{lost})"
    )


@dataclass(frozen=True)
class NativeViewer:
    """Stream to the native Rerun viewer on 127.0.0.1:``port`` (gRPC), started with
    ``executable`` (the ``rerun`` of rerun-sdk) unless a viewer already listens there."""

    executable: str
    port: int = 9876


VIEWER_HOST: Final = "127.0.0.1"
"""The native viewer's gRPC server binds here only (``rerun --bind``; its default is 0.0.0.0,
which is why `rr.spawn` is not used)."""
VIEWER_START_S: Final = 60.0
"""Longest wait for a started viewer to accept connections."""


Target = Path | NativeViewer
"""Where `open_recording` sends a recording: an .rrd path or a `NativeViewer`."""


@dataclass(frozen=True)
class RrdResult:
    """What `build_rrd` wrote: the session, the learners whose θ̂ it shows, any recovery."""

    rrd_path: Path | None
    """The .rrd written; None when the recording was streamed to a `NativeViewer`."""
    session_id: str
    learners: tuple[str, ...]
    recovery: str | None
    """`describe_recovery` of a damaged input, None for an intact one."""


def build_rrd(
    mcap_path: Path,
    target: Target,
    evaluation_dir: Path | None = None,
    scenes: SceneSource = task_scene,
    streams_of: StreamSource = read_streams,
) -> RrdResult:
    """Send the recording of ``mcap_path`` to ``target`` (an .rrd path or a `NativeViewer`;
    see module docstring), the task scene from ``scenes`` and the decoded streams from
    ``streams_of`` (this process's, or a `phri_data.viz.helper.ViewHelper`'s).

    Raises ViewerError (or another PhriDataError) for a file that is not an MCAP, holds no
    readable message, or an evaluation without this session.
    """
    rec = open_recording(mcap_path.stem, target)
    with tempfile.TemporaryDirectory(prefix="phri-view-") as tmp:
        try:
            loaded = send_session(rec, mcap_path, Path(tmp), evaluation_dir, 0, streams_of)
            _send_layers(rec, loaded.streams, loaded.series, loaded.recovery, scenes)
        finally:
            rec.flush(timeout_sec=120.0)
            rec.disconnect()
    labels = tuple(s.label for s in loaded.series)
    rrd_path = target if isinstance(target, Path) else None
    return RrdResult(rrd_path, loaded.session_id, labels, loaded.recovery)


def open_recording(recording_id: str, target: Target) -> rr.RecordingStream:
    """A recording stream of `APPLICATION_ID` saving to ``target``, an .rrd path, or streaming
    to a `NativeViewer` (spawned now, detached, unless one listens on its port; this waits
    until the viewer accepts connections)."""
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    if isinstance(target, NativeViewer):
        start_viewer(target)
        rec.connect_grpc(f"rerun+http://{VIEWER_HOST}:{target.port}/proxy")
        return rec
    try:
        rec.save(target)
    except Exception as err:  # rerun raises plain exceptions for unwritable paths
        raise ViewerError(f"{target}: cannot write the recording: {err}") from err
    return rec


def start_viewer(viewer: NativeViewer) -> subprocess.Popen[bytes] | None:
    """Start ``rerun --port P --bind 127.0.0.1`` in its own session (it outlives this command,
    as a viewer window should) unless something accepts connections on the port already (then
    None); wait until it does. ViewerError when it cannot start or exits first."""
    if _accepts(viewer.port):
        return None
    command = [viewer.executable, "--port", str(viewer.port), "--bind", VIEWER_HOST]
    try:
        proc = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            env={**os.environ, "RERUN_APP_ONLY": "true"},
        )
    except OSError as err:
        raise ViewerError(f"cannot start the Rerun viewer ({viewer.executable}): {err}") from err
    deadline = time.monotonic() + VIEWER_START_S
    while not _accepts(viewer.port):
        if proc.poll() is not None:
            raise ViewerError(
                f"the Rerun viewer ({viewer.executable}) exited with status {proc.returncode}"
                f" before listening on {VIEWER_HOST}:{viewer.port}"
            )
        if time.monotonic() > deadline:
            raise ViewerError(f"the Rerun viewer did not listen on {VIEWER_HOST}:{viewer.port}")
        time.sleep(0.05)
    return proc


def _accepts(port: int) -> bool:
    """Whether something accepts TCP connections on 127.0.0.1:``port``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.settimeout(0.5)
        return sock.connect_ex((VIEWER_HOST, port)) == 0


@dataclass(frozen=True)
class LoadedSession:
    """One session `send_session` put in a recording: its id, its decoded streams and θ̂
    series (times already shifted onto the recording's axis) and any recovery note."""

    session_id: str
    streams: SessionStreams
    series: list[layers.ThetaSeries]
    recovery: str | None


def send_session(
    rec: rr.RecordingStream,
    mcap_path: Path,
    scratch: Path,
    evaluation_dir: Path | None = None,
    offset_ns: int = 0,
    streams_of: StreamSource = read_streams,
) -> LoadedSession:
    """Recover ``mcap_path`` if damaged (into ``scratch``, a folder of the caller's), decode
    the viewer's streams (``streams_of``: `read_streams` or a `ViewHelper`'s) and send Rerun's
    import of it to ``rec``, every time plus ``offset_ns`` (int64 ns; 0 for a lone session).
    The layers are not sent yet."""
    source, report = mcap_path, None
    if not has_footer(mcap_path):
        source = scratch / "recovered.mcap"
        report = _recover(mcap_path, source)
    scanned = streams_of(source)
    streams = scanned.streams
    if streams is None:
        reason = "; ".join(report.problems) if report else "no message"
        raise ViewerError(f"{mcap_path}: no readable message ({reason})")
    try:
        send_mcap(rec, source, offset_ns)
    except Exception as err:  # rerun raises plain exceptions for unreadable files
        raise ViewerError(f"{mcap_path}: Rerun cannot import the MCAP: {err}") from err
    first, last = streams.t_range_ns
    recovery = None
    if report is not None or scanned.damaged_chunks:
        if report is None:  # intact summary but a damaged chunk inside
            report = _recover(mcap_path, scratch / "checked.mcap")
        recovery = describe_recovery(report, (last - first) / 1e9)
    if offset_ns:
        streams = streams.shifted(offset_ns)
    session_id = streams.facts.get("session_id") or mcap_path.stem
    series = _theta_series(streams, session_id, evaluation_dir, offset_ns)
    return LoadedSession(session_id, streams, series, recovery)


def _recover(mcap_path: Path, dest: Path) -> RecoveryReport:
    """`recover_mcap` (imported for a damaged file only: it brings the ``mcap`` writer)."""
    from phri_data.store.mcapfile.recovery import recover_mcap

    return recover_mcap(mcap_path, dest)


def _theta_series(
    streams: SessionStreams, session_id: str, evaluation_dir: Path | None, offset_ns: int
) -> list[layers.ThetaSeries]:
    series = []
    if streams.theta_t_ns.size:
        learner = streams.facts.get("learner", "learner")
        label = f"{learner} (recorded online)"
        series.append(layers.ThetaSeries("recorded", label, streams.theta_t_ns, streams.theta))
    if evaluation_dir is not None:
        from phri_data.viz.evaluation import evaluation_thetas  # pyarrow.parquet: 0.05 s

        for learner, (t_ns, theta) in evaluation_thetas(evaluation_dir, session_id).items():
            t_ns = t_ns + np.int64(offset_ns)
            series.append(layers.ThetaSeries(learner, f"{learner} (replay)", t_ns, theta))
    return series


def _send_layers(
    rec: rr.RecordingStream,
    streams: SessionStreams,
    series: list[layers.ThetaSeries],
    recovery: str | None,
    scenes: SceneSource,
) -> None:
    features = streams.feature_names
    rec.send_blueprint(default_blueprint(features, layers.force_source(streams)))
    send_session_layers(rec, streams, series, scenes)
    labels = tuple(s.label for s in series)
    layers.send_info(rec, info_markdown(streams, labels, recovery))


def send_session_layers(
    rec: rr.RecordingStream,
    streams: SessionStreams,
    series: list[layers.ThetaSeries],
    scenes: SceneSource = task_scene,
) -> None:
    """Every layer of one session but the layout and the info panel, at the streams' times;
    the task scene from ``scenes`` (task name -> scene, e.g. a `ViewHelper`'s)."""
    features = streams.feature_names
    layers.send_force(rec, streams)
    layers.send_hand(rec, streams)
    layers.send_plans(rec, streams)
    scene = scenes(streams.facts.get("task", ""))
    if scene is not None:
        layers.send_scene(rec, scene)
    layers.send_thetas(rec, features, series, streams.theta_star, streams.t_range_ns)
    layers.send_events(rec, streams.events)
    feedback_layers.send_feedback(rec, streams)


def info_markdown(streams: SessionStreams, learners: tuple[str, ...], recovery: str | None) -> str:
    """The metadata panel: session facts, human-model parameters, θ series, feedback records
    per kind, recovery note."""
    facts = dict(streams.facts)
    params = facts.pop("human_params", "")
    lines = [f"# Session `{facts.get('session_id', '?')}`", ""]
    if recovery is not None:
        lines += [f"> **Damaged file:** {recovery}", ""]
    lines += ["| fact | value |", "|---|---|"]
    lines += [f"| {k} | `{v}` |" for k, v in sorted(facts.items())]
    lines += human_params_lines(facts.get("human", "?"), params)
    if learners:
        lines += ["", "## θ̂ series", ""] + [f"- {name}" for name in learners]
    counts = feedback_layers.feedback_counts(streams.feedback)
    if counts:
        lines += ["", "## Feedback", ""] + [f"- {kind}: {n}" for kind, n in counts.items()]
    return "\n".join(lines) + "\n"


def human_params_lines(human: object, params_json: str) -> list[str]:
    """The info panel's section on the human model: a table of the parameters in
    ``params_json`` (a JSON object; no lines for an empty or malformed one)."""
    params = _json_object(params_json)
    if not params:
        return []
    lines = ["", f"## Human model `{human}`", "", "| parameter | value |", "|---|---|"]
    return lines + [f"| {k} | {_fmt(v)} |" for k, v in sorted(params.items())]


def _fmt(value: object) -> str:
    return f"{value:.4g}" if isinstance(value, float) else f"`{value}`"


def _json_object(text: str) -> dict[str, object]:
    try:
        value = json.loads(text) if text else {}
    except json.JSONDecodeError:
        return {}
    return value if isinstance(value, dict) else {}
