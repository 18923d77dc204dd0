"""``aerotact hil push`` (the push hardware-in-the-loop: the MuJoCo plant behind the device
protocols in one process, the onboard stack in this one) and ``aerotact hw push`` (the same
stack on devices: a GelSight camera, an ATI Net F/T, a PX4 autopilot; or their emulators).

``--json`` prints exactly one JSON object on stdout; bad input prints ``error: ...`` on stderr
and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from aerotact.cli.common import (
    ConfigOpt,
    ForceOpt,
    InputError,
    JsonOpt,
    check_out_file,
    emit,
    field_flags,
    note,
    user_errors,
)

__all__ = ["hil_app", "hil_push", "hw_push"]

hil_app = typer.Typer(no_args_is_help=True, help="Hardware-in-the-loop: the stack against protocol emulators of "
                      "the simulated vehicle, in another process.")

LogOpt = typer.Option(None, "--log", help="Write the stack's flight log (MCAP) here (the estimate as the pose: "
                      "the stack has no ground truth).")
HIL_KEYS = ("mission_done", "force_rmse_n", "pos_rmse_mm", "netft_packets", "mavlink_setpoints", "tactile_frames",
            "lost_packets")


def _layers(config: Optional[Path], flags: Optional[dict]):
    from aerotact.cli.common import config_layers
    from aerotact.config import build_config
    from aerotact.hardware.flight import hardware_config
    from aerotact.sim.scenarios import check_flight, get_scenario

    layers = config_layers(config, flags)
    # the mission must be one that can finish (the checks of `fly push`, on the stack's own fields)
    check_flight(get_scenario("push"), build_config(*layers, {"onboard": {"state_source": "mocap",
                                                                          "output": "thrusts"}}))
    return hardware_config(*layers)


def _summary(r: dict) -> str:
    f = lambda x, s=".3f": "-" if x is None or x != x else format(x, s)  # noqa: E731
    lines = [f"mission {'done' if r['mission_done'] else 'NOT done (' + r['ended'] + ')'}; force RMSE "
             f"{f(r.get('force_rmse_n'))} N, position RMSE {f(r.get('pos_rmse_mm'))} mm",
             f"Net F/T packets {r['netft_packets']}, MAVLink setpoints {r['mavlink_setpoints']}, tactile frames "
             f"{r['tactile_frames']}, lost packets {r['lost_packets']}"]
    if "real_time_factor" in r:
        lines.append(f"{r['flight_s']:.2f} s flown in {r['flight_wall_s']:.1f} s of wall time (real-time factor "
                     f"{r['real_time_factor']:.2f}, {r['pacing']})")
    for fl in r.get("faults", [])[:20]:
        lines.append(f"  fault at {fl['t']:.3f} s ({fl['stream']}, {fl['kind']}): {fl['what']}")
    return "\n".join(lines)


def _report(r: dict, as_json: bool) -> None:
    if r.get("abort_reason"):
        note(f"the mission retreated: {r['abort_reason']}")
    if as_json:
        emit(r)
    else:
        typer.echo(_summary(r))


@field_flags("--seed", "--force-source", "--force-ref", "--force-model", "--bias-state")
def hil_push(
    flags: Optional[dict] = None,
    config: Optional[Path] = ConfigOpt,
    log: Optional[Path] = LogOpt,
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Fly the push hardware-in-the-loop: the Net F/T RDT server, the PX4-like autopilot (MAVLink)
    and the tactile frame stream in one process, fed by the MuJoCo plant; the onboard stack in
    this one, connected only through them, in lock-step on the simulation clock. Truth-based
    metrics are computed from the vehicle process's ground truth after the flight."""
    from aerotact.cli.logs import open_flight_log
    from aerotact.hardware.hil import fly_hil
    from aerotact.onboard.build import load_force_estimator

    with user_errors(flags):
        check_out_file(log, force, "--log", " such as flight.mcap")
        cfg = _layers(config, flags)
        estimator = load_force_estimator(cfg.onboard.tactile.force_model)
        typer.echo(f"flying 'push' hardware-in-the-loop (seed {cfg.sim.seed}, {cfg.onboard.force_source}) ...",
                   err=True)
        try:
            with open_flight_log(log, {}, cfg) as flog:
                r = fly_hil(cfg, estimator=estimator, log_=flog)
        except RuntimeError as exc:
            raise InputError(str(exc)) from None
    _report(r, as_json)


@field_flags("--force-source", "--force-ref", "--force-model", "--bias-state")
def hw_push(
    camera: str = typer.Option(..., "--camera", help="Tactile camera: a device index, /dev/videoN, 'gelsight' (the "
                               "first GelSight Mini), tcp://HOST:PORT (a frame stream), a video file or a folder."),
    netft: str = typer.Option(..., "--netft", help="The Net F/T's address."),
    netft_port: int = typer.Option(49152, "--netft-port", help="Its RDT port."),
    counts_per_force: Optional[float] = typer.Option(None, "--counts-per-force", help="Counts per N (default: the "
                                                     "sensor's calibration page)."),
    counts_per_torque: Optional[float] = typer.Option(None, "--counts-per-torque", help="Counts per N m."),
    mavlink: str = typer.Option(..., "--mavlink", help="The autopilot: /dev/ttyACM0:921600, udpin:0.0.0.0:14540, "
                                "udpout:HOST:PORT."),
    pacing: str = typer.Option("realtime", "--pacing", help="realtime (a vehicle) | lockstep (emulators that step "
                               "on the setpoints, as `aerotact hw autopilot` does not: see docs/hardware.md)."),
    max_s: Optional[float] = typer.Option(None, "--max-s", help="Longest flight [s] (default: the mission's bound)."),
    flags: Optional[dict] = None,
    config: Optional[Path] = ConfigOpt,
    log: Optional[Path] = LogOpt,
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Fly the push on devices: the tactile camera, the Net F/T and a PX4 autopilot in OFFBOARD
    (the stack sends attitude + 3-D thrust and flies on the autopilot's estimate). It arms only
    when every stream is alive; a stale stream or a lost offboard makes the stack retreat, and
    then the autopilot's failsafe takes over. No ground truth: its metrics are the stack's own."""
    import math

    from aerotact.cli.logs import open_flight_log
    from aerotact.hardware.flight import fly_hardware, open_plant
    from aerotact.hardware.plant import PACINGS
    from aerotact.onboard.build import load_force_estimator

    with user_errors(flags):
        if not 0 < netft_port < 65536:
            raise InputError(f"--netft-port must be a port in 1..65535, got {netft_port}")
        if pacing not in PACINGS:
            raise InputError(f"--pacing {pacing!r} is not known; allowed: {', '.join(PACINGS)}")
        if max_s is not None and not (max_s > 0 and math.isfinite(max_s)):
            raise InputError(f"--max-s {max_s} must be a positive number of seconds")
        check_out_file(log, force, "--log", " such as flight.mcap")
        cfg = _layers(config, flags)
        estimator = load_force_estimator(cfg.onboard.tactile.force_model)
        from aerotact.hardware.netft import NetFTError

        try:
            plant = open_plant(cfg, camera, netft, netft_port, mavlink, pacing=pacing,
                               counts_per_force=counts_per_force, counts_per_torque=counts_per_torque)
        except NetFTError as exc:
            raise InputError(str(exc)) from None
        try:
            with open_flight_log(log, {}, cfg) as flog:
                fl = fly_hardware(cfg, plant, estimator=estimator, log_=flog, max_s=max_s)
        except RuntimeError as exc:
            raise InputError(str(exc)) from None
        finally:
            plant.close()
    nd = fl.devices["netft"]
    r = {"mission_done": fl.ended == "done", "force_rmse_n": None, "pos_rmse_mm": None,
         "truth": "none: on devices there is no ground truth, so force_rmse_n and pos_rmse_mm (errors against it) "
                  "are null; the stack's own account is in mission",
         "netft_packets": int(nd["packets"]), "mavlink_setpoints": int(fl.devices["mavlink"]["setpoints_sent"]),
         "tactile_frames": int(fl.counts["frames"]),
         "lost_packets": int(nd["lost"] + nd["short"] + nd["garbled"] + nd["wrong_header"]),
         "ended": fl.ended, "abort_reason": fl.mission.get("abort_reason", ""),
         "flight_s": float(fl.data["t"][-1]) if len(fl.data["t"]) else 0.0, "flight_wall_s": fl.wall_s,
         "pacing": pacing, "faults": fl.faults, "stale_messages": fl.stream_log, "plant_counts": fl.counts,
         "netft": nd, "camera": fl.devices["camera"], "mavlink_link": fl.devices["mavlink"], "latency": fl.latency,
         "mission": fl.mission, "warmed_up": fl.warmed_up, "compiled_in_flight": fl.compiled_in_flight}
    r["real_time_factor"] = r["flight_s"] / fl.wall_s if fl.wall_s > 0 else None
    _report(r, as_json)
