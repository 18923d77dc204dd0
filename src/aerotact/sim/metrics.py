"""Flight metrics, computed from the recorded truth and reference.

- ``pos_rmse_m``: RMS of ``|p - p_ref|`` after the first ``SETTLE_S`` seconds.
- ``att_rmse_deg``: RMS of the geodesic angle between ``R`` and ``R_ref``, same window.
- ``max_pos_err_m``: largest ``|p - p_ref|`` in that window.
- ``real_time_factor``: simulated time / wall time of the loop (physics + control + sensors
  + recorder; model building excluded).
- ``saturated_fraction``: share of controller ticks whose allocation saturated.
Step scenarios add ``settling_time_s`` (after the step, the last time the error to the final
target exceeds ``STEP_BAND_M``) and ``overshoot_pct`` (largest excursion past the target along
the step, as a percentage of the step size). ``pitch_hold`` adds the errors while holding.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["flight_metrics", "SETTLE_S", "STEP_BAND_M"]

SETTLE_S = 2.0
STEP_BAND_M = 0.02


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def flight_metrics(scenario, data: dict, sim_s: float, wall_s: float, saturated_fraction: float) -> dict:
    t = data["t"]
    err = np.linalg.norm(data["p"] - data["p_ref"], axis=1)
    att = np.degrees(data["att_err"])
    w = t >= SETTLE_S
    out = {
        "scenario": scenario.name,
        "pos_rmse_m": _rms(err[w]),
        "att_rmse_deg": _rms(att[w]),
        "max_pos_err_m": float(err[w].max()) if w.any() else float("nan"),
        "real_time_factor": sim_s / wall_s if wall_s > 0 else float("inf"),
        "saturated_fraction": float(saturated_fraction),
    }
    if scenario.step:
        out.update(step_metrics(t, data["p"], scenario.step))
    if scenario.name == "pitch_hold":
        hold = t >= t[-1] - 5.0  # the last 5 s, well after the 15 deg pitch is reached
        pitch_err = np.degrees(np.abs(data["rpy"][hold, 1] - data["rpy_ref"][hold, 1]))
        out["hold_pitch_deg"] = float(np.degrees(np.mean(data["rpy"][hold, 1])))
        out["hold_max_pos_err_m"] = float(err[hold].max())
        out["hold_max_pitch_err_deg"] = float(pitch_err.max())
    return out


def step_metrics(t: np.ndarray, p: np.ndarray, step: dict) -> dict:
    """Settling time [s] into a +-``STEP_BAND_M`` band and overshoot [%] of a setpoint step."""
    t0, ax, size = step["t_s"], step["axis"], step["size_m"]
    i0 = int(np.searchsorted(t, t0))
    if i0 >= len(t) - 1:
        return {"settling_time_s": float("nan"), "overshoot_pct": float("nan")}
    start = p[i0, ax]
    target = start + size
    x = p[i0:, ax]
    tt = t[i0:]
    outside = np.abs(x - target) > STEP_BAND_M
    if outside[-1]:
        settle = math.inf
    else:
        last = np.nonzero(outside)[0]
        settle = float(tt[last[-1] + 1] - t0) if last.size else 0.0
    overshoot = max(0.0, float(np.max((x - target) * math.copysign(1.0, size)))) / abs(size) * 100
    return {"settling_time_s": settle, "overshoot_pct": overshoot}
