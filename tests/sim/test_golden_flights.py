"""The flights give the numbers they gave before the onboard stack was lifted out of the loop.

``golden/push_flights.json`` was written by the pre-refactor flight loop (``sim/push.py``,
commit 4a1fd4d) for these short flights with this small kNN; the stack, the plant and the
one scheduler must reproduce it (to the last bits: the tolerance only allows for a different
CPU's rounding). The reference flights (hover, waypoints) changed once, on purpose: the IMU
now gives a sample at t = 0 for every flight, as it did for push flights, which shifts their
IMU noise by one sample; ``golden/reference_flights.json`` holds their numbers since
(docs/architecture.md shows the statistics over 10 seeds before and after). The push flights
approach at one speed all the way (``touch_zone_m: 0``), as the old loop did; the default slow
touch leg is tested in tests/control/test_mission.py and tests/sim/test_fault_flights.py.

The push flights' numbers were written again by ``golden_flights.py`` for the speed issue's
rounding-level changes (issue 18: compiled Kalman update and gel passes, the relief sampled on
the contact's box, one LK pyramid level); docs/performance.md shows the push flights'
statistics over 10 seeds before and after.
"""

import json
import os

import pytest

from aerotact.config import build_config
from aerotact.sim import fly

from .golden_flights import (
    GOLDEN,
    REFERENCE,
    push_configs,
    push_summary,
    reference_summary,
    regenerate,
)


@pytest.fixture(scope="module", autouse=True)
def _regenerate(knn):
    """``AEROTACT_REGEN_GOLDEN=1``: write the golden numbers from this code first (golden_flights.py)."""
    if os.environ.get("AEROTACT_REGEN_GOLDEN") == "1":
        regenerate(knn)


def _same(got: dict, want: dict, name: str) -> None:
    assert got.keys() == want.keys()
    for k, w in want.items():
        assert got[k] == pytest.approx(w, rel=1e-9, abs=1e-12), f"{name}: {k} is {got[k]!r}, was {w!r}"


@pytest.mark.parametrize("name,layer", list(push_configs()), ids=[n for n, _ in push_configs()])
def test_push_flights_give_the_numbers_of_the_old_loop(knn, name, layer):
    want = json.loads((GOLDEN / "push_flights.json").read_text())[name]
    _same(push_summary(fly("push", build_config(layer), estimator=knn)), want, name)


def test_reference_flights_give_their_recorded_numbers():
    want = json.loads((GOLDEN / "reference_flights.json").read_text())
    for name in REFERENCE:
        _same(reference_summary(name), want[name], name)
