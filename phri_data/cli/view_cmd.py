"""`phri view`: open a session (simulated or imported) in the Rerun viewer."""

from __future__ import annotations

from pathlib import Path

import typer

HELP = """Open one session (simulated or imported) in the Rerun viewer.

Shows the animated arm (URDF + /tf), the human force as an arrow at the end effector, the measured and Kalman-predicted hand with its 2σ ellipsoid, the planned, deformed and executed paths, the task scene, θ̂(t) against θ* (one series per learner with --evaluation), correction events and the session metadata, in a default layout. Time is session seconds since the session start (one duration timeline for the arm and every layer). An imported study session, which logged joint torques but no wrench, shows ‖τ_H‖ in total and per joint (N·m) in the force panel instead.

PATH is a session .mcap file or a dataset folder (then --session picks the session). A truncated or damaged MCAP (a killed recorder) is recovered: every complete chunk is shown and the command says how much was readable.

By default the native viewer is spawned; --save writes an .rrd instead (open it later with `rerun FILE.rrd`); --serve hosts the web viewer on 127.0.0.1 and prints its URL.

Without --save the recording goes to a private temporary folder (mode 0700, one per run) that is removed when the command exits; the native viewer reads it from its standard input, so it keeps the data.

--serve prints the URL only once both ports accept connections and belong to the server it started. A busy port is one line naming the port and exit status 2 (port 0 picks a free port). Ctrl-C stops the server (exit status 0), SIGTERM and SIGHUP too (exit status 143 and 129); each is forwarded to the server's whole process group, and no rerun process outlives the command.

Example:

  phri record --task cup --learner map --sessions 1 --out runs/cup

  phri evaluate runs/cup --learners map,map-onefeat,qmdp,none --out runs/cup-eval

  phri view runs/cup --session cup-map-rational-s0-0000 --evaluation runs/cup-eval --save cup.rrd

  phri view runs/cup --session cup-map-rational-s0-0000 --serve --web-port 0 --grpc-port 0
"""  # noqa: E501


def view(
    path: Path = typer.Argument(..., help="A session .mcap file or a dataset directory."),
    session: str | None = typer.Option(None, help="Session id inside a dataset directory."),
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
        help="gRPC port the web viewer reads from (--serve); 0 picks a free port.",
    ),
) -> None:
    from phri_data.viz import serve as server
    from phri_data.viz import view as viewer

    with server.stopping_on_signals() as guard:
        try:
            # ports first: a busy one fails before the recording is built
            endpoint = server.resolve_endpoint(bind, web_port, grpc_port) if serve else None
            with viewer.private_folder() as scratch:  # removed on every way out
                result, source = viewer.view(path, session, evaluation, save, scratch)
                if result.recovery is not None:
                    typer.echo(f"{source.mcap_path}: damaged MCAP, {result.recovery}")
                learners = ", ".join(result.learners) or "none"
                typer.echo(f"session {result.session_id}: θ̂ series: {learners}")
                if save is not None:
                    typer.echo(f"wrote {result.rrd_path} (open it with `rerun {result.rrd_path}`)")
                if endpoint is not None:
                    command = server.serve_command(viewer.rerun_cli(), result.rrd_path, endpoint)
                    server.serve(command, endpoint, guard, _announce)
                elif save is None:
                    viewer.spawn_viewer(result.rrd_path)
                    typer.echo(f"opened session {result.session_id} in the Rerun viewer")
        except server.Stopped as stop:
            typer.echo(f"phri: stopped by {stop}", err=True)
            raise typer.Exit(stop.exit_status) from None


def _announce(url: str) -> None:
    typer.echo(f"serving the web viewer at {url}")
    typer.echo("press Ctrl-C to stop")
