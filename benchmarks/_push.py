"""The bench's push flight as the flight benchmarks set it up (``loop_floor``, ``loop_sections``,
``stack_replay``, ``flight_frames``): their shared arguments, the fixtures and a warm-up flight.

Kept here, beside the scripts, rather than in ``aerotact``: the scripts also run against a
baseline tree (``PYTHONPATH=/tmp/base/src``) that has no new helper, so this uses only the
package's long-standing API. A script imports it as ``_push`` (its own folder is on
``sys.path`` when it runs as ``python benchmarks/NAME.py``).
"""

from __future__ import annotations

import argparse
import sys


def add_push_args(ap: argparse.ArgumentParser) -> None:
    """``--lab``, ``--seed`` and ``--force-model`` of the bench's push."""
    ap.add_argument("--lab", action="store_true", help="The lab plant (sim.realism.EXPERIMENT_LAYER).")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--force-model", default=None)


def warm_push(a: argparse.Namespace, tag: str):
    """``(fixtures, force estimator, config)`` of the bench's push (fused force, ``a.seed``, the
    lab plant with ``a.lab``), after one flight of it: numba's kernels and the caches warm. The
    caller closes the fixtures; progress goes to stderr as ``[tag] ...``."""
    from aerotact.app.bench import Fixtures
    from aerotact.config import build_config
    from aerotact.sim import fly
    from aerotact.sim.realism import EXPERIMENT_LAYER

    fx = Fixtures(force_model=a.force_model, progress=lambda m: sys.stderr.write(f"[{tag}] {m}\n"))
    try:
        est = fx.push_estimator
        cfg = build_config(*([EXPERIMENT_LAYER] if a.lab else []),
                           {"onboard": {"force_source": "fused"}, "sim": {"seed": a.seed}})
        fly("push", cfg, estimator=est)
    except BaseException:
        fx.close()
        raise
    return fx, est, cfg
