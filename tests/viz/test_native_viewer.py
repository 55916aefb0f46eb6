"""The native viewer `phri view` starts listens on 127.0.0.1 only, and is not started twice.

The viewer is the real ``rerun`` of rerun-sdk, given ``--save FILE`` by a one-line wrapper so
that it runs as a headless receiver (no display here) with every argument `start_viewer`
passes it."""

from __future__ import annotations

import os
import signal
import socket
import stat
import sys
from pathlib import Path

from phri_data.viz.recording import VIEWER_HOST, NativeViewer, start_viewer


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind((VIEWER_HOST, 0))
        return int(sock.getsockname()[1])


def _listening_addresses(port: int) -> set[str]:
    """Local IPv4/IPv6 addresses (hex, as /proc/net lists them) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                found.add(address)
    return found


def test_the_started_viewer_binds_loopback_only_and_is_reused(tmp_path: Path) -> None:
    rerun = Path(sys.executable).with_name("rerun")
    wrapper = tmp_path / "viewer"
    wrapper.write_text(f'#!/bin/sh\nexec "{rerun}" --save "{tmp_path / "got.rrd"}" "$@"\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    viewer = NativeViewer(str(wrapper), _free_port())
    proc = start_viewer(viewer)
    assert proc is not None
    try:
        assert _listening_addresses(viewer.port) == {"0100007F"}  # 127.0.0.1, nothing else
        assert start_viewer(viewer) is None  # one listens: connect to it, start no other
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
