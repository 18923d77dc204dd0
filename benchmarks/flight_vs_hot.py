"""What the tactile path costs inside a push flight against the same work replayed back to back.

Flies the bench's push (ideal plant, fused force, the bench's 300-press knn unless
``--force-model``) once to warm up, then once with a clock around every
``TactilePipeline.process`` (tracking + force + contact) and every ``GelSightCamera.capture``
(contact mechanics + render), keeping each call's arguments. It then replays the same frames
through a fresh pipeline, and the same captures through the flight's camera, one call after the
other ("hot": their code and data stay in the caches), and again with ``MB`` megabytes of other
memory written between two calls (``--flush``), which evicts them as the rest of a flight does.
Prints one JSON object: per path the median and mean microseconds in flight, hot, and after each
flush size, with the call counts (captures split by contact)::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/flight_vs_hot.py [--flush 1 16 64] [--seed 0]

The bench's stage budgets are timed hot; a flight pays what the flush columns show.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time


def _stats(v: list[float]) -> dict:
    return {"n": len(v), "median_us": 1e6 * statistics.median(v), "mean_us": 1e6 * statistics.fmean(v)} if v else {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--force-model", default=None)
    ap.add_argument("--flush", type=float, nargs="*", default=[1.0, 16.0, 64.0],
                    help="Megabytes written between two replayed calls (one replay per size).")
    a = ap.parse_args()

    import numpy as np

    from aerotact.app.bench import Fixtures
    from aerotact.config import build_config
    from aerotact.onboard.tactile import TactilePipeline
    from aerotact.sensors.gelsight.camera import GelSightCamera
    from aerotact.sim import fly

    fx = Fixtures(force_model=a.force_model, progress=lambda m: sys.stderr.write(f"[flight_vs_hot] {m}\n"))
    try:
        est = fx.push_estimator
        cfg = build_config({"onboard": {"force_source": "fused"}, "sim": {"seed": a.seed}})
        fly("push", cfg, estimator=est)  # warm-up: numba's kernels, the texture tiles
        pc = time.perf_counter
        frames, captures, refs, cams = [], [], [], []
        init, process, capture = TactilePipeline.__init__, TactilePipeline.process, GelSightCamera.capture

        def keep_reference(self, reference, *args, **kwargs):
            refs.append(reference)  # the no-contact frame the flight's tracker was built on
            init(self, reference, *args, **kwargs)

        def timed_process(self, frame):
            t0 = pc()
            out = process(self, frame)
            frames.append((frame, pc() - t0))
            return out

        def timed_capture(self, *args):
            if not cams:
                cams.append(self)
            t0 = pc()
            capture(self, *args)
            captures.append((args, pc() - t0))

        TactilePipeline.__init__, TactilePipeline.process = keep_reference, timed_process
        GelSightCamera.capture = timed_capture
        try:
            res = fly("push", cfg, estimator=est)
        finally:
            TactilePipeline.__init__, TactilePipeline.process, GelSightCamera.capture = init, process, capture
        reference = refs[0]
        cam = cams[0]
        in_contact = [len(c[0]) > 1 for c in captures]  # a capture without contact takes the time alone

        def replay(flush_mb: float) -> tuple[list[float], list[float], list[float]]:
            junk = np.ones(max(1, int(flush_mb * 2**20) // 8)) if flush_mb > 0 else None
            p = TactilePipeline(reference, est, cfg.onboard.tactile)
            tp, tc, tf = [], [], []
            for frame, _ in frames:
                if junk is not None:
                    junk += 1.0
                t0 = pc()
                p.process(frame)
                tp.append(pc() - t0)
            for (args, _), contact in zip(captures, in_contact):
                if junk is not None:
                    junk += 1.0
                t0 = pc()
                cam.capture(*args)
                (tc if contact else tf).append(pc() - t0)
                cam.poll(float("inf"))  # (the replayed frames are not delivered anywhere)
            return tp, tc, tf

        def block(tp, tc, tf) -> dict:
            return {"tactile_pipeline": _stats(tp), "capture_in_contact": _stats(tc), "capture_no_contact": _stats(tf)}

        out = {"seed": a.seed, "real_time_factor": res.metrics["real_time_factor"],
               "in_flight": block([d for _, d in frames], [d for (_, d), c in zip(captures, in_contact) if c],
                                  [d for (_, d), c in zip(captures, in_contact) if not c]),
               "hot": block(*replay(0.0))}
        for mb in a.flush:
            out[f"flush_{mb:g}_mb"] = block(*replay(mb))
    finally:
        fx.close()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
