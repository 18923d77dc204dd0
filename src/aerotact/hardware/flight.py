"""The push on devices: the onboard stack flown through a ``HardwarePlant``.

:func:`hardware_config` is the stack's configuration for an autopilot (its state estimate,
``onboard.state_source: autopilot``; its attitude loop, ``onboard.output: attitude_thrust``).
:func:`open_plant` opens the three devices; :func:`fly_hardware` flies the mission:

1. ``plant.start()``: every stream alive (else ``StreamsDead`` naming the dead ones); the stack
   is built on that start (the autopilot's pose on the ground, a frame of the untouched gel);
2. ``plant.engage()``: setpoints that hold the vehicle on the ground stream, OFFBOARD, arm;
3. per controller tick, in the scheduler's order: the plant's messages to the stack, the
   plant's own findings (offboard lost, link silent: ``stack.fault``, a retreat), the stack's
   step, its command to the plant, the record; then ``plant.advance()``;
4. the end: the mission done (landed), or, after a retreat the plant's findings caused,
   ``handover_s`` more of the stack's retreat before its setpoints stop and the autopilot's
   failsafe takes over; or the flight's longest duration.

A message the stack refuses (out of order: ``StaleMessageError``) is a logged fault, not an
exception: the flight goes on, and the stream's age tells the supervisor.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["hardware_config", "open_plant", "fly_hardware", "HardwareFlight", "idle_setpoint"]

log = logging.getLogger(__name__)

HARDWARE_LAYER = {"onboard": {"state_source": "autopilot", "output": "attitude_thrust"}}


def hardware_config(*layers):
    """The configuration the stack flies an autopilot with (``layers`` over it, then the two
    fields the hardware needs)."""
    from aerotact.config import build_config

    return build_config(*[x for x in layers if x], HARDWARE_LAYER)


def open_plant(config, camera: str, netft_host: str, netft_port: int, mavlink_url: str, *, pacing: str = "realtime",
               counts_per_force: float | None = None, counts_per_torque: float | None = None,
               silence_s: float = 1.0, prestream_s: float = 1.0):
    """The ``HardwarePlant`` of three devices (opened; ``ValueError``/``OSError`` naming the one
    that fails). ``prestream_s``: setpoints stream this long before OFFBOARD is asked for
    (PX4 >= 1.14 needs 1 s)."""
    from aerotact.hardware.camera import open_source
    from aerotact.hardware.mavlink import PX4Link
    from aerotact.hardware.netft import NetFTClient
    from aerotact.hardware.plant import HardwarePlant
    from aerotact.hardware.setpoint import ThrustScale
    from aerotact.vehicle.params import VehicleModel

    opened = []
    try:
        opened.append(open_source(camera))
        opened.append(NetFTClient(netft_host, netft_port, counts_per_force, counts_per_torque,
                                  stale_s=config.onboard.supervisor.ft_max_age_s))
        plant = HardwarePlant(*opened, None, config.onboard.rate_hz, pacing, silence_s=silence_s,
                              state_max_age_s=config.onboard.supervisor.autopilot_max_age_s)
        scale = ThrustScale.from_vehicle(VehicleModel.from_config(config.vehicle))
        plant.link = PX4Link(mavlink_url, clock=plant.link_clock, start=pacing == "realtime", thrust_scale=scale,
                             heartbeat_timeout_s=max(1.5, silence_s), offboard_prestream_s=prestream_s)
    except BaseException:
        for dev in opened:
            dev.close()
        raise
    return plant


def idle_setpoint(state):
    """A setpoint that holds a vehicle on the ground: its attitude, no rate, no thrust."""
    from aerotact.types import AttitudeThrustCommand

    return AttitudeThrustCommand(0.0, np.asarray(state.R, float).copy(), np.zeros(3), np.zeros(3))


@dataclass
class HardwareFlight:
    """What a flight on devices gives: the stack's record (``t`` [s] stack time, ``push_used``,
    ``push_ft``, ``push_tac``, ``push_fused`` [N], ``p_est``, ``p_ref`` [m] (n, 3), ``phase``),
    its report, the plant's faults and counters, the link's and the devices' counters, the
    protocol latencies and the ticks' compute time (``latency["tick_compute_s"]``: median, p95,
    max [s] from taking a tick's messages to sending its command, and ``over_period``, the ticks
    longer than the control period), the link time of the stack's t = 0, the wall time; the
    compiled kernels' specialisations the warm-up made ready and those made during the flight
    (each a stall of the loop: none, when the warm-up covers the flight),
    ``{"module.function": count}``."""

    data: dict
    mission: dict
    faults: list
    counts: dict
    devices: dict
    latency: dict
    t_zero_link_s: float
    wall_s: float
    ended: str
    stream_log: list = field(default_factory=list)
    warmed_up: dict = field(default_factory=dict)
    compiled_in_flight: dict = field(default_factory=dict)


def _rec_row(rows: dict, t: float, tel) -> None:
    rows["t"].append(t)
    rows["push_used"].append(tel.push_used)
    rows["push_ft"].append(tel.push_ft)
    rows["push_tac"].append(tel.push_tac)
    rows["push_fused"].append(tel.push_fused)
    rows["p_est"].append(np.asarray(tel.state.p, float))
    rows["p_ref"].append(np.asarray(tel.setpoint.p, float))
    rows["phase"].append(int(tel.phase))


def _log_tick(log_, t: float, tel) -> None:
    from aerotact.control.mission import Phase

    log_.vehicle(t, tel.state.p, tel.state.R, tel.setpoint.p, tel.setpoint.R)
    log_.forces(t, ft=(tel.F_ft_E, tel.push_ft), tactile=(tel.F_tac_E, tel.push_tac),
                fused=(tel.F_fused_E, tel.push_fused), used=tel.push_used)
    log_.mode(t, Phase(tel.phase), tel.lam, tel.in_contact, tel.abort_reason)
    _log_frames(log_, tel)


def _log_frames(log_, tel) -> None:
    for r in tel.frames:
        if r.frame.t_capture >= 0.0:  # a frame taken on the ground before t = 0 is no part of the flight's log
            log_.tactile_image(r.frame.t_capture, r.frame.image)


def fly_hardware(config, plant, *, estimator=None, texture=None, log_=None, max_s: float | None = None,
                 handover_s: float = 1.0, start_timeout_s: float = 15.0, record_hz: int = 100) -> HardwareFlight:
    """Fly the push mission of ``config`` through ``plant`` (module docstring).

    Parameters
    ----------
    config : aerotact.config.Config
        With ``onboard.state_source: autopilot`` and ``onboard.output: attitude_thrust``.
    plant : HardwarePlant
    estimator, texture
        The tactile force model and texture recogniser (else loaded from the config).
    log_ : aerotact.logs.FlightLog, optional
        The flight log (the stack's estimate as the pose: there is no truth on hardware).
    max_s : float, optional
        Longest flight [s] (stack time); default the mission's bound.
    handover_s : float
        After a retreat the plant's findings caused: how long the stack's retreat streams
        before its setpoints stop [s].
    """
    from aerotact import jit
    from aerotact.control.mission import Phase
    from aerotact.onboard.build import build_stack, warm_up
    from aerotact.onboard.stack import StaleMessageError
    from aerotact.sim.scenarios import flight_duration_s, get_scenario

    ob = config.onboard
    if ob.state_source != "autopilot" or ob.output != "attitude_thrust":
        raise ValueError(f"a flight on an autopilot needs onboard.state_source=autopilot and onboard.output="
                         f"attitude_thrust (got {ob.state_source}, {ob.output}); use hardware_config()")
    T = plant.clock.dt
    rdiv = max(1, int(round(ob.rate_hz / record_hz)))
    t_max = max_s if max_s is not None else flight_duration_s(get_scenario("push"), config)
    start = plant.start(timeout_s=start_timeout_s)

    def ready():
        # the models load (a texture network: up to seconds) and the kernels compile now, on
        # the ground, while the plant keeps taking the streams; not in the first ticks after
        # arming
        built = build_stack(config, start, estimator=estimator, texture=texture)
        return built, warm_up(built, start)

    stack, warmed = plant.idle_while(ready)
    jit_before = jit.signature_counts()
    wall0 = time.perf_counter()
    plant.engage(idle_setpoint(start.state), plant.link.offboard_prestream_s)
    rows: dict = {k: [] for k in ("t", "push_used", "push_ft", "push_tac", "push_fused", "p_est", "p_ref", "phase")}
    stale: list = []
    ended = "duration"
    t_finding = math.nan
    phase_seen = None
    k = 0
    n_max = int(round(t_max / T))
    compute: list[float] = []  # wall time from taking a tick's messages to sending its command [s]
    try:
        while k <= n_max:
            t = k * T
            c0 = time.perf_counter()
            for msg in plant.sense(k, t):
                try:
                    stack.receive(msg)
                except StaleMessageError as exc:  # a fault of the stream, not of the flight
                    stale.append((round(t, 6), str(exc)))
                    log.warning("t=%.3f s: %s", t, exc)
            for stream, what in plant.pop_findings():
                stack.fault(t, stream, what)
                if math.isnan(t_finding):
                    t_finding = t
            cmd = stack.step(t)
            plant.apply(cmd)
            compute.append(time.perf_counter() - c0)
            tel = stack.telemetry
            if k % rdiv == 0:
                _rec_row(rows, t, tel)
                if log_ is not None:
                    _log_tick(log_, t, tel)
            elif log_ is not None:
                _log_frames(log_, tel)
            if log_ is not None and tel.phase != phase_seen:
                phase_seen = tel.phase
                warn = bool(tel.abort_reason) and Phase(tel.phase) == Phase.RETREAT
                log_.event(t, f"phase {Phase(tel.phase).name}" + (f" ({tel.abort_reason})" if warn else ""),
                           "warning" if warn else "info")
            if stack.done:
                ended = "done"
                break
            if math.isfinite(t_finding) and t >= t_finding + handover_s:
                ended = "handover"
                break
            plant.advance()
            k += 1
    except BaseException:
        stack.abandon()  # the texture recogniser's thread stops; the flight's own error is raised
        raise
    wall = time.perf_counter() - wall0
    compiled = jit.compiled_since(jit_before)
    if compiled:
        log.warning("kernels compiled (or loaded) during the flight, each a stall of the loop: %s", compiled)
    plant.stop_setpoints()  # the autopilot's failsafe (offboard loss) takes over from here
    if ended == "done":
        plant.link.request_arm(False)
    try:  # after the vehicle is handed over: the texture recogniser's thread (no texture channel here)
        stack.finish()
    except Exception as exc:  # the last frame's network failed: the flight is over, its record stands
        log.warning("texture recogniser at the end of the flight: %s", exc)
    if log_ is not None:
        for f in plant.faults:
            log_.event(max(f.t, 0.0), f"hardware fault ({f.stream}, {f.kind}): {f.what}", "warning")
    data = {k: np.asarray(v) for k, v in rows.items()}
    devices = {"netft": plant.netft.stats(), "camera": plant.camera.stats(), "mavlink": plant.link.counters()}
    lat = {k: _stats(v) for k, v in plant.latency.items()}
    # whether the stack keeps up with its rate on this computer: a tick that computes longer
    # than the period sends its command late
    lat["tick_compute_s"] = {**_stats(compute), "over_period": int(sum(c > T for c in compute)), "period_s": T}
    from dataclasses import asdict

    return HardwareFlight(data, stack.report(), [asdict(f) for f in plant.faults], dict(plant.counts), devices, lat,
                          plant._t_zero, wall, ended, stale, warmed, compiled)


def _stats(v) -> dict:
    a = np.asarray(v, dtype=float)
    if not a.size:
        return {"n": 0, "median": None, "p95": None, "max": None}
    return {"n": int(a.size), "median": float(np.median(a)), "p95": float(np.percentile(a, 95)),
            "max": float(a.max())}
