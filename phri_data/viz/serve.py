"""`phri view --serve`: host the web viewer with ``rerun --serve-web`` and leave nothing behind.

* **Ports.** Both ports are checked before the server starts; a busy one is a `ViewerError`
  naming it (the CLI: one line, exit status 2). Port 0 picks a free port. If the server still
  fails to bind ("Address already in use": another program took the port in between), that is
  the same error.
* **Ready means ready.** `serve` announces the URL only once both ports accept connections, the
  server process is alive and, on Linux, the listening sockets belong to the server's own
  process group (so a foreign server that holds a port is never announced as ours).
* **Nothing survives.** The server runs in its own process group (the ``rerun`` launcher and
  the viewer binary it starts). SIGINT, SIGTERM and SIGHUP become `Stopped`
  (`stopping_on_signals`); on every way out of `serve` (signal, error, the server exiting) the
  signal received, or SIGTERM, is sent to the whole group, then SIGKILL after a grace period.
  Only a SIGKILL of phri itself, which no process can catch, leaves the server running.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import signal
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import IO, Final

from phri_data.errors import ViewerError

READY_TIMEOUT_S: Final = 60.0
"""How long the server may take to listen on both ports (generous: a loaded machine)."""
STOP_GRACE_S: Final = 5.0
"""How long the server group has to exit after the forwarded signal, before SIGKILL."""
STOP_SIGNALS: Final = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
_POLL_S: Final = 0.1
_ANSI = re.compile(rb"\x1b\[[0-9;]*m")
_BUSY_ADDR = re.compile(r":(\d+)\): Address already in use")


class Stopped(BaseException):
    """SIGINT, SIGTERM or SIGHUP arrived (a BaseException, like KeyboardInterrupt, so that no
    ``except Exception`` swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_status(self) -> int:
        """128 + the signal number, as for a process killed by that signal."""
        return 128 + self.signum


class SignalGuard:
    """State of `stopping_on_signals`: the first stop signal received, and whether raising is
    deferred (while a child is being started or stopped)."""

    def __init__(self) -> None:
        self.received: int | None = None
        self.deferred = False

    def handle(self, signum: int, frame: FrameType | None) -> None:
        """Signal handler: remember the signal and raise `Stopped` unless deferred."""
        if self.received is None:
            self.received = signum
        if not self.deferred:
            raise Stopped(signum)

    @contextlib.contextmanager
    def defer(self) -> Iterator[None]:
        """Hold signals back in the block; raise `Stopped` after it if one came meanwhile."""
        self.deferred = True
        try:
            yield
        finally:
            self.deferred = False
        if self.received is not None:
            raise Stopped(self.received)


@contextlib.contextmanager
def stopping_on_signals() -> Iterator[SignalGuard]:
    """Turn SIGINT, SIGTERM and SIGHUP into `Stopped` in the block (main thread only; elsewhere
    the handlers cannot be installed and the guard only records nothing)."""
    guard = SignalGuard()
    if threading.current_thread() is not threading.main_thread():
        yield guard
        return
    previous = {signum: signal.signal(signum, guard.handle) for signum in STOP_SIGNALS}
    try:
        yield guard
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@dataclass(frozen=True)
class Endpoint:
    """Where the web viewer (HTTP) and its gRPC data server listen."""

    bind: str
    web_port: int
    grpc_port: int

    @property
    def host(self) -> str:
        """The address a local client connects to (loopback for a wildcard bind)."""
        return "127.0.0.1" if self.bind in ("0.0.0.0", "::", "") else self.bind

    @property
    def url(self) -> str:
        """The web viewer's URL, pointing it at this endpoint's gRPC server."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.web_port}/?url=rerun%2Bhttp://{host}:{self.grpc_port}/proxy"


_FLAGS: Final = {"web_port": "--web-port", "grpc_port": "--grpc-port"}


def resolve_endpoint(bind: str, web_port: int, grpc_port: int) -> Endpoint:
    """Check both ports on ``bind`` (0 picks a free one); `ViewerError` for a busy one."""
    for name, port in (("web_port", web_port), ("grpc_port", grpc_port)):
        if not 0 <= port <= 65535:
            raise ViewerError(f"{_FLAGS[name]} {port}: a port is 0 (any free port) to 65535")
    if web_port and web_port == grpc_port:
        raise ViewerError(f"--web-port and --grpc-port are both {web_port}; they must differ")
    with contextlib.ExitStack() as held:  # hold picked ports until both are chosen
        ports = {}
        for name, port in (("web_port", web_port), ("grpc_port", grpc_port)):
            sock = held.enter_context(_bound_socket(bind, port, _FLAGS[name]))
            ports[name] = int(sock.getsockname()[1])
    return Endpoint(bind, ports["web_port"], ports["grpc_port"])


def serve_command(rerun: str, rrd: Path, endpoint: Endpoint) -> list[str]:
    """The ``rerun`` command line that serves ``rrd`` to the web viewer at ``endpoint``."""
    return [
        rerun,
        "--serve-web",
        "--bind",
        endpoint.bind,
        "--web-viewer-port",
        str(endpoint.web_port),
        "--port",
        str(endpoint.grpc_port),
        str(rrd),
    ]


def serve(
    command: list[str],
    endpoint: Endpoint,
    guard: SignalGuard,
    announce: Callable[[str], None],
    ready_timeout: float = READY_TIMEOUT_S,
) -> None:
    """Run the server ``command`` for ``endpoint``; call ``announce(url)`` once it listens.

    Returns when Ctrl-C (SIGINT) stops a server that was announced; SIGTERM and SIGHUP (and
    SIGINT before the announcement) propagate as `Stopped`. A server that fails to start or
    exits by itself is a `ViewerError` (a busy port names the port). The server's process
    group is gone when this returns or raises.
    """
    announced = False
    with tempfile.TemporaryFile() as log:  # the server's output, for error messages
        child: subprocess.Popen[bytes] | None = None
        try:
            with guard.defer():  # a signal now would orphan the child being started
                try:
                    child = subprocess.Popen(
                        command,
                        stdin=subprocess.DEVNULL,
                        stdout=log,
                        stderr=log,
                        start_new_session=True,
                    )
                except OSError as err:
                    raise ViewerError(f"cannot start {command[0]}: {err}") from err
            _wait_listening(child, endpoint, log, ready_timeout)
            with guard.defer():  # a Ctrl-C right after the URL is shown is a normal stop
                announce(endpoint.url)
                announced = True
            status = child.wait()
            raise _failure(status, log, endpoint)
        except Stopped as stop:
            if announced and stop.signum == signal.SIGINT:
                return
            raise
        finally:
            guard.deferred = True  # no second signal may cut the clean-up short
            try:
                if child is not None:
                    stop_group(child, guard.received or signal.SIGTERM)
            finally:
                guard.deferred = False


def stop_group(child: subprocess.Popen[bytes], signum: int) -> None:
    """Send ``signum`` to the child's process group, SIGKILL it after `STOP_GRACE_S`, and
    return once no process of the group is left."""
    for sig in (signum, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, sig)
        deadline = time.monotonic() + STOP_GRACE_S
        while time.monotonic() < deadline:
            child.poll()  # reap the launcher so that it leaves the group
            if not _group_alive(child.pid):
                return
            time.sleep(0.02)
    child.wait()


def _group_alive(pgid: int) -> bool:
    """Whether a live (non-zombie) process is left in group ``pgid``."""
    if Path("/proc/self/stat").is_file():
        return bool(_group_members(pgid))
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _group_members(pgid: int) -> list[int]:
    """Pids of the live processes of group ``pgid``, from Linux /proc (a zombie whose parent
    has not reaped it yet holds nothing and does not count)."""
    members = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        with contextlib.suppress(OSError, ValueError, IndexError):
            stat = Path(entry.path, "stat").read_text()
            fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) "
            if fields[0] not in ("Z", "X") and int(fields[2]) == pgid:
                members.append(int(entry.name))
    return members


@contextlib.contextmanager
def _bound_socket(bind: str, port: int, flag: str) -> Iterator[socket.socket]:
    """A TCP socket listening on ``(bind, port)`` as the server would (SO_REUSEADDR, bind,
    listen, like Rerun's listener), or `ViewerError` saying why that port cannot be used."""
    try:
        infos = socket.getaddrinfo(bind, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as err:
        raise ViewerError(f"--bind {bind}: not an address to listen on ({err})") from err
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address)
            sock.listen()
        except OSError as err:
            if err.errno == errno.EADDRINUSE:
                raise ViewerError(_busy(port, flag, bind)) from err
            raise ViewerError(f"{flag} {port} on {bind}: cannot listen ({err.strerror})") from err
        yield sock
    finally:
        sock.close()


def _busy(port: int, flag: str, bind: str) -> str:
    return (
        f"port {port} ({flag}) on {bind} is already in use (another `phri view --serve`?); "
        f"stop that program or pass another port ({flag} 0 picks a free one)"
    )


def _wait_listening(
    child: subprocess.Popen[bytes], endpoint: Endpoint, log: IO[bytes], timeout: float
) -> None:
    """Return once the server listens on both ports (see module docstring)."""
    ports = (endpoint.web_port, endpoint.grpc_port)
    deadline = time.monotonic() + timeout
    while True:
        status = child.poll()
        if status is not None:
            raise _failure(status, log, endpoint)
        listening = all(_accepts(endpoint.host, port) for port in ports)
        if listening and _owns(child.pid, ports) and child.poll() is None:
            return
        if time.monotonic() > deadline:
            raise ViewerError(
                f"the web viewer did not listen on ports {ports[0]} and {ports[1]} within "
                f"{timeout:.0f} s ({_last_line(log)})"
            )
        time.sleep(_POLL_S)


def _accepts(host: str, port: int) -> bool:
    try:
        socket.create_connection((host, port), timeout=1.0).close()
    except OSError:
        return False
    return True


def _owns(pgid: int, ports: tuple[int, ...]) -> bool:
    """Whether processes of group ``pgid`` hold a listening socket on every one of ``ports``
    (Linux /proc; elsewhere True, the connection test then stands alone)."""
    tables = [Path("/proc/net/tcp"), Path("/proc/net/tcp6")]
    if not tables[0].is_file():
        return True
    listening: dict[int, set[str]] = {port: set() for port in ports}
    for table in tables:
        with contextlib.suppress(OSError):
            for row in table.read_text().splitlines()[1:]:
                fields = row.split()
                port = int(fields[1].rsplit(":", 1)[1], 16)
                if fields[3] == "0A" and port in listening:  # 0A: LISTEN
                    listening[port].add(f"socket:[{fields[9]}]")
    ours = _group_sockets(pgid)
    return all(inodes & ours for inodes in listening.values())


def _group_sockets(pgid: int) -> set[str]:
    """``socket:[inode]`` links of every open file of every process in group ``pgid``."""
    found: set[str] = set()
    for pid in _group_members(pgid):
        with contextlib.suppress(OSError):
            for fd in os.scandir(f"/proc/{pid}/fd"):
                with contextlib.suppress(OSError):
                    found.add(os.readlink(fd.path))
    return found


def _log_text(log: IO[bytes]) -> str:
    log.flush()
    log.seek(0)
    return _ANSI.sub(b"", log.read()).decode("utf-8", "replace")


def _last_line(log: IO[bytes]) -> str:
    lines = [line.strip() for line in _log_text(log).splitlines() if line.strip()]
    errors = [line for line in lines if "error" in line.lower() or "WARN" in line]
    return (errors or lines or ["no output"])[-1]


def _failure(status: int, log: IO[bytes], endpoint: Endpoint) -> ViewerError:
    """The error for a server that exited with ``status``; a busy port names the port."""
    text = _log_text(log)
    if "Address already in use" in text:
        named = _BUSY_ADDR.search(text)
        for flag, port in (("--web-port", endpoint.web_port), ("--grpc-port", endpoint.grpc_port)):
            if named is not None and int(named.group(1)) == port:
                return ViewerError(_busy(port, flag, endpoint.bind))
        for flag, port in (("--web-port", endpoint.web_port), ("--grpc-port", endpoint.grpc_port)):
            try:
                with _bound_socket(endpoint.bind, port, flag):
                    pass
            except ViewerError as err:
                return err
        ports = f"{endpoint.web_port} or {endpoint.grpc_port}"
        return ViewerError(f"port {ports} on {endpoint.bind} is already in use")
    return ViewerError(f"the web viewer stopped with exit status {status}: {_last_line(log)}")
