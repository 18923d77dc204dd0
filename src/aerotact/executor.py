"""One executor for every batch of independent work: the flights of a sweep, of the experiments
and of the demo, and the chunks of the calibration and texture dataset builders.

``executor.map(fn, tasks, shared=...)`` calls ``fn(task)`` (or ``fn(task, shared)`` when
``shared`` is given) once per task and yields an :class:`Outcome` per task as it finishes
(``ordered=True``: in the tasks' order). ``shared`` is what every task reads and none changes
(a force model, a texture model's bytes): it is sent to each worker once, not once per task.

Backends (:func:`make_executor`):

- ``serial``: in this process, one task after another (``workers=1``; also what a closure
  ``fn`` needs: nothing is pickled);
- ``local``: a pool of ``workers`` processes on this machine (spawned, not forked: the parent's
  torch and onnxruntime thread pools would be copied in a broken state), ``shared`` handed to
  each worker once by the pool's initializer;
- ``ray``: Ray tasks, one per task, on a local runtime that starts by itself
  (``address=None``: ``workers`` CPUs, no dashboard, quiet logs) or on a cluster
  (``address="auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"``); ``shared`` is put into the
  object store once and passed by reference; at most ``workers`` tasks run at a time.

Every task runs single-threaded (BLAS and torch threads = 1): the flights' small per-tick
linear algebra is slower, not faster, with threads on a loaded machine, and the workers are
the parallelism. A task that raises a transient error (``TRANSIENT``: an ``OSError``, a
``MemoryError``, a worker that died) is retried up to ``retries`` times; any other error is
deterministic (the same config fails the same way) and is not. With ``errors="raise"`` the
first failure stops the batch and is raised; with ``errors="record"`` it becomes an
``Outcome`` with ``error`` set, and the batch goes on: nothing is dropped. Ctrl-C (or any
exception in the caller's loop) cancels what has not finished and stops the workers; the
outcomes already yielded stay the caller's.
"""

from __future__ import annotations

import math
import os
import sys
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Outcome", "Executor", "SerialExecutor", "PoolExecutor", "RayExecutor", "make_executor", "BACKENDS",
           "TRANSIENT", "ExecutorError", "check_address"]

BACKENDS = ("serial", "local", "ray")
# errors worth a second try: the machine, not the task (a full disk, a lost worker, memory)
TRANSIENT: tuple[type[BaseException], ...] = (OSError, MemoryError, TimeoutError)


class ExecutorError(ValueError):
    """The executor cannot run (a cluster that cannot be reached, a backend that is not installed)."""


@dataclass
class Outcome:
    """What one task gave.

    Attributes
    ----------
    index : int
        The task's position in ``tasks``.
    value : Any
        ``fn``'s return value (None when it failed).
    error : str
        ``""`` when it succeeded, else ``"ExcType: message"`` of the last attempt.
    wall_s : float
        Wall time of the task in its worker [s] (NaN when the worker died).
    cpu_s : float
        CPU time of the task in its worker [s].
    maxrss_mb : float
        The worker process's peak resident memory after the task [MiB].
    """

    index: int
    value: Any = None
    error: str = ""
    wall_s: float = math.nan
    cpu_s: float = math.nan
    maxrss_mb: float = math.nan
    exc: BaseException | None = field(default=None, repr=False, compare=False)  # the failure, where at hand

    @property
    def ok(self) -> bool:
        return not self.error


def _single_thread() -> None:
    """BLAS, OpenCV and torch threads = 1 in this worker process (the workers are the
    parallelism)."""
    import cv2
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    cv2.setNumThreads(1)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def _maxrss_mb() -> float:
    try:
        import resource

        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return kb / 1024.0 if sys.platform != "darwin" else kb / 2**20
    except (ImportError, OSError):  # pragma: no cover - not on Windows
        return math.nan


def _timed(fn: Callable, task: Any, shared: Any, has_shared: bool) -> tuple[Any, float, float, float]:
    """``fn(task[, shared])`` with its wall time, CPU time and the process's peak memory."""
    w0, c0 = time.perf_counter(), time.process_time()
    value = fn(task, shared) if has_shared else fn(task)
    return value, time.perf_counter() - w0, time.process_time() - c0, _maxrss_mb()


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:2000]


class Executor(ABC):
    """The interface (module docstring). Use as a context manager, or call :meth:`close`."""

    name: str = ""

    def __init__(self, workers: int = 1, retries: int = 2):
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        if not isinstance(retries, int) or isinstance(retries, bool) or retries < 0:
            raise ValueError(f"retries must be a non-negative integer, got {retries!r}")
        self.workers = workers
        self.retries = retries

    def map(self, fn: Callable, tasks: Iterable[Any], shared: Any = None, *, ordered: bool = False,
            errors: str = "raise") -> Iterator[Outcome]:
        """Run ``fn`` over ``tasks`` (module docstring); yields one :class:`Outcome` per task."""
        if errors not in ("raise", "record"):
            raise ValueError(f"errors={errors!r}; allowed: raise, record")
        tasks = list(tasks)
        outs = self._run(fn, tasks, shared, shared is not None)
        if ordered:
            outs = _in_order(outs)
        for o in outs:
            if errors == "raise" and not o.ok:
                if o.exc is not None:
                    raise o.exc
                raise RuntimeError(f"task {o.index} failed: {o.error}")
            yield o

    def values(self, fn: Callable, tasks: Iterable[Any], shared: Any = None) -> list:
        """``fn``'s values in the tasks' order; the first failure is raised as it was."""
        return [o.value for o in self.map(fn, tasks, shared, ordered=True)]

    @abstractmethod
    def _run(self, fn: Callable, tasks: list, shared: Any, has_shared: bool) -> Iterator[Outcome]: ...

    def close(self) -> None:
        """Stop the workers (a local Ray runtime is shut down; a cluster is left running)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _in_order(outs: Iterator[Outcome]) -> Iterator[Outcome]:
    held: dict[int, Outcome] = {}
    nxt = 0
    for o in outs:
        held[o.index] = o
        while nxt in held:
            yield held.pop(nxt)
            nxt += 1
    yield from (held[k] for k in sorted(held))


class SerialExecutor(Executor):
    """In this process, in order; an exception that is not a task's own (Ctrl-C) propagates.
    With ``errors="raise"`` a task's exception propagates unchanged (as a plain loop would)."""

    name = "serial"

    def map(self, fn, tasks, shared=None, *, ordered=False, errors="raise"):
        if errors == "raise":  # the task's own exception, with its traceback, as a plain loop gives
            for i, t in enumerate(tasks):
                value, wall, cpu, rss = _timed(fn, t, shared, shared is not None)
                yield Outcome(i, value, "", wall, cpu, rss)
            return
        yield from super().map(fn, tasks, shared, ordered=ordered, errors=errors)

    def _run(self, fn, tasks, shared, has_shared):
        for i, t in enumerate(tasks):
            for attempt in range(self.retries + 1):
                try:
                    value, wall, cpu, rss = _timed(fn, t, shared, has_shared)
                    yield Outcome(i, value, "", wall, cpu, rss)
                    break
                except TRANSIENT as exc:
                    if attempt == self.retries:
                        yield Outcome(i, error=_describe(exc), exc=exc)
                except Exception as exc:
                    yield Outcome(i, error=_describe(exc), exc=exc)
                    break


# ----------------------------------------------------------------------------- process pool

_POOL_SHARED: dict = {}


def _pool_init(shared: Any) -> None:
    _single_thread()
    _POOL_SHARED["shared"] = shared


def _pool_call(fn: Callable, task: Any, has_shared: bool):
    return _timed(fn, task, _POOL_SHARED.get("shared"), has_shared)


class PoolExecutor(Executor):
    """A pool of spawned processes on this machine (module docstring)."""

    name = "local"

    def _run(self, fn, tasks, shared, has_shared):
        import multiprocessing as mp
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
        from concurrent.futures.process import BrokenProcessPool

        pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"), initializer=_pool_init,
                                   initargs=(shared,))
        tries = dict.fromkeys(range(len(tasks)), 0)
        running = {pool.submit(_pool_call, fn, t, has_shared): i for i, t in enumerate(tasks)}
        try:
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for f in done:
                    i = running.pop(f)
                    try:
                        value, wall, cpu, rss = f.result()
                    except BrokenProcessPool as exc:  # a worker died: the pool cannot go on
                        yield Outcome(i, error=f"WorkerDied: {exc}")
                        for g, j in list(running.items()):
                            yield Outcome(j, error=f"WorkerDied: {exc}")
                        running.clear()
                        break
                    except TRANSIENT as exc:
                        tries[i] += 1
                        if tries[i] <= self.retries:
                            running[pool.submit(_pool_call, fn, tasks[i], has_shared)] = i
                        else:
                            yield Outcome(i, error=_describe(exc), exc=exc)
                    except Exception as exc:
                        yield Outcome(i, error=_describe(exc), exc=exc)
                    else:
                        yield Outcome(i, value, "", wall, cpu, rss)
        except BaseException:
            _stop_pool(pool)
            raise
        pool.shutdown(wait=True)


def _stop_pool(pool) -> None:
    """Ctrl-C, a failure the caller raises, or a caller that stopped reading: do not wait for
    the tasks still running (a tour takes minutes). Workers that got the SIGINT themselves have
    closed their flight logs already; the others are stopped here, a log they were writing
    readable up to its last flush (closing a log writes its index: a worker gets 15 s)."""
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.join(15.0)
        if proc.is_alive():
            proc.terminate()


# ----------------------------------------------------------------------------- Ray


def check_address(address: str | None) -> None:
    """``ExecutorError`` naming ``address`` when no Ray cluster answers there (checked before
    any work: a TCP connection to ``HOST:PORT``; ``auto``: a cluster started on this machine
    with ``ray start --head``)."""
    if address is None:
        return
    import socket

    if address == "auto":
        if os.environ.get("RAY_ADDRESS"):
            return check_address(os.environ["RAY_ADDRESS"])
        from pathlib import Path

        if not Path("/tmp/ray/ray_current_cluster").is_file():
            raise ExecutorError("--address auto: no Ray cluster runs on this machine (start one with `ray start "
                                "--head`, or leave --address out for a local runtime of --workers CPUs)")
        return
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ExecutorError(f"--address {address!r} is not auto, HOST:PORT or ray://HOST:PORT")
    try:
        with socket.create_connection((host, int(port)), timeout=3.0):
            pass
    except OSError as exc:
        raise ExecutorError(f"--address {address!r}: no Ray cluster answers at {host}:{port} "
                            f"({exc.strerror or exc}); start one there with `ray start --head --port {port}` "
                            "(ray://: with the Ray client server, port 10001)") from None


def _ray_call(fn: Callable, task: Any, shared: Any, has_shared: bool):
    _single_thread()
    return _timed(fn, task, shared, has_shared)


class RayExecutor(Executor):
    """Ray tasks (module docstring). ``address=None`` starts a local runtime of ``workers`` CPUs
    (and shuts it down on :meth:`close`); else joins that cluster, running at most ``workers``
    tasks at a time."""

    name = "ray"

    def __init__(self, workers: int | None = 1, retries: int = 2, address: str | None = None):
        super().__init__(workers or max(1, os.cpu_count() or 1), retries)
        try:
            import ray
        except ImportError:
            raise ExecutorError("the ray backend needs Ray: pip install 'ray>=2.50,<3'") from None
        check_address(address)
        self.address = address
        self._own = False
        if not ray.is_initialized():
            kw: dict = dict(include_dashboard=False, log_to_driver=False, logging_level="ERROR",
                            configure_logging=True)
            # each task's workers run single-threaded from their start (before numpy loads BLAS)
            env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
            # Ray starts its workers at niceness 15 by default: on a machine shared with other
            # work they then get almost no CPU (two such workers flew no faster than one here).
            # The local runtime's workers run at the user's own niceness instead.
            nice = os.environ.get("RAY_worker_niceness")
            if address is None and nice is None:
                os.environ["RAY_worker_niceness"] = "0"
            try:
                if address is None:
                    ray.init(num_cpus=self.workers, runtime_env={"env_vars": env}, **kw)
                    self._own = True
                else:
                    ray.init(address=address, runtime_env={"env_vars": env}, **kw)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise ExecutorError(f"Ray could not start{'' if address is None else f' at {address!r}'}: "
                                    f"{_describe(exc)}") from None
            finally:
                if nice is None:
                    os.environ.pop("RAY_worker_niceness", None)
        self._ray = ray
        if workers is None and address is not None:  # as many at a time as the cluster has CPUs
            self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._remote = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=list(TRANSIENT))(_ray_call)

    def _run(self, fn, tasks, shared, has_shared):
        ray = self._ray
        ref = ray.put(shared) if has_shared else None  # once, into the object store
        fn_ref = ray.put(fn)
        pending: dict = {}
        nxt = 0
        try:
            while nxt < len(tasks) or pending:
                while nxt < len(tasks) and len(pending) < self.workers:
                    pending[self._remote.remote(fn_ref, tasks[nxt], ref, has_shared)] = nxt
                    nxt += 1
                ready, _ = ray.wait(list(pending), num_returns=1)
                for r in ready:
                    i = pending.pop(r)
                    try:
                        value, wall, cpu, rss = ray.get(r)
                    except ray.exceptions.RayTaskError as exc:
                        cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                        yield Outcome(i, error=_describe(cause), exc=cause)
                    except ray.exceptions.RayError as exc:  # the worker died, the node was lost
                        yield Outcome(i, error=f"{type(exc).__name__}: {' '.join(str(exc).split())[:500]}")
                    else:
                        yield Outcome(i, value, "", wall, cpu, rss)
        except BaseException:
            for r in pending:
                ray.cancel(r, force=True)
            raise

    def close(self) -> None:
        if self._own and self._ray.is_initialized():
            self._ray.shutdown()
        self._own = False


def make_executor(backend: str = "local", workers: int | None = None, address: str | None = None,
                  retries: int = 2) -> Executor:
    """An executor by name (``BACKENDS``); ``workers`` default: the machine's CPUs (joining a
    Ray cluster: the cluster's). ``local`` with one worker is ``serial`` (no process to spawn)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown executor backend {backend!r}; allowed: {', '.join(BACKENDS)}")
    if backend == "ray":
        return RayExecutor(workers, retries, address)
    w = workers if workers is not None else max(1, os.cpu_count() or 1)
    if address is not None:
        raise ValueError(f"address={address!r} is for the ray backend; the {backend} backend runs on this machine")
    if backend == "serial" or w == 1:
        return SerialExecutor(1, retries)
    return PoolExecutor(w, retries)
