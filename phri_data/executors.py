"""Executors: where the per-session tasks of `record`, `import` and `evaluate` run.

One Protocol (`Executor`), one registry (`EXECUTORS`, entry-point group
``phri_data.executors``), two implementations:

* ``process`` (the default): in-process for ``jobs = 1``, else a spawned local process pool of
  ``jobs`` workers, each with one BLAS thread.
* ``ray``: the same tasks as Ray remote functions (``pip install "phri-data[ray]"``). It joins
  the cluster at ``RAY_ADDRESS`` when that is set, and otherwise starts a local Ray with
  ``jobs`` CPUs (dashboard off; Ray itself listens on the node's address, never loopback,
  behind its token authentication), which it shuts down when done. Workers must see the same
  filesystem as the caller (the output folder): a cluster needs shared storage.

Both yield results in submission order, whatever order the tasks finish in, so every output
built from them is byte-identical across executors and ``jobs``. A task function must be a
module-level function and its argument and result picklable (the transport, never data files).
"""

from __future__ import annotations

import multiprocessing
import os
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
    """Ray remote tasks, one CPU each, at most ``jobs`` in flight on a local Ray."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        _import_ray()

    def map_ordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        ray = _import_ray()
        started = False
        if not ray.is_initialized():
            address = os.environ.get("RAY_ADDRESS") or None
            where = f"the Ray cluster at RAY_ADDRESS={address}" if address else "a local Ray"
            try:
                with single_threaded_blas():
                    ray.init(
                        address=address,
                        num_cpus=None if address else self.jobs,
                        include_dashboard=False,
                        log_to_driver=False,
                        configure_logging=False,
                        runtime_env={"env_vars": {n: os.environ.get(n, "1") for n in BLAS_VARS}},
                    )
            except (ConnectionError, RuntimeError, ValueError) as err:
                first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
                raise ConfigError(f"--executor ray: cannot start or join {where}: {first}") from err
            started = True
        try:
            task = ray.remote(num_cpus=1)(fn)
            refs: list[Any] = [task.remote(item) for item in items]
            done = 0
            try:
                for ref in refs:
                    yield ray.get(ref)
                    done += 1
            finally:
                for ref in refs[done:]:
                    ray.cancel(ref, force=True)
        finally:
            if started:
                ray.shutdown()


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError('--executor ray needs Ray: pip install "phri-data[ray]"') from None
    return ray


EXECUTORS.register("process", ProcessExecutor)
EXECUTORS.register("ray", RayExecutor)
