"""Before/after of the push flight, flight by flight: two live processes, flights paired.

``ab.py`` alternates whole bench processes (a fixture build and three flights each), and on
a shared host the speed drifts by a third within a minute, so a change of a few per cent
drowns. Here one process per source tree builds the bench's fixtures once (the 300-press
kNN, or ``--force-model``) and flies the bench's push once to warm up; then the driver asks
them for one flight at a time, alternately (which tree goes first alternates too), so each
pair of flights sees nearly the same load. Both processes are pinned to the same CPU
(``--cpu``, default the last one this process may use), one thread each.

Prints one JSON object: per tree every flight's wall and CPU seconds and their medians, and
per pair the ratio before / after of both, with the median ratio, its spread (min, max) and
the count of pairs in which the change was faster::

    python benchmarks/ab_paired.py --base /tmp/base/src [--pairs 12] [--lab] [--seed 0]
        [--texture onnx_int8 [--after-batch 4]] [--base-python OTHER/bin/python]

``--texture KIND`` flies the bench's CNN push instead (``push_texture`` / ``push_texture_int8``:
the untrained ResNet18 at 120 x 160 that each tree's fixtures export and quantise themselves,
synchronous, on every frame); ``--after-batch N`` sets ``onboard.texture.batch`` on the after
side only (a baseline tree may not have it). ``--base-python`` runs the before side on another
interpreter (a venv's ``bin/python`` with the project's packages; the tree still comes from
``--base``): with ``--base`` this checkout's src it compares interpreters alone.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent / "src"

# One tree's flights: the fixtures and a warm-up, then one push per line read ("fly"); each
# answered with one JSON line (wall and CPU seconds, sim seconds). Progress goes to stderr.
_WORKER = """
import json, sys, time
from aerotact.app.bench import Fixtures
from aerotact.config import build_config
from aerotact.sim import fly
from aerotact.sim.realism import EXPERIMENT_LAYER
a = json.loads(sys.argv[1])
fx = Fixtures(force_model=a["force_model"], progress=lambda m: sys.stderr.write(m + "\\n"))
est = fx.push_estimator
ob = {"force_source": "fused"}
if a["texture"]:
    ob["texture"] = {"model": str(fx.texture_models((120, 160))[a["texture"]]), "threaded": False,
                     **({"batch": a["batch"]} if a["batch"] != 1 else {})}
cfg = build_config(*([EXPERIMENT_LAYER] if a["lab"] else []), {"onboard": ob, "sim": {"seed": a["seed"]}})
fly("push", cfg, estimator=est)
print(json.dumps({"ready": True}), flush=True)
for line in sys.stdin:
    if line.strip() != "fly":
        break
    c0 = time.process_time()
    r = fly("push", cfg, estimator=est)
    cpu = time.process_time() - c0
    print(json.dumps({"wall_s": r.wall_s, "cpu_s": cpu, "sim_s": float(r.data["t"][-1])}), flush=True)
fx.close()
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, type=Path, help="Baseline source folder (holds aerotact/).")
    ap.add_argument("--after", type=Path, default=HERE,
                    help="Tree measured as 'after' (default: this checkout's src).")
    ap.add_argument("--pairs", type=int, default=12, help="Flights of each tree (paired).")
    ap.add_argument("--lab", action="store_true", help="The lab plant (sim.realism.EXPERIMENT_LAYER).")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--force-model", default=None, help="Passed to both sides (skips fitting the kNN).")
    ap.add_argument("--cpu", type=int, default=None, help="CPU both processes run on (default: the last allowed).")
    ap.add_argument("--texture", choices=("onnx", "onnx_int8"), default=None,
                    help="Fly the CNN push with this texture network (both sides, synchronous).")
    ap.add_argument("--after-batch", type=int, default=1, help="onboard.texture.batch on the after side (--texture).")
    ap.add_argument("--base-python", default=sys.executable,
                    help="Interpreter of the before side (default: this one, which runs the after side).")
    a = ap.parse_args()
    if a.pairs < 1:
        raise SystemExit(f"--pairs {a.pairs} must be at least 1")
    if a.after_batch < 1 or (a.after_batch != 1 and a.texture is None):
        raise SystemExit(f"--after-batch {a.after_batch} must be at least 1, and needs --texture")
    trees = {"before": a.base.resolve(), "after": a.after.resolve()}
    for name, tree in trees.items():
        if not (tree / "aerotact").is_dir():
            flag = "--base" if name == "before" else "--after"
            raise SystemExit(f"{flag} {str(tree)!r} has no aerotact/ package folder")
    allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    cpu = a.cpu if a.cpu is not None else (allowed[-1] if allowed else None)
    if cpu is not None and allowed and cpu not in allowed:
        raise SystemExit(f"--cpu {cpu} is not one this process may use ({allowed})")
    pythons = {"before": a.base_python, "after": sys.executable}
    if not (os.path.isfile(a.base_python) and os.access(a.base_python, os.X_OK)):
        raise SystemExit(f"--base-python {a.base_python!r} is not an executable file")
    procs = {}
    for name, tree in trees.items():
        args = json.dumps({"force_model": a.force_model, "lab": a.lab, "seed": a.seed, "texture": a.texture,
                           "batch": a.after_batch if name == "after" else 1})
        env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
        pre = (lambda c=cpu: os.sched_setaffinity(0, {c})) if cpu is not None else None
        procs[name] = subprocess.Popen([pythons[name], "-c", _WORKER, args], env=env, stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, text=True, preexec_fn=pre)
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    try:
        for name, p in procs.items():
            sys.stderr.write(f"[ab_paired] {name}: fixtures and warm-up\n")
            if json.loads(p.stdout.readline() or "{}").get("ready") is not True:
                raise SystemExit(f"the {name} process did not start (its tree: {trees[name]})")
        for i in range(a.pairs):
            order = ("before", "after") if i % 2 == 0 else ("after", "before")
            for name in order:
                p = procs[name]
                p.stdin.write("fly\n")
                p.stdin.flush()
                line = p.stdout.readline()
                if not line:
                    raise SystemExit(f"the {name} process stopped at flight {i + 1}")
                runs[name].append(json.loads(line))
            b, f = runs["before"][-1], runs["after"][-1]
            sys.stderr.write(f"[ab_paired] pair {i + 1}/{a.pairs}: before {b['wall_s']:.2f} s, "
                             f"after {f['wall_s']:.2f} s\n")
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.stdin.close()
                p.wait(60)
    out = {"base": str(trees["before"]), "after": str(trees["after"]), "pythons": pythons, "pairs": a.pairs, "cpu": cpu,
           "plant": "lab" if a.lab else "ideal", "seed": a.seed, "texture": a.texture, "after_batch": a.after_batch,
           "sim_s": runs["after"][0]["sim_s"]}
    for key in ("wall_s", "cpu_s"):
        b = [r[key] for r in runs["before"]]
        f = [r[key] for r in runs["after"]]
        ratio = [x / y for x, y in zip(b, f)]
        out[key] = {"before": b, "after": f, "before_median": statistics.median(b),
                    "after_median": statistics.median(f), "ratio_before_over_after": ratio,
                    "ratio_median": statistics.median(ratio), "ratio_min_max": [min(ratio), max(ratio)],
                    "pairs_after_faster": sum(r > 1 for r in ratio)}
    sim = out["sim_s"]
    out["real_time_factor_median"] = {"before": sim / out["wall_s"]["before_median"],
                                      "after": sim / out["wall_s"]["after_median"]}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
