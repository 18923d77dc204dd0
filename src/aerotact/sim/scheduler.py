"""The one multirate scheduler: every flight (hover, waypoints, step, pitch_hold, push, the
texture tour) is a plant and an onboard stack stepped on the physics tick.

Per physics tick ``k`` (``t = k dt``):

1. the plant's messages that have become available (each sensor at its rate and latency)
   go to the stack (``stack.receive``);
2. at a controller tick (every ``physics_hz / onboard.rate_hz`` ticks) the stack steps and
   its command goes to the plant (``plant.apply``); the crash monitor compares the true
   position with the stack's reference;
3. at a record tick the recorder takes the plant's truth beside the stack's telemetry;
4. the flight stops when it has crashed, when a mission is done (without a set duration), or
   at the duration; else the plant applies this tick's thrusts and steps the physics.

:func:`fly` builds the plant and the stack for a registered scenario and runs them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aerotact.config import Config
from aerotact.onboard.build import build_stack
from aerotact.sim.metrics import flight_metrics, push_metrics
from aerotact.sim.plant import Plant, SimPlant
from aerotact.sim.recorder import FlightRecorder
from aerotact.sim.scenarios import Scenario, check_flight, get_scenario

__all__ = ["FlightResult", "fly", "run_flight"]


@dataclass
class FlightResult:
    """Outcome of one flight.

    Attributes
    ----------
    scenario : str
    config : Config
        What it flew with (``config.sim.seed`` its seed).
    seed : int
    data : dict of str -> ndarray
        Recorded channels at the record rate (``sim.recorder.MOTION_FIELDS``, and
        ``CONTACT_FIELDS`` for contact missions), ``t`` first.
    metrics : dict
        Reference flights: ``scenario, pos_rmse_m, att_rmse_deg, max_pos_err_m,
        real_time_factor, saturated_fraction, duration_s, crashed`` (+ ``crash_reason``) and
        scenario-specific extras; contact missions: ``sim.metrics.push_metrics`` plus
        ``real_time_factor``, ``crashed``.
    mission : dict
        The stack's account of a contact mission (phases, contacts, abort, counters; the
        plant's ``frames_dropped``); empty for reference flights.
    wall_s : float
        Wall time of the loop (plant, stack, recorder) [s].
    frames : dict
        Per tactile frame (contact missions, at 30 Hz less drops): ``t`` capture time [s],
        ``truth_texture`` (class id), ``truth_contact`` (0/1), ``truth_push_n`` (true normal
        force on the gel [N]), ``force_S`` (3, the stack's estimate, sensor frame [N]) and with
        a texture model ``probs`` (C,), ``belief`` (C,), ``label`` (class id), ``rec_contact``.
    """

    scenario: str
    config: Config
    seed: int
    data: dict
    metrics: dict
    mission: dict
    wall_s: float
    frames: dict = field(default_factory=dict)

    @property
    def force_source(self) -> str:
        return self.config.onboard.force_source


def fly(
    scenario: str,
    config: Config | None = None,
    *,
    estimator=None,
    texture=None,
    log=None,
    progress: Callable[[float, float], None] | None = None,
    snapshot_every: int = 0,
) -> FlightResult:
    """Fly a registered scenario (``aerotact.sim.SCENARIOS``) in closed loop.

    Runs single-threaded: the small per-tick linear algebra is slower, not faster, with BLAS
    threads on a loaded machine.

    Parameters
    ----------
    scenario : str
    config : Config, optional
        Seed ``config.sim.seed``, duration ``config.sim.duration_s`` (None: the scenario's;
        a contact mission flies until it is done). Build a scenario's config with
        ``sim.scenarios.scenario_config`` (the texture tour plans its contacts there).
    estimator : ForceEstimator, optional
        The tactile force model, instead of loading ``onboard.tactile.force_model``.
    texture : TextureRecognizer, optional
        The texture recogniser, instead of loading ``onboard.texture.model`` (reset first).
    log : aerotact.logs.FlightLog, optional
        Write the flight to this log (MCAP file and/or live view) as it runs.
    progress : callable (t_sim, t_total), optional
        Called about once per simulated second.
    snapshot_every : int
        Keep every n-th tactile frame (JPEG) with its tracked markers in
        ``FlightResult.frames["snapshots"]`` (0: none), for figures.
    """
    if snapshot_every < 0:
        raise ValueError(f"snapshot_every={snapshot_every} must be >= 0")
    from threadpoolctl import threadpool_limits

    from aerotact.threads import opencv_threads

    cfg = config or Config()
    sc = get_scenario(scenario)
    T = check_flight(sc, cfg)  # before anything is built: a flight that would mean nothing is refused
    # the loop is single-threaded: BLAS, OpenMP and OpenCV on the calling thread
    with threadpool_limits(1), opencv_threads(1):
        p0, R0 = _start(sc, cfg)
        plant = SimPlant(cfg, cfg.sim.seed, p0, R0, airborne=sc.airborne, contact_sensors=sc.contact)
        reference = None if sc.contact else sc.reference(cfg, p0)
        stack = build_stack(cfg, plant.start(), reference=reference, estimator=estimator, texture=texture)
        classes = getattr(stack.tactile.recognizer, "classes", None) if stack.tactile is not None else None
        rec = FlightRecorder(int(round(T * plant.clock.physics_hz)) // plant.clock.divisor(cfg.sim.record_hz, "recorder") + 1,
                             sc.contact, log, snapshot_every, classes)
        return run_flight(sc, cfg, plant, stack, rec, T, stop_when_done=cfg.sim.duration_s is None,
                          progress=progress)


def _start(sc: Scenario, cfg: Config):
    from aerotact.vehicle.params import VehicleModel

    p0 = np.asarray(sc.start(cfg, VehicleModel.from_config(cfg.vehicle)), dtype=float)
    # a contact mission starts level on the floor; the world is built without an attitude then
    return p0, (None if sc.contact else sc.start_R())


def run_flight(sc: Scenario, cfg: Config, plant: Plant, stack, rec: FlightRecorder, duration_s: float,
               stop_when_done: bool = True, progress: Callable[[float, float], None] | None = None) -> FlightResult:
    """Step ``plant`` and ``stack`` for ``duration_s`` [s] (see module docstring)."""
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ValueError(f"duration_s must be a positive finite number, got {duration_s!r}")
    clock = plant.clock
    cdiv = plant.command_divisor
    rdiv = clock.divisor(cfg.sim.record_hz, "recorder")
    dt = clock.dt
    n_ticks = int(round(duration_s * clock.physics_hz))
    crash_err, crash_tilt = cfg.sim.crash_pos_err_m, cfg.sim.crash_tilt_deg
    crash_reason = ""
    done = False
    n_sat = n_ctrl = 0
    tel = None
    report_every = clock.physics_hz
    t_wall0 = time.perf_counter()
    try:
        for k in range(n_ticks):
            t = k * dt
            for msg in plant.sense(k, t):
                stack.receive(msg)
            if k % cdiv == 0:
                plant.apply(stack.step(t))
                tel = stack.telemetry
                if tel.frames:
                    rec.tactile(tel.frames, plant)
                n_ctrl += 1
                n_sat += tel.saturated
                crash_reason = plant.crash(tel.setpoint.p, crash_err, crash_tilt)
                done = done or stack.done
            if k % rdiv == 0:
                rec.record(t, plant.truth(), tel)
            if crash_reason or (done and stop_when_done):
                break
            plant.advance()
            if progress is not None and k % report_every == 0:
                progress(t, duration_s)
    except BaseException:
        stack.abandon()  # the texture recogniser's thread stops; the flight's own error is raised
        raise
    for tex in stack.finish():  # the last frames' texture estimates (a threaded or batched recogniser)
        rec.texture(tex)
    wall = time.perf_counter() - t_wall0
    data = rec.rec.arrays()
    sim_s = plant.time
    info = stack.report()
    if sc.contact:
        info["frames_dropped"] = plant.frames_dropped
        faults = getattr(plant, "faults", None)  # a simulated plant's (sim.faults)
        if faults:
            info["faults"] = faults.windows()
        ob = cfg.onboard
        metrics = push_metrics(data, ob.force.F_ref_n, ob.force_source, info)
        metrics["real_time_factor"] = sim_s / wall if wall > 0 else math.inf
    else:
        metrics = flight_metrics(sc, data, sim_s=sim_s, wall_s=wall, saturated_fraction=n_sat / max(n_ctrl, 1))
        metrics["duration_s"] = round(duration_s, 6)
    metrics["crashed"] = bool(crash_reason)
    if crash_reason:
        metrics["crash_reason"] = crash_reason
    return FlightResult(sc.name, cfg, cfg.sim.seed, data, metrics, info, wall, rec.frames.arrays())


def save_flight(result: FlightResult, out: str | Path) -> list[Path]:
    """Write a flight's ``timeseries.npz``, ``metrics.json`` and ``config.yaml`` into ``out``."""
    import json

    from aerotact.config import save_config
    from aerotact.jsonable import jsonable

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "timeseries.npz", out / "metrics.json", out / "config.yaml"]
    np.savez_compressed(paths[0], **result.data)
    body = {**result.metrics, **({"mission": result.mission} if result.mission else {})}
    paths[1].write_text(json.dumps(jsonable(body), indent=2) + "\n")
    save_config(result.config, paths[2])
    return paths
