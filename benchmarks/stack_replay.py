"""What the onboard stack alone costs in a push flight, by block: its recorded input replayed.

Flies the bench's push (ideal plant unless ``--lab``, fused force, the bench's 300-press kNN
unless ``--force-model``) once to warm up, and once more, recording every call the flight
made to its stack: the construction's arguments, each message handed to ``receive`` (a copy:
the plant may reuse its buffers), each ``fault`` and each ``step`` with the command it
returned. Then it builds fresh stacks from the same arguments and replays those calls without
a plant. Every replayed command must equal the flight's bit for bit (the script stops if
one does not), so the replay measures exactly the stack the flight ran.

Each round replays twice, in alternating order:

- ``stack``: the calls alone (wall seconds, real-time factor over the flight's sim seconds,
  microseconds per controller tick; ``stack_cpu`` the same by the process's CPU time, which a
  shared host's stolen time does not inflate);
- ``sections``: the same with a clock around each block of the stack (the state estimate,
  the tactile pipeline, the rest of the contact-force step, the supervisor, the mission, the
  hybrid controller, the telemetry, the command, ``receive``); its shares are those of the
  clocked replay, whose clocks cost a few microseconds a tick themselves.

With ``--profile N`` it also prints cProfile's top N functions by own time of one replay
(on stderr). Prints one JSON object::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/stack_replay.py [--rounds 3] [--seed 0] [--lab]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import statistics
import sys
import time

from _push import add_push_args, warm_push


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_push_args(ap)
    ap.add_argument("--rounds", type=int, default=3, help="Replays of each kind (medians).")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="Also print cProfile's top N functions (own time) of one replay on stderr.")
    a = ap.parse_args()
    if a.rounds < 1:
        raise SystemExit(f"--rounds {a.rounds} must be at least 1")

    import numpy as np

    from aerotact.onboard.stack import OnboardStack
    from aerotact.sim import fly

    fx, est, cfg = warm_push(a, "replay")
    try:
        calls: list = []  # ("r", msg) | ("f", t, stream, what) | ("s", t, command)
        built: list = []
        init, receive, fault, step = (OnboardStack.__init__, OnboardStack.receive, OnboardStack.fault,
                                      OnboardStack.step)

        def rec_init(self, config, vehicle, start, **kw):
            built.append((config, vehicle, copy.deepcopy(start), kw))
            init(self, config, vehicle, start, **kw)

        def rec_receive(self, msg):
            calls.append(("r", copy.deepcopy(msg)))
            receive(self, msg)

        def rec_fault(self, t, stream, what):
            calls.append(("f", t, stream, what))
            fault(self, t, stream, what)

        def rec_step(self, t):
            cmd = step(self, t)
            calls.append(("s", t, copy.deepcopy(cmd)))
            return cmd

        OnboardStack.__init__, OnboardStack.receive, OnboardStack.fault, OnboardStack.step = (
            rec_init, rec_receive, rec_fault, rec_step)
        try:
            flight = fly("push", cfg, estimator=est)
        finally:
            OnboardStack.__init__, OnboardStack.receive, OnboardStack.fault, OnboardStack.step = (
                init, receive, fault, step)
        if len(built) != 1:
            raise SystemExit(f"the flight built {len(built)} stacks; the replay expects one")
        sim_s = float(flight.data["t"][-1])
        n_ticks = sum(1 for c in calls if c[0] == "s")
        if cfg.onboard.texture.model:
            raise SystemExit("the replay expects a push without texture recognition")

        def fresh() -> OnboardStack:
            config, vehicle, start, kw = built[0]
            return OnboardStack(config, vehicle, copy.deepcopy(start), **kw)

        def same(x, y) -> bool:
            if type(x) is not type(y):
                return False
            for f in dataclasses.fields(x):
                v, w = getattr(x, f.name), getattr(y, f.name)
                if isinstance(v, np.ndarray):
                    if v.shape != w.shape or v.tobytes() != w.tobytes():
                        return False
                elif v != w:
                    return False
            return True

        def run(s: OnboardStack) -> float:
            """Replay every call into ``s``; wall seconds (its CPU seconds appended to
            ``cpu``). Checks each command afterwards."""
            out = []
            rcv, flt, stp = s.receive, s.fault, s.step
            c0 = time.process_time()
            t0 = time.perf_counter()
            for c in calls:
                kind = c[0]
                if kind == "r":
                    rcv(c[1])
                elif kind == "s":
                    out.append(stp(c[1]))
                else:
                    flt(c[1], c[2], c[3])
            wall = time.perf_counter() - t0
            cpu.append(time.process_time() - c0)
            s.finish()
            want = [c[2] for c in calls if c[0] == "s"]
            for i, (x, y) in enumerate(zip(out, want)):
                if not same(x, y):
                    raise SystemExit(f"the replay's command {i} (t={y.t!r} s) differs from the flight's")
            return wall

        blocks = {
            "state": ("_state",), "tactile_pipeline": ("tactile", "process"),
            "contact_force_rest": ("_contact_force",), "supervisor": ("_supervise",),
            "mission": ("mission", "update"), "hybrid_control": ("control", "update"),
            "telemetry": ("_telemetry",), "command": ("_command",), "receive": ("receive",),
        }

        def clocked() -> tuple[OnboardStack, dict[str, float]]:
            """A fresh stack with a clock around each block; the dict fills with seconds."""
            s = fresh()
            spent = dict.fromkeys(blocks, 0.0)
            for name, path in blocks.items():
                owner = s
                for attr in path[:-1]:
                    owner = getattr(owner, attr)
                fn = getattr(owner, path[-1])

                def timed(*args, _fn=fn, _name=name, **kw):
                    t0 = time.perf_counter()
                    try:
                        return _fn(*args, **kw)
                    finally:
                        spent[_name] += time.perf_counter() - t0

                setattr(owner, path[-1], timed)
            return s, spent

        cpu: list[float] = []
        runs: dict[str, list[float]] = {"stack": [], "sections": [], "stack_cpu": []}
        shares: list[dict[str, float]] = []
        for r in range(a.rounds):
            for kind in (("stack", "sections") if r % 2 == 0 else ("sections", "stack")):
                if kind == "stack":
                    runs["stack"].append(run(fresh()))
                    runs["stack_cpu"].append(cpu[-1])
                else:
                    s, spent = clocked()
                    wall = run(s)
                    runs["sections"].append(wall)
                    # the tactile pipeline runs inside the contact-force step
                    spent["contact_force_rest"] -= spent["tactile_pipeline"]
                    spent["loop_and_step_glue"] = wall - sum(spent.values())
                    shares.append({k: v / wall for k, v in spent.items()})
        if a.profile:
            import cProfile
            import pstats

            pr = cProfile.Profile()
            s = fresh()
            pr.enable()
            run(s)
            pr.disable()
            pstats.Stats(pr, stream=sys.stderr).sort_stats("tottime").print_stats(a.profile)
    finally:
        fx.close()
    med = {k: statistics.median(v) for k, v in runs.items()}
    share = {k: statistics.median(sh[k] for sh in shares) for k in shares[0]}
    out = {
        "plant": "lab" if a.lab else "ideal", "seed": a.seed, "sim_s": sim_s, "rounds": a.rounds,
        "controller_ticks": n_ticks, "flight_wall_s": flight.wall_s, "flight_rtf": sim_s / flight.wall_s,
        "wall_s": {k: {"median": med[k], "runs": v} for k, v in runs.items()},
        "real_time_factor": {k: sim_s / m for k, m in med.items()},
        "us_per_tick": {k: 1e6 * m / n_ticks for k, m in med.items()},
        "share_of_clocked_replay": share,
        "us_per_tick_by_block": {k: 1e6 * v * med["sections"] / n_ticks for k, v in share.items()},
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
