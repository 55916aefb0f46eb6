"""`phri view --serve` as a user runs it: a real `rerun --serve-web`, real ports, real signals,
and a real headless Chromium that must show the requested session, never the previous one."""

from __future__ import annotations

import base64
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import psutil
import pytest
from helpers import rerun_cli, rrd_rows

from phri_data.cli.main import main
from phri_data.errors import ViewerError
from phri_data.store.mcapfile.scan import scan_mcap
from phri_data.viz import serve as server
from phri_data.viz.view import rerun_cli as rerun_exe

CHROMIUM = Path("/usr/bin/chromium")
BROWSER_ARGS = [
    "--use-angle=swiftshader",  # software WebGL: renders without a GPU
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-gpu",  # no GPU process: WebGL still renders, on SwiftShader, a little faster
    # no network beyond this machine: every host name but localhost fails at once
    "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1 , EXCLUDE localhost",
]
URL_RE = re.compile(r"http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp://127\.0\.0\.1:(\d+)/proxy")
FORCE = ("/world/human/force", "Arrows3D:vectors")
START_TIMEOUT_S = 120.0  # import + building the .rrd + the server, on a loaded machine
GONE_TIMEOUT_S = 15.0  # the server's group gets SIGTERM, then SIGKILL after 5 s


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two short `cup` sessions (two different recording ids)."""
    out = tmp_path_factory.mktemp("serve") / "ds"
    args = ["record", "--task", "cup", "--sessions", "2", "--duration", "2", "--seed", "0"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    return out


def _session_ids(dataset: Path) -> list[str]:
    return sorted(p.stem for p in (dataset / "sessions").glob("*.mcap"))


@dataclass
class Served:
    """A running `phri view --serve` child of the test."""

    proc: subprocess.Popen[str]
    url: str
    web_port: int
    grpc_port: int
    rerun: list[psutil.Process]
    """Every descendant of the phri process once the URL was printed."""


def _serve_args(dataset: Path, session: str, web: int, grpc: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "phri_data.cli.main",
        "view",
        str(dataset),
        "--session",
        session,
        "--serve",
        "--web-port",
        str(web),
        "--grpc-port",
        str(grpc),
    ]


def _env(tmpdir: Path) -> dict[str, str]:
    """The environment of a phri child whose temporary files go to ``tmpdir``."""
    tmpdir.mkdir(parents=True, exist_ok=True)
    return {**os.environ, "RERUN_ANALYTICS": "0", "TMPDIR": str(tmpdir)}


@contextmanager
def serving(
    dataset: Path, session: str, tmpdir: Path, web: int = 0, grpc: int = 0
) -> Iterator[Served]:
    """Start `phri view --serve` and yield once it printed its URL. On leaving, a phri still
    running gets SIGTERM, and anything of it left (a failed test) is killed."""
    proc = subprocess.Popen(
        _serve_args(dataset, session, web, grpc),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(tmpdir),
        start_new_session=True,
    )
    lines: queue.Queue[str] = queue.Queue()
    assert proc.stdout is not None
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True).start()
    descendants: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        url = ""
        while not url:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                if proc.poll() is not None:
                    pytest.fail(f"phri view --serve exited {proc.returncode}: {_stderr(proc)}")
                assert time.monotonic() < deadline, "phri view --serve printed no URL"
                continue
            if "serving the web viewer at " in line:
                url = line.split(" at ", 1)[1].strip()
        match = URL_RE.fullmatch(url)
        assert match, url
        descendants = psutil.Process(proc.pid).children(recursive=True)
        yield Served(proc, url, int(match[1]), int(match[2]), descendants)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            with suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=60)
        for p in descendants:  # safety net for a failed test only
            with suppress(psutil.Error):
                p.kill()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _stderr(proc: subprocess.Popen[str]) -> str:
    assert proc.stderr is not None
    return proc.stderr.read()


def _alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    """The processes of ``procs`` still running (a zombie is not)."""
    alive = []
    for p in procs:
        with suppress(psutil.NoSuchProcess):
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
    return alive


def _wait_gone(
    procs: list[psutil.Process], timeout: float = GONE_TIMEOUT_S
) -> list[psutil.Process]:
    deadline = time.monotonic() + timeout
    while _alive(procs) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(procs)


def _port_free(port: int) -> bool:
    """Whether a server could listen on 127.0.0.1:``port`` now (as `rerun` binds it)."""
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("127.0.0.1", port))
            sock.listen()
        except OSError:
            return False
    return True


def _private_folders(tmpdir: Path) -> list[Path]:
    return sorted(tmpdir.glob("phri-view-*"))


@pytest.mark.parametrize(
    ("signum", "status"),
    [
        (signal.SIGTERM, 128 + signal.SIGTERM),
        (signal.SIGHUP, 128 + signal.SIGHUP),
        (signal.SIGINT, 0),
    ],
    ids=["SIGTERM", "SIGHUP", "SIGINT"],
)
def test_signal_stops_the_server_frees_the_ports_and_removes_the_folder(
    dataset: Path, tmp_path: Path, signum: int, status: int
) -> None:
    session = _session_ids(dataset)[0]
    tmpdir = tmp_path / "tmp"
    with serving(dataset, session, tmpdir) as served:
        rerun = [p for p in served.rerun if "rerun" in " ".join(p.cmdline())]
        assert rerun, [p.cmdline() for p in served.rerun]
        assert not _port_free(served.web_port) and not _port_free(served.grpc_port)
        (folder,) = _private_folders(tmpdir)  # one private folder per run, only ours
        assert folder.stat().st_mode & 0o777 == 0o700
        assert (folder / "recording.rrd").is_file()
        if signum == signal.SIGTERM:  # the measured case: a second run on the busy ports
            _second_run_on_busy_ports_is_one_line(dataset, session, served, tmp_path / "tmp2")
        served.proc.send_signal(signum)
        assert served.proc.wait(timeout=60) == status
        assert _wait_gone(served.rerun) == [], "a rerun process survived phri"
        assert _port_free(served.web_port) and _port_free(served.grpc_port)
        assert _private_folders(tmpdir) == []
        said = _stderr(served.proc)  # Ctrl-C is the normal way to stop: no message
        assert said == (
            "" if signum == signal.SIGINT else f"phri: stopped by {signal.Signals(signum).name}\n"
        )


def _second_run_on_busy_ports_is_one_line(
    dataset: Path, session: str, served: Served, tmpdir: Path
) -> None:
    for flag, port, other in (
        ("--web-port", served.web_port, "--grpc-port"),
        ("--grpc-port", served.grpc_port, "--web-port"),
    ):
        args = _serve_args(dataset, session, 0, 0)
        args[args.index(flag) + 1] = str(port)
        assert args[args.index(other) + 1] == "0"
        res = subprocess.run(
            args, capture_output=True, text=True, env=_env(tmpdir), timeout=120, check=False
        )
        assert res.returncode == 2, res.stderr
        assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr
        assert res.stderr.startswith(f"phri: error: port {port} ({flag}) on 127.0.0.1 ")
        assert "serving the web viewer" not in res.stdout
        assert _private_folders(tmpdir) == []


@pytest.mark.parametrize("busy", ["web", "grpc", "both"])
def test_a_server_that_cannot_bind_is_an_error_naming_the_port(
    dataset: Path, tmp_path: Path, busy: str
) -> None:
    """The port check before the start passed, then another program took the port(s): the
    server's own "Address already in use" is caught, nothing is announced, nothing is left.
    With both ports taken, both accept connections at once: only the check that the listening
    sockets are the server's own keeps the URL from being announced."""
    mcap = dataset / "sessions" / f"{_session_ids(dataset)[0]}.mcap"
    rrd = tmp_path / "s.rrd"
    assert main(["view", str(mcap), "--save", str(rrd)]) == 0
    free = server.resolve_endpoint("127.0.0.1", 0, 0)
    with socket.socket() as taken_web, socket.socket() as taken_grpc:
        web, grpc = free.web_port, free.grpc_port
        for sock, name in ((taken_web, "web"), (taken_grpc, "grpc")):
            if busy in (name, "both"):
                sock.bind(("127.0.0.1", 0))
                sock.listen()
                port = int(sock.getsockname()[1])
                web, grpc = (port, grpc) if name == "web" else (web, port)
        endpoint = server.Endpoint("127.0.0.1", web, grpc)  # skips the check on purpose
        announced: list[str] = []
        before = {p.pid for p in psutil.Process().children(recursive=True)}
        named = {"web": rf"{web} \(--web-port\)", "grpc": rf"{grpc} \(--grpc-port\)"}
        either = "|".join(v for k, v in named.items() if busy in (k, "both"))
        with pytest.raises(ViewerError, match=rf"^port ({either}) on 127\.0\.0\.1 is already"):
            command = server.serve_command(rerun_exe(), rrd, endpoint)
            server.serve(command, endpoint, server.SignalGuard(), announced.append)
        assert announced == []
        left = [p for p in psutil.Process().children(recursive=True) if p.pid not in before]
        assert _alive(left) == []


def test_bad_port_is_one_line_and_exit_2(dataset: Path, tmp_path: Path) -> None:
    session = _session_ids(dataset)[0]
    res = subprocess.run(
        _serve_args(dataset, session, 70000, 0),
        capture_output=True,
        text=True,
        env=_env(tmp_path / "tmp"),
        timeout=120,
        check=False,
    )
    assert res.returncode == 2
    assert res.stderr.startswith("phri: error: ") and res.stderr.count("\n") == 1, res.stderr
    assert "70000" in res.stderr


# --- a real browser -------------------------------------------------------------------------

_SAVE_JS = """() => {
  const handle = window._handle;
  if (!handle || handle.has_panicked()) return handle ? "panicked" : "";
  let bytes;
  try { bytes = handle.save_recording(); } catch (e) { return ""; }  // nothing loaded yet
  let text = "";
  for (let i = 0; i < bytes.length; i += 32768)
    text += String.fromCharCode.apply(null, bytes.subarray(i, i + 32768));
  return btoa(text);
}"""
"""The active recording of the page's Rerun viewer (`WebHandle.save_recording`) as base64."""

_STORE_RE = re.compile(r'StoreId\(\s*Recording,\s*"([^"]*)",\s*"([^"]*)",\s*\)')


def _stores(rrd: Path) -> set[tuple[str, str]]:
    """(application id, recording id) of every recording in ``rrd``."""
    printed = rerun_cli("rrd", "print", rrd)
    assert printed.returncode == 0, printed.stderr
    return set(_STORE_RE.findall(printed.stdout))


def _wait_for_recording(page: object, out: Path, force_rows: int, timeout: float) -> None:
    """Poll the viewer in ``page`` until its active recording holds every force arrow of the
    session (the recording has loaded); the recording is left in ``out``."""
    deadline = time.monotonic() + timeout
    rows: dict[tuple[str, str], int] = {}
    while time.monotonic() < deadline:
        encoded = page.evaluate(_SAVE_JS)  # type: ignore[attr-defined]
        assert encoded != "panicked", "the Rerun web viewer crashed"
        if encoded:
            out.write_bytes(base64.b64decode(encoded))
            rows = rrd_rows(out)
            if rows.get(FORCE, 0) >= force_rows:
                return
        time.sleep(1.0)
    pytest.fail(f"the viewer did not load the recording in {timeout:.0f} s ({rows.get(FORCE)})")


def test_browser_shows_the_requested_session_never_the_previous_one(
    dataset: Path, tmp_path: Path, missing_tool: Callable[[str], NoReturn]
) -> None:
    """Two sessions served one after the other on the same ports, opened in the same browser
    tab at the same URL: each time the viewer holds the session asked for."""
    if not CHROMIUM.is_file():
        missing_tool(f"{CHROMIUM} is missing (Debian: apt-get install -y chromium)")
    try:
        from playwright import sync_api
    except ImportError:
        missing_tool('playwright is not installed (pip install -e ".[test]")')
    sessions = _session_ids(dataset)
    assert len(sessions) == 2
    web = grpc = 0  # the first run picks free ports, the second reuses them
    urls = []
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=BROWSER_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1024, "height": 640})
            for session in sessions:
                mcap = dataset / "sessions" / f"{session}.mcap"
                force_rows = len(scan_mcap(mcap, ["/human/wrench"]).messages["/human/wrench"])
                with serving(dataset, session, tmp_path / "tmp", web, grpc) as served:
                    web, grpc = served.web_port, served.grpc_port
                    urls.append(served.url)
                    page.goto(served.url, timeout=60_000)
                    assert page.title() == "Rerun Viewer"
                    shown = tmp_path / f"{session}-shown.rrd"
                    _wait_for_recording(page, shown, force_rows, timeout=90.0)
                    assert _stores(shown) == {("phri-data", session)}
                    page.screenshot(path=str(tmp_path / f"{session}.png"))
                    served.proc.send_signal(signal.SIGTERM)
                    assert served.proc.wait(timeout=60) == 128 + signal.SIGTERM
                assert _wait_gone(served.rerun) == []
        finally:
            browser.close()
    assert urls[0] == urls[1]  # the same URL, yet the second time the second session
    for session in sessions:
        assert (tmp_path / f"{session}.png").stat().st_size > 10_000
