"""`phri view`: open a session (simulated or imported) in the Rerun viewer."""

from __future__ import annotations

import contextlib
import subprocess
from pathlib import Path

import typer

HELP = """Open one session (simulated or imported) in the Rerun viewer.

Shows the animated arm (URDF + /tf), the human force as an arrow at the end effector, the measured and Kalman-predicted hand with its 2σ ellipsoid, the planned, deformed and executed paths, the task scene, θ̂(t) against θ* (one series per learner with --evaluation), correction events and the session metadata, in a default layout.

PATH is a session .mcap file or a dataset folder (then --session picks the session). A truncated or damaged MCAP (a killed recorder) is recovered: every complete chunk is shown and the command says how much was readable.

By default the native viewer is spawned; --save writes an .rrd instead (open it later with `rerun FILE.rrd`); --serve hosts the web viewer on 127.0.0.1 and prints its URL.

Example:

  phri record --task cup --learner map --sessions 1 --out runs/cup

  phri evaluate runs/cup --learners map,map-onefeat,qmdp,none --out runs/cup-eval

  phri view runs/cup --session cup-map-rational-s0-0000 --evaluation runs/cup-eval --save cup.rrd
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
    web_port: int = typer.Option(9090, help="HTTP port of the web viewer (--serve)."),
    grpc_port: int = typer.Option(9876, help="gRPC port the web viewer reads from (--serve)."),
) -> None:
    from phri_data.viz import view as viewer

    result, source = viewer.view(path, session, evaluation, save)
    if result.recovery is not None:
        typer.echo(f"{source.mcap_path}: damaged MCAP, {result.recovery}")
    learners = ", ".join(result.learners) or "none"
    typer.echo(f"session {result.session_id}: θ̂ series: {learners}")
    if save is not None:
        typer.echo(f"wrote {result.rrd_path} (open it with `rerun {result.rrd_path}`)")
    if serve:
        command = viewer.serve_command(result.rrd_path, bind, web_port, grpc_port)
        typer.echo(f"serving the web viewer at {viewer.web_url(bind, web_port, grpc_port)}")
        typer.echo("press Ctrl-C to stop")
        with contextlib.suppress(KeyboardInterrupt):
            subprocess.run(command, check=False)
        return
    if save is None:
        viewer.spawn_viewer(result.rrd_path)
        typer.echo(f"opened {result.rrd_path} in the Rerun viewer")
