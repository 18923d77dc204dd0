"""The texture tour's flight under a realism profile without a texture model (the contacts,
pushes and aborts only): the experiments' configuration (``sim.realism.EXPERIMENT_LAYER``),
the demo's 11 s per contact, one seed; prints one JSON object (contacts reached, touches that
rebounded, the largest true and F/T push, the abort) and keeps the record with ``--out``.

    python benchmarks/realism_tour.py --seed 0
    python benchmarks/realism_tour.py --seed 0 --layer '{"onboard": {"mission": {"max_force_hold_s": 0}}}'
"""

import argparse
import json

import numpy as np

from aerotact.control.mission import Phase
from aerotact.onboard.build import load_force_estimator
from aerotact.sim import fly
from aerotact.sim.realism import EXPERIMENT_LAYER
from aerotact.sim.scenarios import tour_config


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--realism", default="lab")
    ap.add_argument("--force-model", default="/tmp/paper_force/knn2.force")
    ap.add_argument("--layer", default="{}")
    ap.add_argument("--out")
    a = ap.parse_args()
    cfg = tour_config(EXPERIMENT_LAYER, {"realism": {"profile": a.realism}, "sim": {"seed": a.seed},
                                         "onboard": {"texture": {"model": ""}, "mission": {"force_time_s": 11.0},
                                                     "tactile": {"force_model": a.force_model}}},
                      json.loads(a.layer))
    r = fly("texture_tour", cfg, estimator=load_force_estimator(a.force_model))
    d = r.data
    force = d["phase"] == Phase.FORCE
    entries = int(np.sum(np.diff(force.astype(int)) == 1) + force[0])  # contacts and touches that rebounded
    contacts = len(r.mission["contacts"])
    out = {"seed": a.seed, "realism": a.realism, "planned": len(cfg.onboard.mission.contacts_uv_m),
           "contacts": contacts, "force_phase_entries": entries,
           "abort_reason": r.mission["abort_reason"], "max_true_push_n": float(np.max(d["push_true"])),
           "max_ft_push_n": float(np.nanmax(d["push_ft"])), "max_used_push_n": float(np.nanmax(d["push_used"])),
           "flight_s": float(d["t"][-1]), "real_time_factor": r.metrics.get("real_time_factor")}
    if a.out:
        np.savez_compressed(a.out, **d)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
