"""Real-time factor of a push flight, ideal against lab, alternating in one process (so both
see the same machine load); prints one JSON object with the medians.

    python benchmarks/realism_push_cost.py --rounds 3
"""

import argparse
import json
import statistics

from aerotact.onboard.build import load_force_estimator
from aerotact.sim import fly
from aerotact.sim.realism import EXPERIMENT_LAYER
from aerotact.sim.scenarios import scenario_config


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--source", default="fused")
    ap.add_argument("--force-model", default="/tmp/paper_force/knn2.force")
    a = ap.parse_args()
    est = load_force_estimator(a.force_model)
    rtf: dict[str, list[float]] = {"ideal": [], "lab": []}
    for k in range(a.rounds):
        for profile in ("ideal", "lab"):
            cfg = scenario_config("push", EXPERIMENT_LAYER, {"realism": {"profile": profile}, "sim": {"seed": k},
                                                             "onboard": {"force_source": a.source,
                                                                         "tactile": {"force_model": a.force_model}}})
            rtf[profile].append(fly("push", cfg, estimator=est).metrics["real_time_factor"])
    med = {p: statistics.median(v) for p, v in rtf.items()}
    print(json.dumps({"rounds": a.rounds, "source": a.source, "rtf": rtf, "rtf_median": med,
                      "lab_over_ideal": med["lab"] / med["ideal"]}))


if __name__ == "__main__":
    main()
