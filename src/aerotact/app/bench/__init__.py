"""Benchmark harness: every stage's speed and the closed loop's real-time factor.

In:  which groups to run (``GROUPS``: allocation, controller, physics, kf, render, tracking,
     calibration, force, texture, train, hover, push, push_lab, push_texture, push_texture_int8,
     push_texture_2c, jit), the samples per stage, the CPU for the single-core parts,
     optional trained models.
Out: one JSON-able dict (:func:`run_bench`)::

    {"machine": {...},
     "stages": {NAME: {"median_ms", "p90_ms", "n"}},          per call, after warm-up
     "flights": {NAME: {"real_time_factor", "sim_s", "wall_s", ...}},
     "throughput": {NAME: {"value", ...}},
     "comparisons": {NAME: {"numerator", "denominator", "ratio"}},   timed side by side
     "budgets": {NAME: {"limit", "value", "unit", "met"}},
     "notes": {...}}

Single-core parts (every stage at one thread, the flights) run with the main thread pinned
to ``cpu`` and BLAS/OpenMP/torch/onnxruntime at one thread; the multi-thread texture
variants (suffix ``_Nt``) use every CPU this process may use. ``aerotact bench`` is the
command line; ``benchmarks/`` holds thin scripts over the same functions.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from aerotact.app.bench.fixtures import TEXTURE_SIZES, Fixtures
from aerotact.app.bench.stages import GROUPS, BenchContext
from aerotact.app.bench.timing import Timing, pinned, summarize, time_call, time_side_by_side
from aerotact.metadata import has_vnni, run_metadata

__all__ = [
    "GROUPS",
    "BUDGETS",
    "TEXTURE_SIZES",
    "Fixtures",
    "Timing",
    "run_bench",
    "machine_info",
    "int8_cpu_note",
    "default_cpu",
    "pinned",
    "summarize",
    "time_call",
    "time_side_by_side",
]

# The speed budgets: (section, entry, field, limit, unit, "max" or "min"). The first issue's
# (render, tracking + force per estimator, texture at 240 x 320, push RTF 5, hover RTF 20) and
# the speed issue's (18): a whole tactile frame in contact <= 2 ms, tracking + kNN <= 0.6 ms,
# the push flight RTF >= 10 and with the texture CNN on every frame RTF >= 5, one core.
BUDGETS = {
    "render_fast": ("stages", "render_fast", "median_ms", 3.0, "ms", "max"),
    "frame_fast_in_contact": ("stages", "frame_fast", "median_ms", 2.0, "ms", "max"),
    "tracking_force_knn": ("stages", "tracking_force_knn", "median_ms", 0.6, "ms", "max"),
    **{f"tracking_force_{e}": ("stages", f"tracking_force_{e}", "median_ms", 1.5, "ms", "max")
       for e in ("knn_weighted", "ridge", "mlp")},
    **{f"texture_240x320_{b}": ("stages", f"texture_{b}_240x320", "median_ms", 15.0, "ms", "max")
       for b in ("eager", "onnx", "onnx_int8")},
    "push_rtf_one_core": ("flights", "push", "real_time_factor", 10.0, "x real time", "min"),
    "push_texture_rtf_one_core": ("flights", "push_texture", "real_time_factor", 5.0, "x real time", "min"),
    "push_texture_int8_rtf_one_core": ("flights", "push_texture_int8", "real_time_factor", 5.0, "x real time",
                                       "min"),
    # the same, the network on four frames a call (onboard.texture.batch): every frame classified
    "push_texture_int8_batch4_rtf_one_core": ("flights", "push_texture_int8_batch4", "real_time_factor", 5.0,
                                              "x real time", "min"),
    "hover_rtf_one_core": ("flights", "hover", "real_time_factor", 20.0, "x real time", "min"),
    # the texture network on its own thread (onboard.texture.threaded) beside the loop: two cores
    "push_texture_rtf_two_cores": ("flights", "push_texture_2c", "real_time_factor", 5.0, "x real time", "min"),
    "push_texture_int8_rtf_two_cores": ("flights", "push_texture_int8_2c", "real_time_factor", 5.0, "x real time",
                                        "min"),
    # the same on the flights' CPU time (sim s / CPU s): what a shared, loaded machine can measure
    "push_rtf_cpu_one_core": ("flights", "push", "real_time_factor_cpu", 10.0, "x real time (CPU)", "min"),
    "push_texture_rtf_cpu_one_core": ("flights", "push_texture", "real_time_factor_cpu", 5.0,
                                      "x real time (CPU)", "min"),
}


def default_cpu() -> int | None:
    """CPU for the single-core parts: 1 when this process may use it (the project machines'
    convention, ``taskset -c 1``), else the highest one allowed; None where affinity is not
    supported."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    cpus = sorted(os.sched_getaffinity(0))
    return 1 if 1 in cpus else cpus[-1]


def shared_libpython() -> bool | None:
    """Whether this interpreter runs through a shared ``libpython`` library (read from
    ``/proc/self/maps``; None where that cannot be read)."""
    try:
        with open("/proc/self/maps") as f:
            return any("libpython" in line for line in f)
    except OSError:
        return None


def machine_info(cpu: int | None) -> dict:
    """What ran the benchmark: :func:`aerotact.metadata.run_metadata` (versions, commit, the CPU
    model and its vector features) and the processor, CPU count, the single-core CPU, affinity
    and load."""
    info: dict = {
        **run_metadata(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "single_core_cpu": cpu,
        "python_executable": sys.executable,
        # a statically linked CPython (distributions') runs the flight loop faster than one
        # through libpython.so (a plain source build): timings compare on the same kind
        "python_shared_libpython": shared_libpython(),
    }
    if hasattr(os, "sched_getaffinity"):
        info["affinity"] = sorted(os.sched_getaffinity(0))
    if hasattr(os, "getloadavg"):
        info["loadavg_start"] = [round(v, 2) for v in os.getloadavg()]
    return info


# The bench groups that run the int8 texture network.
_INT8_GROUPS = ("texture", "push_texture_int8", "push_texture_2c")


def int8_cpu_note(machine: dict, groups) -> str | None:
    """A note for the bench's result where int8 networks were timed on an x86 CPU without VNNI
    (``machine["cpu_simd"]``, :func:`aerotact.metadata.cpu_info`): onnxruntime's int8
    convolutions then run AVX2's u8s8 kernels, about 4x slower than a VNNI core's, and the
    stem's space-to-depth form is not used (docs/performance.md, the nineteenth step). None
    otherwise (VNNI, ARM, or nothing known)."""
    simd = (machine.get("cpu_simd") or "").split()
    if not any(g in _INT8_GROUPS for g in groups) or "avx2" not in simd or has_vnni(machine.get("cpu_simd")):
        return None
    return (f"this CPU has no VNNI (cpu_simd: {' '.join(simd)}): the int8 texture network runs on AVX2's u8s8 "
            "kernels, about 4x slower than on a VNNI core (docs/performance.md, nineteenth step)")


def _budgets(result: dict) -> dict:
    out = {}
    for name, (section, entry, fld, limit, unit, kind) in BUDGETS.items():
        row = result.get(section, {}).get(entry)
        if row is None:
            continue
        v = row.get(fld)
        if v is None:
            continue
        out[name] = {"entry": f"{section}.{entry}.{fld}", "limit": limit, "value": v, "unit": unit,
                     "met": bool(v <= limit if kind == "max" else v >= limit)}
    return out


def run_bench(
    only: Sequence[str] | None = None,
    repeat: int = 20,
    cpu: int | None | str = "auto",
    force_model: str | Path | None = None,
    texture_model: str | Path | None = None,
    n_presses: int = 300,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run the benchmark groups and return the result dict (see the module docstring).

    Parameters
    ----------
    only : sequence of str, optional
        Group names (``GROUPS``); default: all, in the order of ``GROUPS``.
    repeat : int
        Timed samples per stage (>= 1); flights are flown ``min(repeat, 3)`` times.
    cpu : int, None or "auto"
        CPU for the single-core parts; "auto": :func:`default_cpu`; None: not pinned.
    force_model, texture_model : path, optional
        Trained models to time instead of the ones built on the fly.
    n_presses : int
        Simulated calibration presses for the on-the-fly force models (and the throughput).
    progress : callable(str), optional
        Told what runs next (the CLI prints it on stderr).

    Raises
    ------
    ValueError
        Unknown group name, ``repeat`` < 1, a CPU this process may not use, a missing model.
    """
    names = list(GROUPS) if not only else list(dict.fromkeys(only))
    bad = [n for n in names if n not in GROUPS]
    if bad:
        raise ValueError(f"unknown bench stage(s) {', '.join(map(repr, bad))}; allowed: {', '.join(GROUPS)}")
    if not isinstance(repeat, int) or repeat < 1:
        raise ValueError(f"repeat={repeat!r}; allowed: an integer >= 1")
    if cpu == "auto":
        cpu = default_cpu()
    if cpu is not None and hasattr(os, "sched_getaffinity") and cpu not in os.sched_getaffinity(0):
        raise ValueError(f"cpu={cpu} is not one this process may use; allowed: {sorted(os.sched_getaffinity(0))}")
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter()
    machine = machine_info(cpu)
    fx = Fixtures(n_presses=n_presses, force_model=force_model, texture_model=texture_model, progress=say)
    ctx = BenchContext(repeat=repeat, cpu=cpu, progress=say)
    try:
        for name in names:
            say(f"bench {name}")
            GROUPS[name](fx, ctx)
    finally:
        fx.close()
    res = ctx.result
    notes = res.pop("notes")
    notes.update({k: v for k, v in fx.notes.items() if not k.startswith("texture_")})
    cpu_note = int8_cpu_note(machine, names)
    if cpu_note:
        notes["cpu"] = cpu_note
    machine["bench_wall_s"] = time.perf_counter() - t0
    if hasattr(os, "getloadavg"):
        machine["loadavg_end"] = [round(v, 2) for v in os.getloadavg()]
    out = {"machine": machine, **res, "budgets": _budgets(res), "groups": names, "repeat": repeat,
           "notes": notes}
    return out
