"""Executors: where the per-session tasks of `record`, `import` and `evaluate` run.

One Protocol (`Executor`), one registry (`EXECUTORS`, entry-point group
``phri_data.executors``), two implementations:

* ``process`` (the default): in-process for ``jobs = 1``, else a spawned local process pool of
  ``jobs`` workers, each with one BLAS thread.
* ``ray``: the same tasks as Ray remote functions (``pip install "phri-data[ray]"``). It joins
  the cluster at ``RAY_ADDRESS`` (``HOST:PORT`` of a head started by ``ray start --head``, or
  ``auto``) when that is set and not ``local``, one task per CPU on every node, and otherwise
  starts a private local Ray with ``jobs`` CPUs (dashboard off; Ray itself listens on the
  node's address, never loopback, behind its token authentication), which it shuts down when
  done. A ``HOST:PORT`` that nothing listens on is a one-line error at once (Ray itself
  retries for minutes). Tasks write their sessions' MCAPs and steps tables (record, import)
  or read them (evaluate) themselves and return only rows and hashes to the caller, which
  writes the other tables and the manifest: every node must see those folders at the caller's
  paths. On one machine it does; a cluster of several hosts needs them on a shared filesystem
  (NFS, a cluster file system) mounted at the same path.

Both yield results in submission order, whatever order the tasks finish in, so every output
built from them is byte-identical across executors and ``jobs``. A task function must be a
module-level function and its argument and result picklable (the transport, never data files).
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import socket
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

from phri_data.errors import ConfigError
from phri_data.registry import Registry

T = TypeVar("T")
R = TypeVar("R")

BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class Executor(Protocol):
    """Runs ``fn`` over ``items`` and yields the results in the order of ``items``."""

    def map_ordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[R]: ...


MAX_JOBS = 1024
"""Most parallel tasks: each process worker holds ~0.35 GB (MuJoCo, pinocchio, one session), so
1024 is past any one machine's cores and memory; a Ray cluster is sized by RAY_ADDRESS anyway."""

ExecutorFactory = Callable[[int], Executor]
"""``factory(jobs)`` -> an executor with at most ``jobs`` tasks running at once."""

EXECUTORS: Registry[ExecutorFactory] = Registry("executor", entry_point_group="phri_data.executors")


def make_executor(name: str, jobs: int) -> Executor:
    """The executor ``name`` (process, ray, ...) for ``jobs`` parallel tasks."""
    if not 1 <= jobs <= MAX_JOBS:
        raise ConfigError(f"--jobs must be between 1 and {MAX_JOBS}, got {jobs}")
    return EXECUTORS.get(name)(jobs)


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Workers started inside get one BLAS thread each (unless the caller chose): the pool is
    the parallelism, and extra BLAS threads in the planner's small solves only oversubscribe
    the cores. The calling process's environment is restored afterwards."""
    added = [n for n in BLAS_VARS if n not in os.environ]
    for name in added:
        os.environ[name] = "1"
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


class ProcessExecutor:
    """In-process (``jobs = 1``) or a spawned `ProcessPoolExecutor`."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def map_ordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        if self.jobs == 1 or len(items) <= 1:
            for item in items:
                yield fn(item)
            return
        ctx = multiprocessing.get_context("spawn")
        with (
            single_threaded_blas(),
            ProcessPoolExecutor(max_workers=min(self.jobs, len(items)), mp_context=ctx) as pool,
        ):
            futures: list[Future[R]] = [pool.submit(fn, item) for item in items]
            try:
                for fut in futures:
                    yield fut.result()
            finally:
                pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor:
    """Ray remote tasks, one CPU each: on a private local Ray of ``jobs`` CPUs, or on the
    cluster at ``RAY_ADDRESS`` (all its CPUs; ``jobs`` then only sizes the submission window).

    At most `WINDOW_PER_CPU` tasks per CPU are submitted ahead of the oldest unfinished one,
    so the driver holds a bounded number of task specs and results for any number of items,
    and every CPU still has its next task queued when it finishes one."""

    WINDOW_PER_CPU = 4

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        _import_ray()
        address = os.environ.get("RAY_ADDRESS", "").strip()
        self.address = address if address not in ("", "local") else None
        if self.address:
            check_ray_address(self.address)

    def map_ordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        ray = _import_ray()
        started = False
        if not ray.is_initialized():
            where = (
                f"the Ray cluster at RAY_ADDRESS={self.address}" if self.address else "a local Ray"
            )
            try:
                with single_threaded_blas():
                    ray.init(
                        # "local": never a cluster that some `ray start` left on this machine
                        address=self.address or "local",
                        num_cpus=None if self.address else self.jobs,
                        include_dashboard=False,
                        log_to_driver=False,
                        configure_logging=False,
                        runtime_env={"env_vars": {n: os.environ.get(n, "1") for n in BLAS_VARS}},
                    )
            except (ConnectionError, RuntimeError, ValueError, ray.exceptions.RpcError) as err:
                first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
                raise ConfigError(f"--executor ray: cannot start or join {where}: {first}") from err
            started = True
        try:
            cpus = int(ray.cluster_resources().get("CPU", 1))
            window = self.WINDOW_PER_CPU * max(self.jobs, cpus, 1)
            # SPREAD: each node gets its share even when the caller is slower than the
            # cluster (Ray's default packs the caller's own node while it is idle)
            task = ray.remote(num_cpus=1, scheduling_strategy="SPREAD")(fn)
            pending: deque[Any] = deque()
            queued = iter(items)
            try:
                for item in itertools.islice(queued, window):
                    pending.append(task.remote(item))
                while pending:
                    result = ray.get(pending.popleft())
                    for item in itertools.islice(queued, 1):
                        pending.append(task.remote(item))
                    yield result
            finally:
                for ref in pending:
                    ray.cancel(ref, force=True)
        finally:
            if started:
                ray.shutdown()


PROBE_TIMEOUT_S = 5.0
"""How long `check_ray_address` waits for a TCP connection to a cluster's head."""


def check_ray_address(address: str, timeout_s: float = PROBE_TIMEOUT_S) -> None:
    """A ``HOST:PORT`` (or ``ray://HOST:PORT``) Ray address must accept a TCP connection within
    `timeout_s` s; ``auto`` and ``local`` are left to Ray. Raises a one-line `ConfigError`
    naming the address: ``ray.init`` would otherwise retry an unreachable head for ~13 min
    (20 tries of 40 s, Ray 2.61)."""
    if address in ("auto", "local"):  # Ray's: any cluster on this machine, a new one
        return
    hostport = address.removeprefix("ray://")
    host, sep, port_text = hostport.rpartition(":")
    host = host.strip("[]")  # [IPv6]:port
    if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ConfigError(
            f"--executor ray: RAY_ADDRESS={address!r} is not HOST:PORT (e.g. 10.0.0.5:6379), "
            "auto or local"
        )
    try:
        with socket.create_connection((host, int(port_text)), timeout=timeout_s):
            pass
    except OSError as err:
        why = err.strerror or type(err).__name__
        raise ConfigError(
            f"--executor ray: cannot reach the Ray cluster at RAY_ADDRESS={address}: {why}"
        ) from None


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError('--executor ray needs Ray: pip install "phri-data[ray]"') from None
    return ray


EXECUTORS.register("process", ProcessExecutor)
EXECUTORS.register("ray", RayExecutor)
