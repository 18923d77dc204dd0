"""Flight metrics, computed from the recorded truth and reference.

- ``pos_rmse_m``: RMS of ``|p - p_ref|`` after the first ``SETTLE_S`` seconds.
- ``att_rmse_deg``: RMS of the geodesic angle between ``R`` and ``R_ref``, same window.
- ``max_pos_err_m``: largest ``|p - p_ref|`` in that window.
- ``real_time_factor``: simulated time / wall time of the loop (physics + control + sensors
  + recorder; model building excluded).
- ``saturated_fraction``: share of controller ticks whose allocation saturated.
Step scenarios add ``settling_time_s`` (after the step, the last time the error to the final
target exceeds ``STEP_BAND_M``) and ``overshoot_pct`` (largest excursion past the target along
the step, as a percentage of the step size). ``pitch_hold`` adds the errors while holding (the
last 5 s, once the reference has reached its pitch).
- ``ended_before_window``: the flight ended before the window its metrics cover began (within
  the first ``SETTLE_S``, before the step, before the hold): those metrics are NaN, and this
  says why.
Contact missions: :func:`push_metrics`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["flight_metrics", "push_metrics", "SETTLE_S", "STEP_BAND_M"]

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
    ended = not w.any()
    if scenario.step:
        out.update(step_metrics(t, data["p"], scenario.step))
        ended = ended or not math.isfinite(out["settling_time_s"])
    if scenario.name == "pitch_hold":
        # the last 5 s, once the reference holds its final pitch (well after it, in a 12 s flight)
        held = np.abs(data["rpy_ref"][:, 1] - data["rpy_ref"][-1, 1]) < 1e-9
        hold = (t >= t[-1] - 5.0) & held & w
        if hold.any():
            pitch_err = np.degrees(np.abs(data["rpy"][hold, 1] - data["rpy_ref"][hold, 1]))
            out["hold_pitch_deg"] = float(np.degrees(np.mean(data["rpy"][hold, 1])))
            out["hold_max_pos_err_m"] = float(err[hold].max())
            out["hold_max_pitch_err_deg"] = float(pitch_err.max())
        else:
            out.update(hold_pitch_deg=math.nan, hold_max_pos_err_m=math.nan, hold_max_pitch_err_deg=math.nan)
            ended = True
    out["ended_before_window"] = bool(ended)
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


def push_metrics(data: dict, F_ref: float, force_source: str, info: dict) -> dict:
    """Force and position tracking during force control (definitions in docs/force_control.md)
    of a contact mission's record ``data`` against the reference ``F_ref`` [N], with the
    stack's account ``info`` (force-control start and end, abort, wall normal).

    - ``force_rmse_n``: RMS of (true push - F_ref) from 1 s after engagement to the end of
      force control; ``force_rmse_meas_n`` the same against the source's own measurement.
    - ``force_overshoot_n``: largest excursion of the true push above F_ref from engagement to
      the end of force control; ``force_undershoot_n``: largest excursion below F_ref from 1 s
      after engagement (the push starts below F_ref and ramps up: that rise is not undershoot).
      ``force_overshoot_meas_n`` / ``force_undershoot_meas_n``: the same of the source's own
      measurement. The ``_meas`` metrics are what the paper could measure: its real flights
      had no ground truth, so its Table II is against the sensors' readings.
    - ``pos_rmse_mm`` / ``pos_std_mm``: position error in the wall plane (the motion-controlled
      directions) during force control: RMS of its norm, and the square root of the summed
      variances of its two components.
    - ``contact_time_s``: time the tip touched the wall during force control.
    - ``ended_before_contact``: the flight ended (its duration, an abort or a crash) before
      force control began: the force and position metrics are NaN, and this says why;
      ``ended_during_force``: it ended while force control ran (its duration, not an abort),
      so the metrics cover less than ``onboard.mission.force_time_s``; ``flight_end_s`` the
      last recorded time [s].
    """
    t = data["t"]
    t0, t1 = info["t_force_start"], info["t_force_end"]
    aborted = bool(info["abort_reason"])
    out = {"force_source": force_source, "aborted": aborted, "abort_reason": info["abort_reason"],
           "ended_before_contact": not math.isfinite(t0),
           "ended_during_force": math.isfinite(t0) and not math.isfinite(t1) and not aborted,
           "flight_end_s": float(t[-1]) if len(t) else 0.0}
    if not math.isfinite(t1):
        t1 = t[-1]
    if not math.isfinite(t0):
        out.update({k: math.nan for k in ("force_rmse_n", "force_rmse_meas_n", "force_overshoot_n",
                                          "force_undershoot_n", "force_overshoot_meas_n",
                                          "force_undershoot_meas_n", "pos_rmse_mm", "pos_std_mm")})
        out["contact_time_s"] = 0.0
        return out
    w = (t >= t0 + 1.0) & (t <= t1)
    w_all = (t >= t0) & (t <= t1)
    wall_n = np.asarray(info.get("n_W", [1.0, 0.0, 0.0]))
    e = data["push_true"][w] - F_ref
    e_all = data["push_true"][w_all] - F_ref
    em = data["push_used"][w] - F_ref
    em_all = data["push_used"][w_all] - F_ref
    err = data["p"][w] - data["p_ref"][w]
    err_plane = err - np.outer(err @ wall_n, wall_n)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    in_force = (t >= t0) & (t <= t1)
    out.update({
        "force_rmse_n": float(np.sqrt(np.mean(e * e))) if e.size else math.nan,
        "force_rmse_meas_n": float(np.sqrt(np.nanmean(em * em))) if em.size else math.nan,
        "force_overshoot_n": float(max(0.0, e_all.max())) if e_all.size else math.nan,
        "force_undershoot_n": float(max(0.0, -e.min())) if e.size else math.nan,
        "force_overshoot_meas_n": float(max(0.0, np.nanmax(em_all))) if np.any(np.isfinite(em_all)) else math.nan,
        "force_undershoot_meas_n": float(max(0.0, -np.nanmin(em))) if np.any(np.isfinite(em)) else math.nan,
        "pos_rmse_mm": 1e3 * float(np.sqrt(np.mean(np.sum(err_plane**2, axis=1)))) if e.size else math.nan,
        "pos_std_mm": 1e3 * float(np.sqrt(np.sum(np.var(err_plane, axis=0)))) if e.size else math.nan,
        "contact_time_s": float(np.sum(data["push_true"][in_force] > 0) * dt),
    })
    return out
