"""Flights' statistics over seeds, before and after a change that moves results at the
rounding level: the same flights on two source trees, paired by seed (push flights, or with
``--tour`` the demo's texture tour).

Each tree flies the default push mission (the ideal plant; ``--lab``: the lab plant) for
every seed and force source in a fresh process of its own (``PYTHONPATH`` = that tree; both
trees at once with ``--jobs 2``), with a kNN (K = 10) fitted in that tree on 150 simulated
presses (seed 11: the golden flights' model; ``--force-model``: that model file), and reports
per flight the force RMSE and the position RMSE. Prints one JSON object: per source and
metric, each tree's mean and seed-to-seed std, the paired differences (after - before) with
their mean and standard error, and whether the mean difference lies within the seed-to-seed
std::

    mkdir -p /tmp/base && git archive main src | tar -x -C /tmp/base
    python benchmarks/seed_stats.py --base /tmp/base/src --seeds 10 --jobs 2 > stats.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent / "src"
METRICS = ("force_rmse_n", "pos_rmse_mm", "force_rmse_meas_n", "contact_time_s")
TOUR_METRICS = ("accuracy_per_step", "accuracy_post_contact", "time_to_correct_s_median", "contacts_reached", "sim_s")

_RUNNER = """
import json, sys
from aerotact.config import build_config
from aerotact.datasets.force import generate_split
from aerotact.perception.force import KnnEstimator
from aerotact.sim import fly
a = json.loads(sys.argv[1])
layers = []
if a.get("lab"):  # (imported only then: a baseline tree from before the realism profiles has none)
    from aerotact.sim.realism import EXPERIMENT_LAYER
    layers = [EXPERIMENT_LAYER]
if a.get("force_model"):  # a calibrated model (e.g. the paper's kNN on 10,000 presses), loaded in this tree
    from aerotact.onboard.build import load_force_estimator
    est = load_force_estimator(a["force_model"])
else:
    sp, _ = generate_split(150, seed=11)
    est = KnnEstimator(k=10).fit(sp.features, sp.forces)
    est.test_rmse_xyz_n = (0.8, 0.8, 2.0)
out = []
for source in a["sources"]:
    for seed in a["seeds"]:
        r = fly("push", build_config(*layers, {"onboard": {"force_source": source}, "sim": {"seed": seed}}),
                estimator=est)
        m = {k: float(r.metrics[k]) for k in a["metrics"]}
        m.update(source=source, seed=seed, aborted=bool(r.metrics["aborted"]))
        out.append(m)
        sys.stderr.write(f"[{a['name']}] {source} seed {seed}: force rmse {m['force_rmse_n']:.4f} N\\n")
print(json.dumps(out))
"""

# The demo's texture tour (lab plant, two passes, 11 s of force control a contact, fused), with
# the given models, instead of the pushes.
_TOUR_RUNNER = """
import json, sys
from aerotact.experiments.texture_recognition import run_texture_tour
from aerotact.onboard.build import load_force_estimator
from aerotact.sim.realism import EXPERIMENT_LAYER
from aerotact.sim.scenarios import tour_config
a = json.loads(sys.argv[1])
est = load_force_estimator(a["force_model"])
models = {"onboard": {"force_source": "fused", "tactile": {"force_model": a["force_model"]},
                      "texture": {"model": a["tour"]}}}
out = []
for seed in a["seeds"]:
    cfg = tour_config({"onboard": {"mission": {"force_time_s": 11.0}}}, EXPERIMENT_LAYER, models, passes=2)
    summary, r = run_texture_tour(cfg.with_updates(sim={"seed": seed}), estimator=est)
    m = {k: float("nan") if summary[k] is None else float(summary[k]) for k in a["metrics"]}
    m.update(source="tour", seed=seed, aborted=bool(summary["aborted"]))
    out.append(m)
    sys.stderr.write(f"[{a['name']}] tour seed {seed}: {m['accuracy_per_step']:.4f} per step\\n")
print(json.dumps(out))
"""


def _start(name: str, src: Path, seeds, sources, nice: int, lab: bool = False, tour: dict | None = None,
           force_model: str | None = None) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1")
    arg = {"name": name, "seeds": seeds, "sources": sources, "metrics": list(METRICS), "lab": lab,
           "force_model": force_model}
    if tour:
        arg.update(tour, metrics=list(TOUR_METRICS))
    pre = (lambda: os.nice(nice)) if nice else None  # the child's niceness
    return subprocess.Popen([sys.executable, "-c", _TOUR_RUNNER if tour else _RUNNER, json.dumps(arg)], env=env,
                            stdout=subprocess.PIPE, text=True, preexec_fn=pre)  # noqa: PLW1509


def _finish(p: subprocess.Popen, name: str) -> list[dict]:
    out, _ = p.communicate()
    if p.returncode != 0:
        raise SystemExit(f"the {name} flights failed (exit {p.returncode})")
    return json.loads(out)


def _table(before: list[dict], after: list[dict], sources, metrics=METRICS) -> dict:
    res = {}
    for source in sources:
        b = {r["seed"]: r for r in before if r["source"] == source}
        a = {r["seed"]: r for r in after if r["source"] == source}
        seeds = sorted(set(a) & set(b))
        row = {"seeds": seeds, "aborted_before": sum(b[s]["aborted"] for s in seeds),
               "aborted_after": sum(a[s]["aborted"] for s in seeds)}
        for k in metrics:
            vb, va = [b[s][k] for s in seeds], [a[s][k] for s in seeds]
            d = [x - y for x, y in zip(va, vb)]
            sd_b = statistics.stdev(vb) if len(vb) > 1 else math.nan
            row[k] = {"before_mean": statistics.fmean(vb), "before_std": sd_b,
                      "after_mean": statistics.fmean(va), "after_std": statistics.stdev(va) if len(va) > 1 else math.nan,
                      "diff_mean": statistics.fmean(d),
                      "diff_se": statistics.stdev(d) / math.sqrt(len(d)) if len(d) > 1 else math.nan,
                      "diff_max_abs": max(abs(x) for x in d),
                      "within_seed_std": abs(statistics.fmean(d)) <= sd_b,
                      "before": vb, "after": va}
        res[source] = row
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, type=Path, help="Baseline source folder (holds aerotact/).")
    ap.add_argument("--after", type=Path, default=HERE, help="Tree measured as 'after' (default: this checkout's src).")
    ap.add_argument("--seeds", type=int, default=10, help="Seeds 0 .. N-1.")
    ap.add_argument("--sources", nargs="+", default=["ft", "tactile", "fused"])
    ap.add_argument("--jobs", type=int, choices=(1, 2), default=1, help="2: both trees at once.")
    ap.add_argument("--nice", type=int, default=5)
    ap.add_argument("--lab", action="store_true", help="Fly the lab plant (sim.realism.EXPERIMENT_LAYER), as the "
                    "experiments and the demo do; default: the ideal plant.")
    ap.add_argument("--tour", metavar="TEXTURE.onnx", default=None, help="Fly the demo's texture tour instead "
                    "(lab plant, two passes, fused; --sources does not apply) with this texture model and "
                    "--force-model.")
    ap.add_argument("--force-model", default=None, help="The force model (.force) of the pushes (default: the "
                    "golden flights' kNN, K = 10 on 150 presses, fitted in each tree) or of the tour (required "
                    "there), e.g. the demo's runs/cache/quick/force_knn.force.")
    a = ap.parse_args()
    if a.tour and not a.force_model:
        ap.error("--tour needs --force-model")
    model = str(Path(a.force_model).resolve()) if a.force_model else None
    tour = {"tour": str(Path(a.tour).resolve()), "force_model": model} if a.tour else None
    sources = ["tour"] if tour else a.sources
    seeds = list(range(a.seeds))
    runs = [("before", a.base), ("after", a.after)]
    if a.jobs == 2:
        procs = [_start(name, src, seeds, a.sources, a.nice, a.lab, tour, model) for name, src in runs]
        before, after = (_finish(p, name) for p, (name, _) in zip(procs, runs))
    else:
        before, after = (_finish(_start(name, src, seeds, a.sources, a.nice, a.lab, tour, model), name)
                         for name, src in runs)
    print(json.dumps({"base": str(a.base), "after": str(a.after), "seeds": seeds, "lab": a.lab or bool(tour),
                      "tour": tour, "force_model": model,
                      "table": _table(before, after, sources, TOUR_METRICS if tour else METRICS)},
                     indent=1))


if __name__ == "__main__":
    main()
