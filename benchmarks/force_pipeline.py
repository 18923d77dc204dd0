"""Per-frame latency of the tactile force path: tracking + feature + force prediction.

Prints one JSON object: median and p90 ms per 320 x 240 frame for the tracker alone and
for tracker + feature + each estimator given as a model file (the online single-frame
path), on a sequence of simulated presses. Run:
``python benchmarks/force_pipeline.py MODEL.force [MODEL.force ...] [--frames N]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from aerotact.perception.force import load_model
from aerotact.perception.markers import MarkerTracker
from aerotact.sensors.gelsight import GelContact, GelSightModel


def _stats(ts):
    a = np.sort(np.asarray(ts) * 1e3)
    return {"median_ms": float(np.median(a)), "p90_ms": float(a[int(0.9 * (len(a) - 1))]), "n": len(a)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("models", nargs="*")
    ap.add_argument("--frames", type=int, default=300)
    args = ap.parse_args()
    m = GelSightModel(seed=0)
    rng = np.random.default_rng(0)
    tracker = MarkerTracker(m.reference_frame(rng))
    # A press that loads, shears and unloads (a smooth sequence, as the camera sees it).
    s = np.sin(np.linspace(0, np.pi, args.frames))
    frames = [m.frame(GelContact(normal_force_n=12 * v, shear_force_n=(4 * v, -2 * v)), rng)[0] for v in s]
    ests = {p: load_model(p)[0] for p in args.models}
    ts_track = []
    ts_all = {p: [] for p in ests}
    for img in frames:
        t0 = time.perf_counter()
        fld = tracker.update(img)
        x = fld.feature()
        t1 = time.perf_counter()
        ts_track.append(t1 - t0)
        for p, est in ests.items():
            t2 = time.perf_counter()
            est.predict(x)
            ts_all[p].append(t1 - t0 + time.perf_counter() - t2)
    out = {"frames": args.frames, "tracking_feature": _stats(ts_track)}
    for p, ts in ts_all.items():
        out[f"tracking_feature_{ests[p].name}"] = _stats(ts)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
