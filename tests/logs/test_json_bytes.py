"""The force and mode messages are the bytes ``json.dumps`` writes for their fields.

The writer formats them itself (five force messages and a mode a record tick); a reader of
the MCAP must see the same text as from the json module: its float repr, null for NaN,
its escapes."""

from __future__ import annotations

import json
import math

import numpy as np
from mcap.reader import make_reader

from aerotact.control.mission import Phase
from aerotact.logs import FlightLog

_VALUES = [0.0, -0.0, 1.0, -2.5, 0.1 + 0.2, 1e-300, 5e-324, 1.7976931348623157e308, -123456789.123456789,
           1e16, 1.0 / 3.0, math.nan, math.inf, -math.inf, np.float64(4.25), np.float32(0.1)]


def _messages(path):
    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(log_time_order=False)]


def _num(x):
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def test_force_and_mode_bytes_are_json_dumps(tmp_path):
    path = tmp_path / "j.mcap"
    want: list[tuple[str, int, bytes]] = []
    rng = np.random.default_rng(3)
    with FlightLog(path) as log:
        for k in range(60):
            t = 0.01 * k + (1e-7 if k % 7 == 0 else 0.0)
            ns = int(round(t * 1e9))
            vec = np.array([_VALUES[(k + i) % len(_VALUES)] for i in range(3)], dtype=float)
            if k % 5 == 0:
                vec = rng.normal(size=3) * 10.0 ** rng.integers(-8, 8)
            push = _VALUES[(2 * k) % len(_VALUES)]
            truth = float(rng.normal()) if k % 3 else _VALUES[k % len(_VALUES)]
            log.forces(t, ft=(vec, push), tactile=(None, push), truth=truth, used=vec)
            for topic, F, p in (("/force/ft", vec, push), ("/force/tactile", None, push),
                                ("/force/true", None, truth), ("/force/used", vec, None)):
                x, y, z = (None, None, None) if F is None else (_num(F[0]), _num(F[1]), _num(F[2]))
                want.append((topic, ns, json.dumps({"t": ns * 1e-9, "x": x, "y": y, "z": z,
                                                    "push": _num(p)}).encode()))
            phase = list(Phase)[k % len(Phase)] if k % 4 else "custom \u00e9 \"q\"\n"
            reason = ["", "supervisor: F/T reads NaN", "t\u00fcr \\ / \t \u2603"][k % 3]
            lam = [0.0, 1.0, 0.5, math.nan][k % 4]
            log.mode(t, phase, lam, bool(k % 2), reason)
            name = getattr(phase, "name", None)
            pid = int(phase) if name is not None else -1
            want.append(("/controller/mode", ns, json.dumps({
                "t": ns * 1e-9, "phase": name if name is not None else str(phase), "phase_id": pid,
                "lam": float(lam), "in_contact": bool(k % 2), "abort_reason": reason}).encode()))
    got = [m for m in _messages(path) if m[0].startswith("/force/") or m[0] == "/controller/mode"]
    assert sorted(got) == sorted(want)
    assert len(got) == 60 * 5
