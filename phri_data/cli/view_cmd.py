"""`phri view`: open a session (simulated or imported) in the Rerun viewer."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from phri_data.errors import ViewerError

if TYPE_CHECKING:
    from phri_data.viz.campaign import CampaignResult
    from phri_data.viz.recording import NativeViewer

HELP = """Open one session (simulated or imported), or every episode of a campaign, in the Rerun viewer.

Shows the animated arm (URDF + /tf), the human force as an arrow at the end effector, the measured and Kalman-predicted hand with its 2σ ellipsoid, the planned, deformed and executed paths, the task scene, θ̂(t) against θ* (one series per learner with --evaluation), correction events and the session metadata, in a default layout. Time is session seconds since the session start (one duration timeline for the arm and every layer). An imported study session, which logged joint torques but no wrench, shows ‖τ_H‖ in total and per joint (N·m) in the force panel instead.

PATH is a session .mcap file or a dataset folder (then --session picks the session). A truncated or damaged MCAP (a killed recorder) is recovered: every complete chunk is shown and the command says how much was readable.

--campaign ID (with a dataset folder, instead of --session) shows every episode of a campaign recorded with `phri record --episodes K` in one recording, in episode order on the same session-time axis: episode e starts at the summed durations (sessions.parquet duration_s, each rounded to whole ns) of the episodes before it, so the arm, the plots and θ̂ run on from the first episode to the last. Each episode's start is an "episode e: SESSION" row in the events panel and a marker on the time line; the metadata panel has a table of the episodes (start, duration, corrections, effort, regret, return) and the facts they share. --evaluation adds each episode's replayed θ̂, shifted alike.

By default the session is streamed to the native viewer; --save writes an .rrd instead (open it later with `rerun FILE.rrd`); --serve hosts the web viewer on 127.0.0.1 and prints its URL.

Without --save or --serve nothing is written to disk: the recording is sent to the native viewer over gRPC on 127.0.0.1:--grpc-port (default 9876) as it is built, so the viewer opens at once and fills in; a viewer already listening on that port gets the session (as a new recording), otherwise one is started there (`rerun --bind 127.0.0.1`: loopback only), detached, and keeps the data after the command exits. Without a display (Linux: DISPLAY and WAYLAND_DISPLAY unset) this is refused before any work, with a hint to use --save or --serve.

With --serve the recording goes to a private temporary folder (mode 0700, one per run) that is removed when the command exits.

--serve prints the URL only once both ports accept connections and belong to the server it started. A busy port is one line naming the port and exit status 2 (port 0 picks a free port). Ctrl-C stops the server (exit status 0), SIGTERM and SIGHUP too (exit status 143 and 129); each is forwarded to the server's whole process group, and no rerun process outlives the command.

Example:

  phri record --task cup --learner map --sessions 1 --out runs/cup

  phri evaluate runs/cup --learners map,map-onefeat,qmdp,none --out runs/cup-eval

  phri view runs/cup --session cup-map-rational-s0-0000 --evaluation runs/cup-eval --save cup.rrd

  phri view runs/cup --session cup-map-rational-s0-0000 --serve --web-port 0 --grpc-port 0

  phri record --task reach --learner gp-q --sessions 1 --episodes 5 --out runs/reach-curve

  phri view runs/reach-curve --campaign reach-gp-q-rational-s0-0000 --save curve.rrd
"""  # noqa: E501


def view(
    path: Path = typer.Argument(..., help="A session .mcap file or a dataset directory."),
    session: str | None = typer.Option(None, help="Session id inside a dataset directory."),
    campaign: str | None = typer.Option(
        None,
        help="Campaign id inside a dataset directory (phri record --episodes K): every episode "
        "on one time axis, in episode order. Not with --session.",
    ),
    evaluation: Path | None = typer.Option(
        None, help="A `phri evaluate` output folder: adds θ̂(t) of every learner it replayed."
    ),
    save: Path | None = typer.Option(None, help="Write the recording to this .rrd file."),
    serve: bool = typer.Option(False, help="Serve the web viewer (127.0.0.1) and print its URL."),
    bind: str = typer.Option("127.0.0.1", help="Address --serve binds to."),
    web_port: int = typer.Option(
        9090, min=0, max=65535, help="HTTP port of the web viewer (--serve); 0 picks a free port."
    ),
    grpc_port: int = typer.Option(
        9876,
        min=0,
        max=65535,
        help="gRPC port the web viewer reads from (--serve), or of the native viewer (a "
        "viewer already listening there gets the session); 0 picks a free port.",
    ),
) -> None:
    from phri_data.viz import serve as server
    from phri_data.viz import view as viewer

    with server.stopping_on_signals() as guard:
        try:
            if session is not None and campaign is not None:
                raise ViewerError(
                    f"--session {session!r} and --campaign {campaign!r}: pass one of them, not both"
                )
            # ports (or the display) first: a busy one fails before the recording is built
            endpoint = server.resolve_endpoint(bind, web_port, grpc_port) if serve else None
            native = None if serve or save is not None else viewer.native_viewer(grpc_port)
            with contextlib.ExitStack() as scope:
                # only --serve needs a file it does not keep: in a private folder, removed on
                # every way out
                scratch = scope.enter_context(viewer.private_folder()) if serve else None
                if campaign is not None:
                    shown = viewer.view_campaign(path, campaign, evaluation, save, scratch, native)
                    _describe_campaign(shown)
                    rrd, what = shown.rrd_path, f"campaign {shown.campaign_id}"
                else:
                    rrd, what = _view_session(path, session, evaluation, save, scratch, native)
                if save is not None:
                    typer.echo(f"wrote {rrd} (open it with `rerun {rrd}`)")
                if endpoint is not None and rrd is not None:
                    command = server.serve_command(viewer.rerun_cli(), rrd, endpoint)
                    server.serve(command, endpoint, guard, _announce)
                elif native is not None:
                    typer.echo(f"opened {what} in the Rerun viewer (127.0.0.1:{native.port})")
        except server.Stopped as stop:
            typer.echo(f"phri: stopped by {stop}", err=True)
            raise typer.Exit(stop.exit_status) from None


def _view_session(
    path: Path,
    session: str | None,
    evaluation: Path | None,
    save: Path | None,
    scratch: Path | None,
    native: NativeViewer | None,
) -> tuple[Path | None, str]:
    """Build one session's recording and say what it holds: (its .rrd or None when streamed,
    "session ID")."""
    from phri_data.viz import view as viewer

    result, source = viewer.view(path, session, evaluation, save, scratch, native)
    if result.recovery is not None:
        typer.echo(f"{source.mcap_path}: damaged MCAP, {result.recovery}")
    learners = ", ".join(result.learners) or "none"
    typer.echo(f"session {result.session_id}: θ̂ series: {learners}")
    return result.rrd_path, f"session {result.session_id}"


def _describe_campaign(result: CampaignResult) -> None:
    for mcap, recovery in result.recoveries:
        typer.echo(f"{mcap}: damaged MCAP, {recovery}")
    ids = result.session_ids
    span = f"{ids[0]} … {ids[-1]}" if len(ids) > 1 else ids[0]
    learners = ", ".join(result.learners) or "none"
    typer.echo(
        f"campaign {result.campaign_id}: {len(ids)} episodes ({span}), "
        f"{result.duration_ns / 1e9:.3f} s; θ̂ series: {learners}"
    )


def _announce(url: str) -> None:
    typer.echo(f"serving the web viewer at {url}")
    typer.echo("press Ctrl-C to stop")
