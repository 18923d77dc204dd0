"""A compiled path against its reference inside one push flight, call by call.

Whole flights on a shared host differ by a third from one to the next, so a change of a few
per cent drowns even in paired flights (``ab_paired.py``). Many of the flight's compiled
passes keep their reference path behind a switch, though. This flies the bench's push (after
a warm-up flight) with the chosen calls wrapped. Each wrapped call alternates between its
compiled path (even calls) and its reference (odd calls), and is clocked. So both paths see
the same flight, the same caches and the same load.

Prints one JSON object. Per call it gives the count, the median and the sum on each side
[us, ms], and ``saved_ms_per_flight``: how much less a flight spends in that call when every
call takes the compiled path instead of the reference, from the sums (medians:
``saved_ms_per_flight_by_medians``).

Where a reference differs from its compiled path at the rounding level (the renderer, the
mechanics, the F/T sample, the controller), the flight flown here moves at that level too; the
costs are still each path's. ::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/ab_calls.py [--calls blob_map displacement ...]
        [--flights 2] [--lab] [--seed 0] [--force-model M.force]
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import sys
import time

from _push import add_push_args, warm_push

# name -> (module, class, method, how the reference runs): ("attr", name, value) sets an
# attribute of the instance for the call; ("method", name) calls another method of the class
CALLS = {
    "blob_map": ("aerotact.perception.markers.track", "MarkerTracker", "blob_map", ("attr", "_blob", None)),
    "displacement": ("aerotact.sensors.gelsight.contact", "GelDisplacement", "__call__", ("method", "numpy_call")),
    "render": ("aerotact.sensors.gelsight.render", "FastRenderer", "render", ("attr", "fused", False)),
    "mechanics": ("aerotact.sensors.gelsight.contact", "GelContactModel", "compute", ("attr", "fused", False)),
    "ft_sample": ("aerotact.sensors.ft", "FtSensor", "sample", ("attr", "compiled", False)),
    "hybrid": ("aerotact.control.hybrid", "HybridController", "update", ("attr", "compiled", False)),
    "state_predict": ("aerotact.estimation.state", "StateEstimator", "predict", ("attr", "compiled", False)),
    "fusion_ft": ("aerotact.estimation.fusion", "ContactForceFilter", "update_ft", ("attr", "compiled", False)),
    "stack_pushes": ("aerotact.onboard.stack", "OnboardStack", "_normal_pushes", ("attr", "compiled", False)),
    "mocap_capture": ("aerotact.sensors.mocap", "MotionCapture", "capture_pose", ("attr", "compiled", False)),
}


def _wrap(cls, method: str, how: tuple, times: dict):
    """Replace ``cls.method`` by the alternating, clocked call; returns the original."""
    orig = cls.__dict__[method]
    ref = getattr(cls, how[1]) if how[0] == "method" else None
    count = [0]
    fast, slow = times["compiled"], times["reference"]
    perf = time.perf_counter

    def call(self, *args, **kw):
        i = count[0]
        count[0] = i + 1
        if not i % 2:
            t0 = perf()
            out = orig(self, *args, **kw)
            fast.append(perf() - t0)
            return out
        if ref is not None:
            t0 = perf()
            out = ref(self, *args, **kw)
            slow.append(perf() - t0)
            return out
        saved = getattr(self, how[1])
        setattr(self, how[1], how[2])
        try:
            t0 = perf()
            out = orig(self, *args, **kw)
            slow.append(perf() - t0)
        finally:
            setattr(self, how[1], saved)
        return out

    setattr(cls, method, call)
    return orig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_push_args(ap)
    ap.add_argument("--calls", nargs="+", default=["blob_map", "displacement"], choices=sorted(CALLS),
                    help="The calls to compare (default: blob_map displacement).")
    ap.add_argument("--flights", type=int, default=2, help="Flights flown with the calls alternating.")
    a = ap.parse_args()
    if a.flights < 1:
        raise SystemExit(f"--flights {a.flights} must be at least 1")

    from aerotact.sim import fly

    fx, est, cfg = warm_push(a, "ab_calls")
    try:
        times, originals = {}, []
        for name in a.calls:
            mod, cls_name, method, how = CALLS[name]
            cls = getattr(importlib.import_module(mod), cls_name)
            times[name] = {"compiled": [], "reference": []}
            originals.append((cls, method, _wrap(cls, method, how, times[name])))
        try:
            walls = []
            for i in range(a.flights):
                sys.stderr.write(f"[ab_calls] flight {i + 1}/{a.flights}\n")
                t0 = time.perf_counter()
                fly("push", cfg, estimator=est)
                walls.append(time.perf_counter() - t0)
        finally:
            for cls, method, orig in originals:
                setattr(cls, method, orig)
    finally:
        fx.close()
    out = {"plant": "lab" if a.lab else "ideal", "seed": a.seed, "flights": a.flights,
           "flight_wall_s": walls, "calls": {}}
    for name, t in times.items():
        c, r = t["compiled"], t["reference"]
        if not (c and r):
            out["calls"][name] = {"n_compiled": len(c), "n_reference": len(r), "note": "not called on both paths"}
            continue
        per_flight = (len(c) + len(r)) / a.flights  # calls a flight
        med_c, med_r = statistics.median(c), statistics.median(r)
        out["calls"][name] = {
            "n_compiled": len(c), "n_reference": len(r), "calls_per_flight": per_flight,
            "median_us": {"compiled": 1e6 * med_c, "reference": 1e6 * med_r},
            "sum_ms": {"compiled": 1e3 * sum(c), "reference": 1e3 * sum(r)},
            "saved_ms_per_flight": 1e3 * per_flight * (sum(r) / len(r) - sum(c) / len(c)),
            "saved_ms_per_flight_by_medians": 1e3 * per_flight * (med_r - med_c),
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
