"""Timing primitives of the benchmark harness: repeated samples, medians, side-by-side runs.

A *sample* is the mean wall time of ``inner`` consecutive calls (and, beside it, the calling
thread's CPU time over them: ``cpu_median_ms``, what a loaded machine disturbs least) (``inner`` > 1 for stages of a
few microseconds, where one ``perf_counter`` pair would be a large part of the reading); a
stage reports the median and 90th percentile of its samples per call, in ms, and ``n``, the
number of calls timed. Warm-up calls run first and are not counted (first calls fill caches,
JIT-compile JAX, allocate torch/onnxruntime buffers).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

__all__ = ["Timing", "summarize", "time_call", "time_side_by_side", "calibrate_inner", "pinned"]


@dataclass(frozen=True)
class Timing:
    """Per-call wall time of one stage.

    Attributes
    ----------
    median_ms, p90_ms : float
        Median and 90th percentile over the samples, ms per call.
    n : int
        Calls timed (samples x inner), warm-up excluded.
    """

    median_ms: float
    p90_ms: float
    n: int
    cpu_median_ms: float | None = None

    def as_dict(self) -> dict:
        d = {"median_ms": self.median_ms, "p90_ms": self.p90_ms, "n": self.n}
        if self.cpu_median_ms is not None:
            d["cpu_median_ms"] = self.cpu_median_ms
        return d


def summarize(samples_s: list[float] | np.ndarray, calls_per_sample: int = 1) -> Timing:
    """Stats of samples (seconds per call each) -> :class:`Timing` in ms.

    Raises
    ------
    ValueError
        No samples, or a non-positive ``calls_per_sample``.
    """
    a = np.asarray(samples_s, dtype=float) * 1e3
    if a.size == 0:
        raise ValueError("no timing samples; repeat must be >= 1")
    if calls_per_sample < 1:
        raise ValueError(f"calls_per_sample={calls_per_sample}; allowed: >= 1")
    return Timing(float(np.median(a)), float(np.percentile(a, 90)), int(a.size * calls_per_sample))


def calibrate_inner(fn: Callable[[int], object], target_s: float = 2e-3, max_inner: int = 2000) -> int:
    """Calls per sample so that one sample lasts about ``target_s`` (at least 1)."""
    t0 = time.perf_counter()
    fn(0)
    one = time.perf_counter() - t0
    if one <= 0:
        return max_inner
    return int(min(max_inner, max(1, round(target_s / one))))


def time_call(
    fn: Callable[[int], object],
    repeat: int = 20,
    inner: int | None = None,
    warmup: int = 3,
) -> Timing:
    """Time ``fn(i)`` (``i`` a running call index, e.g. to cycle through inputs).

    Parameters
    ----------
    fn : callable(int)
    repeat : int
        Samples (>= 1).
    inner : int, optional
        Calls per sample; default: enough for ~2 ms per sample.
    warmup : int
        Untimed calls first.
    """
    if repeat < 1:
        raise ValueError(f"repeat={repeat}; allowed: >= 1")
    k = 0
    for _ in range(max(0, warmup)):
        fn(k)
        k += 1
    if inner is None:
        inner = calibrate_inner(fn)
    samples, cpu = [], []
    for _ in range(repeat):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        for _ in range(inner):
            fn(k)
            k += 1
        samples.append((time.perf_counter() - t0) / inner)
        cpu.append((time.thread_time() - c0) / inner)
    return _with_cpu(summarize(samples, inner), cpu)


def _with_cpu(t: Timing, cpu_s: list[float]) -> Timing:
    """``t`` with the median CPU time of the calling thread per call (ms): on a shared machine
    the wall time counts the waits for the CPU too, the thread's CPU time far less."""
    return Timing(t.median_ms, t.p90_ms, t.n, float(np.median(cpu_s)) * 1e3)


def time_side_by_side(
    fns: dict[str, Callable[[int], object]],
    repeat: int = 20,
    inner: int | None = None,
    warmup: int = 3,
) -> dict[str, Timing]:
    """Time several implementations of the same stage, interleaved sample by sample.

    Interleaving makes a comparison fair on a noisy machine: a burst of load from another
    process hits every contender, not only the one that happened to run then.
    """
    if repeat < 1:
        raise ValueError(f"repeat={repeat}; allowed: >= 1")
    inners = {}
    for name, fn in fns.items():
        for k in range(max(0, warmup)):
            fn(k)
        inners[name] = inner if inner is not None else calibrate_inner(fn)
    samples: dict[str, list[float]] = {name: [] for name in fns}
    cpu: dict[str, list[float]] = {name: [] for name in fns}
    k = warmup
    for _ in range(repeat):
        for name, fn in fns.items():
            m = inners[name]
            c0 = time.thread_time()
            t0 = time.perf_counter()
            for j in range(m):
                fn(k + j)
            samples[name].append((time.perf_counter() - t0) / m)
            cpu[name].append((time.thread_time() - c0) / m)
        k += max(inners.values())
    return {name: _with_cpu(summarize(samples[name], inners[name]), cpu[name]) for name in fns}


@contextmanager
def pinned(cpu: int | Collection[int] | None, threads: int = 1) -> Iterator[None]:
    """Run the block on one CPU (or a set of CPUs) with ``threads`` BLAS/OpenMP/torch/OpenCV
    threads.

    ``cpu`` pins the calling thread, and the threads it starts (Linux ``sched_setaffinity``; the
    loops under test are single-threaded Python and the thread pools are limited to
    ``threads``: a pool started before, as OpenCV's, is not pinned, so its count must be held
    too); None leaves the affinity as it is. Restores the affinity and the thread counts on
    exit.
    """
    from threadpoolctl import threadpool_limits

    from aerotact.threads import opencv_threads

    old_aff = None
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        old_aff = os.sched_getaffinity(0)
        want = {cpu} if isinstance(cpu, int) else set(cpu)
        if not want <= old_aff:
            raise ValueError(f"cpu={cpu} is not one this process may use; allowed: {sorted(old_aff)}")
        os.sched_setaffinity(0, want)
    torch = sys.modules.get("torch")
    old_torch = torch.get_num_threads() if torch is not None else None
    try:
        if torch is not None:
            torch.set_num_threads(threads)
        with threadpool_limits(threads), opencv_threads(threads):
            yield
    finally:
        if torch is not None and old_torch is not None:
            torch.set_num_threads(old_torch)
        if old_aff is not None:
            os.sched_setaffinity(0, old_aff)
