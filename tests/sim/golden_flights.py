"""The golden flights of ``test_golden_flights.py``: their configurations, the numbers kept of
each, and their regeneration.

Regenerate the stored numbers after an intended change of results (e.g. a speed-up that moves
them at the rounding level; then show the flights' statistics over 10 seeds before and after,
``benchmarks/seed_stats.py``, as docs/performance.md does):

    PYTHONPATH=src python tests/sim/golden_flights.py

(or run the test with ``AEROTACT_REGEN_GOLDEN=1``); ``git diff tests/sim/golden`` shows what moved.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from aerotact.config import build_config
from aerotact.sim import fly

GOLDEN = Path(__file__).parent / "golden"
KEYS = ("force_rmse_n", "force_rmse_meas_n", "force_overshoot_n", "force_undershoot_n", "pos_rmse_mm", "pos_std_mm",
        "contact_time_s", "aborted")
SHORT = {"force_time_s": 3.0, "hover_s": 0.5, "touch_zone_m": 0.0}
REFERENCE = {"hover_seed1": ("hover", 1, 6.0), "waypoints_seed4": ("waypoints", 4, 10.0)}


def golden_knn():
    """The small kNN of the golden push flights (tests/sim/conftest.py's ``knn`` fixture)."""
    from aerotact.datasets.force import generate_split
    from aerotact.perception.force import KnnEstimator

    sp, _ = generate_split(150, seed=11)
    est = KnnEstimator(k=10).fit(sp.features, sp.forces)
    est.test_rmse_xyz_n = (0.8, 0.8, 2.0)
    return est


def push_configs():
    """(name, config layer) of each golden push flight."""
    yield "push_ft_seed5", {"onboard": {"force_source": "ft", "mission": SHORT}, "sim": {"seed": 5}}
    yield "push_tactile_seed5", {"onboard": {"force_source": "tactile", "mission": SHORT}, "sim": {"seed": 5}}
    yield "push_fused_seed5", {"onboard": {"force_source": "fused", "mission": SHORT}, "sim": {"seed": 5}}
    yield "push_paper_filter_wind_seed2", {
        "onboard": {"mission": SHORT, "fusion": {"bias_states": "none", "tactile_noise": "calibration"}},
        "disturbances": {"wind_mps": 2.0}, "sim": {"seed": 2}}
    yield "two_contacts_seed1", {"onboard": {"mission": {
        "contacts_uv_m": [[-0.2, 0.05], [0.2, 0.05]], "standoff_m": 0.10, "overtravel_m": 0.03,
        "force_time_s": 2.0, "hover_s": 0.5, "touch_zone_m": 0.0}}, "sim": {"seed": 1}}


def push_summary(r) -> dict:
    """The numbers kept of a push flight."""
    d = r.data
    out = {k: r.metrics[k] for k in KEYS}
    out.update({"n_rows": int(len(d["t"])), "sum_p": float(np.sum(d["p"])),
                "sum_push_true": float(np.nansum(d["push_true"])), "sum_push_used": float(np.nansum(d["push_used"])),
                "sum_push_fused": float(np.nansum(d["push_fused"])), "n_frames": int(len(r.frames["t"])),
                "sum_force_S": float(np.nansum(r.frames["force_S"])), "ft_tares": r.mission["ft_tares"],
                "contacts": len(r.mission["contacts"])})
    return out


def reference_summary(name: str) -> dict:
    """Fly a reference flight of ``REFERENCE`` and keep its numbers."""
    scenario, seed, duration = REFERENCE[name]
    r = fly(scenario, build_config({"sim": {"seed": seed, "duration_s": duration}}))
    got = {k: r.metrics[k] for k in ("pos_rmse_m", "att_rmse_deg", "max_pos_err_m", "saturated_fraction")}
    got.update({"n_rows": int(len(r.data["t"])), "sum_p": float(np.sum(r.data["p"])),
                "sum_thrust_cmd": float(np.sum(r.data["thrust_cmd"]))})
    return got


def regenerate(knn=None) -> list[Path]:
    """Fly every golden flight with the current code and write both JSON files."""
    knn = knn if knn is not None else golden_knn()
    push = {name: push_summary(fly("push", build_config(layer), estimator=knn)) for name, layer in push_configs()}
    ref = {name: reference_summary(name) for name in REFERENCE}
    out = []
    for fname, data in (("push_flights.json", push), ("reference_flights.json", ref)):
        path = GOLDEN / fname
        path.write_text(json.dumps(data, indent=1))
        out.append(path)
    return out


if __name__ == "__main__":
    for p in regenerate():
        print(f"wrote {p}")
