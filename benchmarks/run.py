"""Speed of the foundation's stages, as one JSON object on stdout.

Each stage is timed on realistic inputs after warm-up, over repeated runs; we report the
median and 90th percentile per call. Flights report the real-time factor (simulated seconds
per wall second of the loop) as the median over repeats. Run: ``make bench`` or
``python benchmarks/run.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

from aerotact.config import Config, MotionControlConfig
from aerotact.control import GeometricController, RigidBodyModel
from aerotact.sim import fly
from aerotact.so3 import rpy_to_R
from aerotact.types import Setpoint, VehicleState
from aerotact.vehicle import Allocator, VehicleModel
from aerotact.world import World


def _time(fn, n: int, repeat: int) -> dict:
    for _ in range(max(1, n // 10)):
        fn()
    per_call = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        per_call.append((time.perf_counter() - t0) / n * 1e3)
    per_call.sort()
    return {
        "median_ms": statistics.median(per_call),
        "p90_ms": per_call[min(len(per_call) - 1, int(0.9 * len(per_call)))],
        "n": n * repeat,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    vm = VehicleModel.from_config()
    alloc = Allocator(vm)
    w_ok = vm.B @ alloc.hover_thrusts()
    w_sat = np.array([0.0, 40.0, vm.mass_kg * 9.81, 0.3, -0.2, 0.1])
    body = RigidBodyModel(vm.mass_kg, vm.inertia_kgm2)
    ctrl = GeometricController(body, MotionControlConfig())
    st = VehicleState(0.0, np.array([0.01, 0, 1.5]), rpy_to_R(0.01, 0.02, 0.1), np.zeros(3), np.zeros(3))
    sp = Setpoint(0.0, np.array([0, 0, 1.5]), np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    world = World()
    world.set_thrusts(alloc.hover_thrusts())

    stages = {
        "allocation_exact": _time(lambda: alloc.allocate(w_ok), 2000, args.repeat),
        "allocation_saturated": _time(lambda: alloc.allocate(w_sat), 2000, args.repeat),
        "controller_step": _time(lambda: ctrl.update(st, sp), 2000, args.repeat),
        "physics_step": _time(lambda: world.step(), 5000, args.repeat),
    }
    flights = {}
    for name, dur in (("hover", 20.0), ("waypoints", 25.0)):
        rtf, wall = [], []
        for r in range(max(3, args.repeat // 2)):
            res = fly(name, Config(), duration_s=dur, seed=r)
            rtf.append(res.metrics["real_time_factor"])
            wall.append(res.wall_s)
        flights[name] = {
            "real_time_factor": statistics.median(rtf),
            "sim_s": dur,
            "wall_s": statistics.median(wall),
        }
    out = {
        "machine": {
            "python": platform.python_version(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
        },
        "stages": stages,
        "flights": flights,
        "throughput": {},
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
