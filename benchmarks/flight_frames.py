"""What a push flight's tactile frames cost as the flight makes them, beside the bench's frame.

The bench's ``frame_fast`` (the budget "a whole tactile frame in contact") times
``GelSightModel.frame`` on 48 prepared contacts, their texture patches sampled beforehand. A
flight's camera does more per frame in contact: it maps the tip contact into the sensor
frame and samples the wall's texture under the view (``GelSightCamera.gel_contact``, a
bilinear warp of the panel over the contact's box), then makes the frame, queues it with its
truth. This flies the bench's push (ideal plant unless ``--lab``, fused force, the bench's
300-press kNN unless ``--force-model``) once to warm up and once with a clock around each
capture (``sim.plant.capture_tactile``), keeping the in-contact captures' inputs. Then it
replays those captures back to back through the flight's camera (hot) and, on the same
contacts, ``GelSightModel.frame`` alone (what the bench's stage times). Prints one JSON
object: per kind the count, the median, the 90th percentile and the sum [ms]::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/flight_frames.py [--lab] [--seed 0] [--rounds 2]
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import time

from _push import add_push_args, warm_push


def _summary(xs: list[float]) -> dict:
    s = sorted(xs)
    return {"n": len(s), "median_ms": 1e3 * statistics.median(s), "p90_ms": 1e3 * s[int(0.9 * (len(s) - 1))],
            "sum_s": sum(s)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_push_args(ap)
    ap.add_argument("--rounds", type=int, default=2, help="Hot replays of the captures (each timed).")
    a = ap.parse_args()
    if a.rounds < 1:
        raise SystemExit(f"--rounds {a.rounds} must be at least 1")

    import numpy as np

    import aerotact.sim.plant as plant_mod
    from aerotact.sim import fly

    fx, est, cfg = warm_push(a, "frames")
    capture = plant_mod.capture_tactile
    try:
        in_flight = {"contact": [], "no_contact": []}
        kept: list = []  # (camera, capture's arguments) of each in-contact capture

        def timed(world, camera):
            c = world.tip_contact()
            if c is None or c.other != "wall":
                t0 = time.perf_counter()
                capture(world, camera)
                in_flight["no_contact"].append(time.perf_counter() - t0)
                return
            # capture_tactile's own steps, with their inputs kept for the replay
            t0 = time.perf_counter()
            surface = world.surface_at(c.point)
            tip, R_W_E = world.tip_pose()
            _, R_wall = world.wall_frame()
            args = (world.time, c, surface.texture, surface.local_m, R_W_E, R_wall, tip, world.tip_velocity())
            camera.capture(*args)
            in_flight["contact"].append(time.perf_counter() - t0)
            kept.append((camera, copy.deepcopy(args)))

        plant_mod.capture_tactile = timed
        try:
            flight = fly("push", cfg, estimator=est)
        finally:
            plant_mod.capture_tactile = capture
        if not kept:
            raise SystemExit("the flight made no frame in contact")
        cam = kept[0][0]
        hot_capture: list[float] = []
        hot_frame: list[float] = []
        contacts = []
        for _, args in kept:  # the GelContact each capture made (its texture sampled on demand)
            gc, _, fn = cam.gel_contact(*args[1:7])
            contacts.append(gc if fn > 0 and gc.normal_force_n > 0 else None)
        rng = np.random.default_rng(0)
        for _ in range(a.rounds):
            for _, args in kept:
                t0 = time.perf_counter()
                cam.capture(*args)
                hot_capture.append(time.perf_counter() - t0)
                cam._queue.clear()  # (the replay's frames are not delivered)
            for gc in contacts:
                t0 = time.perf_counter()
                cam.model.frame(gc, rng)
                hot_frame.append(time.perf_counter() - t0)
    finally:
        plant_mod.capture_tactile = capture
        fx.close()
    n = len(kept)
    out = {
        "plant": "lab" if a.lab else "ideal", "seed": a.seed, "flight_wall_s": flight.wall_s,
        "flight_rtf": flight.metrics["real_time_factor"],
        "in_flight_contact": _summary(in_flight["contact"]),
        "in_flight_no_contact": _summary(in_flight["no_contact"]),
        "hot_capture_contact": _summary(hot_capture[-n:]),
        "hot_model_frame_contact": _summary(hot_frame[-n:]),
        "contact_frames_share_of_flight": sum(in_flight["contact"]) / flight.wall_s,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
