"""Table II under a realism profile, one force source per process (so the three sources can
run side by side): flies seeds 0 .. N-1 of the push with the experiments' configuration
(``sim.realism.EXPERIMENT_LAYER``) and writes the per-seed metrics as JSON; ``--combine``
reads such files and prints the table (``experiments.force_tracking.table_markdown``).

    python benchmarks/realism_table.py --source ft --seeds 10 --out ft.json
    python benchmarks/realism_table.py --combine ft.json tactile.json fused.json

``--layer JSON`` adds a config layer on top (an ablation: ``'{"realism": {"rod": {"compliant":
false}}}'`` flies the welded rod); ``--paired A.json B.json`` prints the per-seed differences
B - A of two such files of one source.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from aerotact.experiments.force_tracking import summarise, table_markdown
from aerotact.jsonable import jsonable
from aerotact.onboard.build import load_force_estimator
from aerotact.sim.realism import EXPERIMENT_LAYER
from aerotact.sim import fly
from aerotact.sim.scenarios import scenario_config


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--source")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--realism", default="lab")
    ap.add_argument("--force-model", default="/tmp/paper_force/knn2.force")
    ap.add_argument("--out")
    ap.add_argument("--combine", nargs="*")
    ap.add_argument("--layer", default="{}")
    ap.add_argument("--paired", nargs=2)
    a = ap.parse_args()
    if a.paired:
        A, B = ({r["seed"]: r for r in json.loads(Path(f).read_text())["per_seed"]} for f in a.paired)
        seeds = sorted(set(A) & set(B))
        out = {"seeds": len(seeds)}
        for k in ("force_rmse_meas_n", "force_rmse_n", "force_overshoot_n", "pos_rmse_mm", "pos_std_mm"):
            d = np.array([B[s][k] - A[s][k] for s in seeds])
            out[k] = {"a_mean": float(np.mean([A[s][k] for s in seeds])), "b_mean": float(np.mean([B[s][k] for s in seeds])),
                      "diff_mean": float(d.mean()), "diff_std": float(d.std()), "below": int(np.sum(d < 0))}
        print(json.dumps(out, indent=1))
        return
    if a.combine:
        rows = [r for f in a.combine for r in json.loads(Path(f).read_text())["per_seed"]]
        srcs = tuple(s for s in ("ft", "tactile", "fused") if any(r["force_source"] == s for r in rows))
        # paired per seed: only the seeds every source has flown
        common = set.intersection(*({r["seed"] for r in rows if r["force_source"] == s} for s in srcs))
        rows = [r for r in rows if r["seed"] in common]
        seeds = len(common)
        summary = summarise(rows, seeds, srcs)
        print(table_markdown(summary))
        print(json.dumps(jsonable({s: summary[s] for s in srcs})))
        by = {(r["force_source"], r["seed"]): r for r in rows}
        for k in ("force_rmse_meas_n", "force_rmse_n", "pos_rmse_mm", "pos_std_mm"):
            for x, y in (("fused", "ft"), ("fused", "tactile"), ("tactile", "ft")):
                if x in srcs and y in srcs:
                    d = np.array([by[x, s][k] - by[y, s][k] for s in sorted(common)])
                    print(f"paired {k} {x} - {y}: {d.mean():+.3f} +- {d.std():.3f} ({int(np.sum(d < 0))} of {len(d)} "
                          f"seeds below)")
        return
    cfg = scenario_config("push", EXPERIMENT_LAYER, {"realism": {"profile": a.realism},
                                                     "onboard": {"tactile": {"force_model": a.force_model}}},
                          json.loads(a.layer))
    est = load_force_estimator(a.force_model)
    rows = []
    for seed in range(a.seeds):  # written after every flight: a run cut short keeps its seeds
        r = fly("push", cfg.with_updates(onboard={"force_source": a.source}, sim={"seed": seed}), estimator=est)
        rows.append({"seed": seed, **r.metrics})
        Path(a.out).write_text(json.dumps(jsonable({"per_seed": rows}), indent=1) + "\n")


if __name__ == "__main__":
    main()
