"""Where numba does not load (a Python it does not support yet, a broken LLVM), every compiled
pass falls back to its NumPy/OpenCV path (``aerotact.jit``). Each pass is compared with its
fallback on its own (tests/app/bench/test_equivalence.py and the packages' tests); this flies
whole pushes with numba made unimportable, in a process of its own, so that a fallback that
is missing, broken or wired to the wrong arguments fails here rather than on a user's machine.

The flights are the short fused push of the golden flights on the ideal plant (it must give
the golden numbers, to the golden test's tolerance) and the same push on the lab plant (it must
give the numbers of the compiled flight in this process, to the same tolerance): the compiled
passes differ from their fallbacks at the rounding level only.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from aerotact.config import build_config
from aerotact.sim import fly
from aerotact.sim.realism import EXPERIMENT_LAYER

from .golden_flights import GOLDEN, SHORT, push_configs, push_summary

LAB = {"onboard": {"force_source": "fused", "mission": SHORT}, "sim": {"seed": 3}}

# In the child: numba unimportable before anything of aerotact loads; the golden kNN; both flights.
_CHILD = """
import json, sys
sys.modules["numba"] = None  # `import numba` raises ImportError, as where it cannot load
sys.path.insert(0, {tests!r})
from aerotact import jit
from aerotact.perception.markers import lk
from aerotact.config import build_config
from aerotact.sim import fly
from aerotact.sim.realism import EXPERIMENT_LAYER
from sim.golden_flights import golden_knn, push_configs, push_summary
knn = golden_knn()
ideal = dict(push_configs())["push_fused_seed5"]
out = {{"jit": jit.AVAILABLE, "lk": lk.AVAILABLE,
        "ideal": push_summary(fly("push", build_config(ideal), estimator=knn)),
        "lab": push_summary(fly("push", build_config(EXPERIMENT_LAYER, json.loads({lab!r})), estimator=knn))}}
print(json.dumps(out))
"""


def _same(got: dict, want: dict, name: str) -> None:
    assert got.keys() == want.keys()
    for k, w in want.items():
        assert got[k] == pytest.approx(w, rel=1e-9, abs=1e-12), f"{name} without numba: {k} is {got[k]!r}, was {w!r}"


def test_pushes_fly_the_same_without_numba(knn):
    tests = str(Path(__file__).resolve().parents[1])
    code = _CHILD.format(tests=tests, lab=json.dumps(LAB))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["jit"] is False and out["lk"] is False  # the fallbacks flew, not the compiled passes
    golden = json.loads((GOLDEN / "push_flights.json").read_text())["push_fused_seed5"]
    _same(out["ideal"], golden, "push_fused_seed5")
    assert dict(push_configs())["push_fused_seed5"]["onboard"]["force_source"] == "fused"
    compiled = push_summary(fly("push", build_config(EXPERIMENT_LAYER, LAB), estimator=knn))
    assert compiled["contacts"] == 1 and not compiled["aborted"]
    _same(out["lab"], compiled, "the lab push")
