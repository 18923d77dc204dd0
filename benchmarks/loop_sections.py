"""Where a push flight's wall time goes, by the closed loop's sections, without a profiler.

A sampling profiler (``profile_push.py``) inflates code that makes many small calls; this
wraps only the loop's own calls (the plant's ``sense``, ``apply``, ``advance``, ``truth``,
``crash``; the stack's ``receive`` and ``step``; the recorder's ``record`` and ``tactile``)
with a clock each (a Python call and two clock reads more per call, some 5,000 calls a
simulated second) and flies the real ``sim.fly``. ``sense`` is split into the command ticks
(where the 30 Hz camera frames fall) and the others. The first flight of the process warms
numba's kernels and is not counted. Prints one JSON object: per section the seconds, the share
of the flight's wall time, the calls and the microseconds a call::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/loop_sections.py [--lab] [--seed 0] [--stack]

``--stack`` also clocks the blocks inside the stack's ``step`` (``inside_step``: the state,
contact-force, supervisor and telemetry steps of ``OnboardStack``, the tactile pipeline, the
hybrid controller, the mission, the supervisor's checks, the fusion's updates, the F/T
compensation). Those nest (the tactile pipeline and the fusion run inside the contact-force
step), so their shares overlap each other's and ``step``'s; each clock costs its call a Python
call and two clock reads more.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

from _push import add_push_args, warm_push


def _timed(cls, name: str, acc: dict, calls: dict, key=None):
    """Replace ``cls.name`` with a wrapper adding its wall time to ``acc[key(args)]``."""
    fn = getattr(cls, name)
    pc = time.perf_counter

    def wrapper(self, *args, **kwargs):
        t0 = pc()
        out = fn(self, *args, **kwargs)
        k = name if key is None else key(self, *args)
        acc[k] += pc() - t0
        calls[k] += 1
        return out

    setattr(cls, name, wrapper)
    return fn


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_push_args(ap)
    ap.add_argument("--stack", action="store_true", help="Also clock the blocks inside the stack's step.")
    a = ap.parse_args()

    from aerotact.onboard.stack import OnboardStack
    from aerotact.sim import fly
    from aerotact.sim.plant import SimPlant
    from aerotact.sim.recorder import FlightRecorder

    fx, est, cfg = warm_push(a, "sections")
    try:
        acc: dict = defaultdict(float)
        calls: dict = defaultdict(int)
        originals = [
            (SimPlant, "sense", _timed(SimPlant, "sense", acc, calls,
                                       key=lambda p, k, t: "sense (command ticks)" if k % p.command_divisor == 0
                                       else "sense (other ticks)")),
            *((c, n, _timed(c, n, acc, calls)) for c, n in ((SimPlant, "apply"), (SimPlant, "advance"),
                                                          (SimPlant, "truth"), (SimPlant, "crash"),
                                                          (OnboardStack, "receive"), (OnboardStack, "step"),
                                                          (FlightRecorder, "record"), (FlightRecorder, "tactile"))),
        ]
        inner: dict = defaultdict(float)
        inner_calls: dict = defaultdict(int)
        if a.stack:
            originals += [(c, n, _timed(c, n, inner, inner_calls, key=lambda *_, c=c, n=n: f"{c.__name__}.{n}"))
                          for c, n in _stack_blocks()]
        try:
            res = fly("push", cfg, estimator=est)
        finally:
            for cls, name, fn in reversed(originals):
                setattr(cls, name, fn)
    finally:
        fx.close()
    wall, sim = res.wall_s, float(res.data["t"][-1])
    sections = {k: {"s": v, "share": v / wall, "calls": calls[k], "us_per_call": 1e6 * v / max(calls[k], 1)}
                for k, v in sorted(acc.items(), key=lambda kv: -kv[1])}
    rest = wall - sum(acc.values())
    out = {"plant": "lab" if a.lab else "ideal", "seed": a.seed, "sim_s": sim, "wall_s": wall,
           "real_time_factor": sim / wall, "sections": sections,
           "loop_and_clocks": {"s": rest, "share": rest / wall}}
    if a.stack:
        out["inside_step"] = {k: {"s": v, "share": v / wall, "calls": inner_calls[k],
                                  "us_per_call": 1e6 * v / max(inner_calls[k], 1)}
                              for k, v in sorted(inner.items(), key=lambda kv: -kv[1])}
    print(json.dumps(out, indent=1))


def _stack_blocks() -> list[tuple[type, str]]:
    """The (class, method) pairs ``--stack`` clocks inside ``OnboardStack.step``."""
    from aerotact.control.hybrid import HybridController
    from aerotact.control.mission import PushMission
    from aerotact.estimation.contact_force import FtCompensator
    from aerotact.estimation.fusion import ContactForceFilter
    from aerotact.onboard.stack import OnboardStack
    from aerotact.onboard.supervisor import Supervisor
    from aerotact.onboard.tactile import TactilePipeline

    return [*((OnboardStack, n) for n in ("_state", "_contact_force", "_supervise", "_telemetry", "_command")),
            (TactilePipeline, "process"), (HybridController, "update"), (PushMission, "update"),
            (Supervisor, "check"), (Supervisor, "ft_sample"), (ContactForceFilter, "update_ft"),
            (ContactForceFilter, "update_tactile"), (FtCompensator, "contact_force")]


if __name__ == "__main__":
    main()
