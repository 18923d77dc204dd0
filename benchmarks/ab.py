"""Before/after: the same bench groups on two source trees, interleaved, in one run.

Each round runs the harness (``aerotact.app.bench.run_bench``, as ``aerotact bench --only GROUPS``) once on the baseline tree and once
on this checkout (alternating which goes first), each in a fresh process, and reports per
entry the median over rounds of both and their ratio (before / after). Interleaving keeps a
burst of load on this shared machine from landing on one side only.

The baseline is a plain source tree, e.g. the last commit before a change::

    mkdir -p /tmp/base && git archive HEAD~1 src | tar -x -C /tmp/base
    python benchmarks/ab.py --base /tmp/base/src --only render push --rounds 3

The harness itself (``src/aerotact/app/bench``) is copied from this checkout into the baseline
tree when that has none, so both sides are measured by the same code. Prints one JSON
object on stdout; progress on stderr. Per entry: the median of each side, their ratio, and
the spread (every round's value, min and max), so that the load's noise can be read beside
the change. ``--nice N`` runs both sides at that niceness (a shared machine).
``--base-python`` runs the baseline on another interpreter (a venv's ``bin/python`` with the
project's packages), e.g. the one ``.venv`` had before it was rebuilt.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent / "src"
# The harness and the run metadata it records, as paths under aerotact/: copied into a tree
# that lacks them.
_HARNESS = ("app/__init__.py", "app/bench", "metadata.py")


# Runs the harness without the CLI (a baseline's cli.py may not have the bench verb).
_RUNNER = """
import json, sys
from aerotact.app.bench import run_bench
a = json.loads(sys.argv[1])
res = run_bench(a["only"], repeat=a["repeat"], force_model=a.get("force_model"))
print(json.dumps(res, default=float))
"""


def _run(src: Path, args: dict, nice: int = 0, python: str = sys.executable) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1")
    cmd = [python, "-c", _RUNNER, json.dumps(args)]
    pre = (lambda: os.nice(nice)) if nice else None
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False, preexec_fn=pre)
    if out.returncode != 0:
        raise SystemExit(f"bench failed on {src}:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout)


def _entries(res: dict) -> dict[str, float]:
    e = {f"stages.{k}.median_ms": v["median_ms"] for k, v in res["stages"].items()}
    e.update({f"stages.{k}.cpu_median_ms": v["cpu_median_ms"] for k, v in res["stages"].items()
              if "cpu_median_ms" in v})
    for k, v in res["flights"].items():
        for fld in ("real_time_factor", "wall_s", "real_time_factor_cpu", "cpu_s"):
            if fld in v:
                e[f"flights.{k}.{fld}"] = v[fld]
    return e


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, type=Path, help="Baseline source folder (holds aerotact/).")
    ap.add_argument("--after", type=Path, default=HERE,
                    help="Tree measured as 'after' (default: this checkout's src).")
    ap.add_argument("--only", nargs="+", required=True, help="Bench groups.")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=10, help="Samples per stage within a run.")
    ap.add_argument("--force-model", default=None, help="Passed to both sides (skips fitting).")
    ap.add_argument("--nice", type=int, default=0, help="Niceness of both sides' processes (0: as this one).")
    ap.add_argument("--copy-harness", action="store_true",
                    help="Replace the baseline tree's harness by this checkout's (the baseline must be a "
                         "throwaway copy, e.g. from git archive): both sides then report the same fields.")
    ap.add_argument("--base-python", default=sys.executable,
                    help="Interpreter of the baseline (default: this one, which runs the after side).")
    a = ap.parse_args()
    if not (os.path.isfile(a.base_python) and os.access(a.base_python, os.X_OK)):
        raise SystemExit(f"--base-python {a.base_python!r} is not an executable file")
    pythons = {"before": a.base_python, "after": sys.executable}
    base, after = a.base.resolve(), a.after.resolve()
    for tree in (base, after):
        if not (tree / "aerotact").is_dir():
            raise SystemExit(f"{str(tree)!r} has no aerotact/ package folder")
        for rel in _HARNESS:
            src, dst = HERE / "aerotact" / rel, tree / "aerotact" / rel
            if tree == base and a.copy_harness and dst.exists() and src.resolve() != dst.resolve():
                (shutil.rmtree if dst.is_dir() else os.remove)(dst)
            if not dst.exists():
                dst.parent.mkdir(parents=True, exist_ok=True)
                (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst)
    args = {"only": a.only, "repeat": a.repeat, "force_model": a.force_model}
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    for r in range(a.rounds):
        order = [("before", base), ("after", after)] if r % 2 == 0 else [("after", after), ("before", base)]
        for name, src in order:
            sys.stderr.write(f"[ab] round {r + 1}/{a.rounds}: {name}\n")
            runs[name].append(_entries(_run(src, args, a.nice, pythons[name])))
    keys = [k for k in runs["after"][0] if k in runs["before"][0]]
    out = {}
    for k in keys:
        bs, fs = [x[k] for x in runs["before"]], [x[k] for x in runs["after"]]
        b, f = statistics.median(bs), statistics.median(fs)
        out[k] = {"before": b, "after": f, "before_over_after": b / f if f else None,
                  "before_runs": bs, "after_runs": fs, "before_min_max": [min(bs), max(bs)],
                  "after_min_max": [min(fs), max(fs)]}
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    print(json.dumps({"base": str(base), "after": str(after), "pythons": pythons, "rounds": a.rounds, "groups": a.only,
                      "repeat": a.repeat, "nice": a.nice, "loadavg_end": load, "entries": out}, indent=2))


if __name__ == "__main__":
    main()
