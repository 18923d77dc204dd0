"""Where the push flight's time goes: one full-image push flight under pyinstrument.

Runs the push mission (fused force, knn) once on the calling thread, single-threaded, and
prints pyinstrument's call tree (text) on stdout; ``--html PATH`` also writes the
interactive page. Pin it for numbers comparable with ``aerotact bench``::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/profile_push.py [--force-model M.force] [--lab]

Without ``--force-model`` a knn (K = 50) is fitted on 300 simulated presses first (not
profiled). Needs the dev extra (``pip install -e '.[dev]'``: pyinstrument).
"""

from __future__ import annotations

import argparse
import sys


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--force-model", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--interval-s", type=float, default=0.0005, help="Sampling interval.")
    ap.add_argument("--html", default=None, help="Also write pyinstrument's HTML page here.")
    ap.add_argument("--lab", action="store_true", help="Fly the lab plant (sim.realism.EXPERIMENT_LAYER), as the "
                    "experiments, the demo and the sweeps do; default: the ideal plant, as `aerotact bench`'s push.")
    a = ap.parse_args()
    try:
        from pyinstrument import Profiler
    except ImportError:
        raise SystemExit("needs pyinstrument: pip install -e '.[dev]'") from None

    from aerotact.app.bench import Fixtures
    from aerotact.config import build_config
    from aerotact.sim import fly
    from aerotact.sim.realism import EXPERIMENT_LAYER

    fx = Fixtures(force_model=a.force_model, progress=lambda m: sys.stderr.write(f"[profile] {m}\n"))
    try:
        est = fx.push_estimator
        prof = Profiler(interval=a.interval_s)
        prof.start()
        layers = [EXPERIMENT_LAYER] if a.lab else []
        res = fly("push", build_config(*layers, {"onboard": {"force_source": "fused"}, "sim": {"seed": a.seed}}),
                  estimator=est)
        prof.stop()
    finally:
        fx.close()
    sys.stderr.write(f"[profile] real-time factor {res.metrics['real_time_factor']:.2f} under the profiler "
                     f"(sim {res.data['t'][-1]:.1f} s, wall {res.wall_s:.2f} s)\n")
    print(prof.output_text(unicode=False, color=False))
    if a.html:
        with open(a.html, "w") as f:
            f.write(prof.output_html())


if __name__ == "__main__":
    main()
