"""The harness's timing helpers: statistics, call counts, side-by-side runs, pinning."""

import os
import time

import numpy as np
import pytest

from aerotact.app.bench import Timing, int8_cpu_note, pinned, summarize, time_call, time_side_by_side


def test_summarize_median_p90_in_ms():
    t = summarize([0.001, 0.002, 0.003, 0.004, 0.010], calls_per_sample=4)
    assert isinstance(t, Timing)
    assert t.median_ms == pytest.approx(3.0)
    assert t.p90_ms == pytest.approx(np.percentile([1, 2, 3, 4, 10], 90))
    assert t.n == 20
    assert t.as_dict() == {"median_ms": t.median_ms, "p90_ms": t.p90_ms, "n": 20}


def test_summarize_rejects_empty_and_bad_counts():
    with pytest.raises(ValueError, match="repeat must be >= 1"):
        summarize([])
    with pytest.raises(ValueError, match="calls_per_sample=0"):
        summarize([0.1], 0)


def test_time_call_counts_calls_and_excludes_warmup():
    seen = []
    t = time_call(seen.append, repeat=4, inner=3, warmup=2)
    assert t.n == 12
    assert seen == list(range(14))  # running index: warm-up 0, 1, then the timed calls
    with pytest.raises(ValueError, match="repeat=0"):
        time_call(seen.append, repeat=0)


def test_time_call_measures_a_known_sleep():
    t = time_call(lambda i: time.sleep(0.002), repeat=5, inner=1, warmup=1)
    assert 1.9 <= t.median_ms < 20.0 and t.p90_ms >= t.median_ms
    assert t.cpu_median_ms < 0.5  # asleep: wall time passes, the thread's CPU time hardly


def test_time_call_cpu_time_of_a_busy_loop_is_its_cost():
    def spin(i, n=200_000):
        s = 0
        for k in range(n):
            s += k
        return s

    ref = []
    for _ in range(5):  # the loop's CPU time measured directly
        c0 = time.thread_time()
        spin(0)
        ref.append((time.thread_time() - c0) * 1e3)
    t = time_call(spin, repeat=5, inner=1, warmup=1)
    ref_ms = sorted(ref)[2]
    # (the wall time may be many times more on a loaded machine: not compared)
    assert 0.0 < t.cpu_median_ms <= t.p90_ms * 1.05 and 0.5 * ref_ms <= t.cpu_median_ms <= 2.0 * ref_ms


def test_side_by_side_times_each_contender_with_its_own_inner():
    calls = {"a": 0, "b": 0}

    def a(i):
        calls["a"] += 1

    def b(i):
        calls["b"] += 1
        time.sleep(0.001)

    res = time_side_by_side({"a": a, "b": b}, repeat=3, warmup=1)
    assert set(res) == {"a", "b"}
    assert res["a"].n >= res["b"].n >= 3
    assert res["b"].median_ms > res["a"].median_ms


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs Linux affinity")
def test_pinned_restores_affinity_and_rejects_foreign_cpus():
    before = os.sched_getaffinity(0)
    cpu = max(before)
    with pinned(cpu):
        assert os.sched_getaffinity(0) == {cpu}
    assert os.sched_getaffinity(0) == before
    with pytest.raises(ValueError, match="allowed"):
        with pinned(10_000):
            pass
    assert os.sched_getaffinity(0) == before


def test_a_flight_that_loads_kernels_is_flown_again_not_counted():
    """The first flight of a kind in a process pays numba's cache load (or a compile): a flight
    during which kernels were added is flown again with the same seed, once, and noted."""
    numba = pytest.importorskip("numba")
    from aerotact import jit
    from aerotact.app.bench.stages import BenchContext, timed_flights

    def _twice(x):
        return 2.0 * x

    kernel = jit.register(numba.njit(_twice))  # (no cache: its first call compiles)
    calls = []

    def one(r):
        calls.append(r)
        kernel(float(r))
        return r, 1.0, 1.0

    ctx = BenchContext(repeat=2)
    runs = timed_flights(ctx, "demo", "demo", one)
    assert [r for r, _, _ in runs] == [0, 1] and calls == [0, 0, 1]
    assert "flown again" in ctx.result["notes"]["demo_kernels"]
    calls.clear()
    ctx = BenchContext(repeat=3)
    assert len(timed_flights(ctx, "demo", "demo", one)) == 3 and calls == [0, 1, 2]  # compiled already
    assert "demo_kernels" not in ctx.result["notes"]


def test_the_int8_note_names_an_x86_cpu_without_vnni_where_int8_networks_ran():
    avx2 = {"cpu_simd": "avx2 fma"}
    note = int8_cpu_note(avx2, ["render", "push_texture_int8"])
    assert note and "no VNNI" in note and "avx2 fma" in note
    assert int8_cpu_note(avx2, ["render", "push", "hover"]) is None  # no int8 network timed
    assert int8_cpu_note({"cpu_simd": "avx2 fma avx512f avx512_vnni"}, ["texture"]) is None
    assert int8_cpu_note({"cpu_simd": "avx2 fma avx_vnni"}, ["texture"]) is None
    assert int8_cpu_note({"cpu_simd": "asimd asimddp"}, ["texture"]) is None  # ARM
    assert int8_cpu_note({"cpu_simd": None}, ["texture"]) is None  # nothing known
