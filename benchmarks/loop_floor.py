"""What a push flight costs without the onboard stack's controller code: the floor that a
compiled stack could approach, measured.

Flies the bench's push (ideal plant unless ``--lab``, fused force, the bench's 300-press kNN
unless ``--force-model``) once to warm up, and once more, keeping every command that the stack
returned. Then it flies the same plant again (same config, same seed) open loop with those
commands. It calls the plant in the flight's order: ``sense`` every physics tick, ``apply`` at
the command ticks, ``truth`` and ``crash`` where the flight called them, and ``advance``. This
gives the same physics bit for bit; the script checks the recorded positions against the
flight's. The replay runs twice, alternating:

- ``plant``: the simulated world alone (physics, the sensors, the camera's frames);
- ``plant_tactile``: also every delivered frame through a fresh ``TactilePipeline``
  (tracking, kNN force, contact), at the tick it arrives, as in flight.

What ``plant_tactile`` does not do is the stack without its vision: the state estimate, the
fusion, the supervisor, the mission, the hybrid controller, the allocation and the telemetry.
That is what one compiled call per tick would replace. Prints one JSON object with the sim
seconds, each run's wall seconds and real-time factor (medians over ``--rounds``), and the
share of the flight that each part takes::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/loop_floor.py [--rounds 3] [--seed 0] [--lab]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from _push import add_push_args, warm_push


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_push_args(ap)
    ap.add_argument("--rounds", type=int, default=3, help="Flights and replays of each kind (medians).")
    a = ap.parse_args()
    if a.rounds < 1:
        raise SystemExit(f"--rounds {a.rounds} must be at least 1")

    import numpy as np

    from aerotact.onboard.stack import OnboardStack
    from aerotact.onboard.tactile import TactilePipeline
    from aerotact.sim import fly
    from aerotact.sim.plant import SimPlant
    from aerotact.sim.scenarios import get_scenario
    from aerotact.sim.scheduler import _start
    from aerotact.types import TactileFrame

    fx, est, cfg = warm_push(a, "floor")
    try:
        commands: list = []
        step = OnboardStack.step

        def fly_keeping_commands():
            """A flight, with every command of its stack in ``commands`` (replaced)."""
            commands.clear()

            def keep(self, t):
                cmd = step(self, t)
                commands.append(cmd)
                return cmd

            OnboardStack.step = keep
            try:
                return fly("push", cfg, estimator=est)
            finally:
                OnboardStack.step = step

        flight = fly_keeping_commands()
        n_commands = len(commands)
        sim_s = float(flight.data["t"][-1])

        sc = get_scenario("push")

        def replay(tactile: bool) -> tuple[float, np.ndarray]:
            """The flight's plant open loop with its commands: (wall seconds, recorded positions)."""
            p0, R0 = _start(sc, cfg)
            plant = SimPlant(cfg, cfg.sim.seed, p0, R0, airborne=sc.airborne, contact_sensors=sc.contact)
            start = plant.start()
            pipe = None
            if tactile:
                pipe = TactilePipeline(start.tactile_reference, est, cfg.onboard.tactile)
            clock = plant.clock
            cdiv = plant.command_divisor
            rdiv = clock.divisor(cfg.sim.record_hz, "recorder")
            dt = clock.dt
            last = (len(commands) - 1) * cdiv
            p_ref = start.state.p  # the crash check's reference: any position reads the same cost
            ps = []
            t0 = time.perf_counter()
            for k in range(last + 1):
                t = k * dt
                for msg in plant.sense(k, t):
                    if pipe is not None and type(msg) is TactileFrame:
                        pipe.process(msg)
                        plant.frame_truth(msg.index)
                if k % cdiv == 0:
                    cmd = commands[k // cdiv]
                    plant.apply(cmd)
                    plant.crash(p_ref, cfg.sim.crash_pos_err_m, cfg.sim.crash_tilt_deg)
                if k % rdiv == 0:
                    ps.append(plant.truth().state.p)
                if k == last:
                    break
                plant.advance()
            wall = time.perf_counter() - t0
            return wall, np.array(ps)

        runs: dict[str, list[float]] = {"flight": [flight.wall_s], "plant": [], "plant_tactile": []}
        for r in range(a.rounds):
            order = ("plant", "plant_tactile") if r % 2 == 0 else ("plant_tactile", "plant")
            for kind in order:
                wall, ps = replay(kind == "plant_tactile")
                if not np.array_equal(ps, flight.data["p"]):
                    raise SystemExit(f"the {kind} replay left the flight's path: its recorded positions differ")
                runs[kind].append(wall)
            if r + 1 < a.rounds:
                again = fly_keeping_commands()
                if len(commands) != n_commands or not np.array_equal(again.data["p"], flight.data["p"]):
                    raise SystemExit("a second flight of the same config differs from the first")
                runs["flight"].append(again.wall_s)
    finally:
        fx.close()
    med = {k: statistics.median(v) for k, v in runs.items()}
    out = {
        "plant": "lab" if a.lab else "ideal", "seed": a.seed, "sim_s": sim_s, "rounds": a.rounds,
        "wall_s": {k: {"median": med[k], "runs": v} for k, v in runs.items()},
        "real_time_factor": {k: sim_s / m for k, m in med.items()},
        "share_of_flight": {
            "plant": med["plant"] / med["flight"],
            "tactile_pipeline": (med["plant_tactile"] - med["plant"]) / med["flight"],
            "rest_of_stack_and_loop": 1.0 - med["plant_tactile"] / med["flight"],
        },
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
