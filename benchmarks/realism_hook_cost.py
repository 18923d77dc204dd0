"""Per-call cost of the lab profile's plant hooks (the ESC steps, the command period's thrust
factors and force, the messages) and what they add per simulated second at the configured
rates, with the NumPy paths of the first two beside them (``*_numpy``); prints one JSON object.
Medians of --repeat."""

import argparse
import json
import time

import numpy as np

from aerotact.config import build_config
from aerotact.sim.plant import SimPlant


def _per_call(fn, n: int) -> float:
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    cfg = build_config({"realism": {"profile": "lab"}})
    p = SimPlant(cfg, 0, (1.0, 0.0, 1.5), np.eye(3), airborne=True, contact_sensors=False)
    r = p.realism
    T = np.full(6, 7.3)
    prof = np.tile(T, (p.command_divisor, 1))
    # what a flight calls each command period: the ESC steps, then the period's thrust factors and
    # force (compiled where numba loads, PlantRealism.compiled); the messages hook every tick
    # (the NumPy paths, the reference, measured beside them as "*_numpy")
    rows = {"quantise": [], "period": [], "messages": [], "quantise_numpy": [], "period_numpy": []}
    compiled = r.compiled
    for _ in range(a.repeat):
        for on, tag in ((compiled, ""), (False, "_numpy")):
            r.compiled = on
            rows["quantise" + tag].append(_per_call(lambda: r.quantise(T), a.calls))
            rows["period" + tag].append(_per_call(lambda: r.period(prof, 1.0, p.world), a.calls))
        r.compiled = compiled
        rows["messages"].append(_per_call(lambda: r.messages([], 0.0), a.calls))
    # the ideal plant's own cost of one simulated second (apply at the command rate, a physics
    # step per tick), same process, same load
    from aerotact.types import RotorThrustCommand

    ideal = SimPlant(build_config({}), 0, (1.0, 0.0, 1.5), np.eye(3), airborne=True, contact_sensors=False)
    cmd = RotorThrustCommand(0.0, T)

    def one_second():
        for k in range(cfg.world.physics_hz):
            if k % ideal.command_divisor == 0:
                ideal.apply(cmd)
            ideal.advance()

    base = [_per_call(one_second, 1) for _ in range(a.repeat)]
    med = {k: float(np.median(v)) for k, v in rows.items()}
    cmd_hz, phys_hz = cfg.onboard.rate_hz, cfg.world.physics_hz
    per_s = cmd_hz * (med["quantise"] + med["period"]) + phys_hz * med["messages"]
    print(json.dumps({"compiled": compiled, "us_per_call": {k: 1e6 * v for k, v in med.items()}, "command_hz": cmd_hz,
                      "physics_hz": phys_hz, "hooks_ms_per_sim_s": 1e3 * per_s,
                      "ideal_plant_ms_per_sim_s": 1e3 * float(np.median(base))}))


if __name__ == "__main__":
    main()
