"""Flights and what they fly: ``vehicle``, ``scenarios``, ``fly SCENARIO``, ``scene``.

``fly`` flies every registered scenario through the one scheduler (``aerotact.sim.fly``):
reference flights report their tracking, ``push`` its force tracking, ``texture_tour`` the
tour's recognition (as ``aerotact experiment texture-tour`` with 2 passes). Its configuration
is the scenario's own settings, the ``--config`` file and the flags, in that order.

``--json`` prints exactly one JSON object on stdout; bad input prints ``error: ...`` on stderr
and exits with status 2; Ctrl-C stops cleanly (the flight log stays readable), status 130.
``--out`` is checked before the flight (a non-empty folder, or an existing ``scene`` file, only
with ``--force``); the result files are written atomically (``aerotact.files``).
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
    check_out,
    check_out_file,
    config_layers,
    emit,
    fail,
    field_flags,
    note,
    push_notes,
    user_errors,
)
from aerotact.cli.experiment import PUSH_KEYS, fly_tour, report_tour
from aerotact.cli.logs import LiveOpt, LivePortOpt, PaceOpt, live_kwargs, open_flight_log, start_files

__all__ = ["vehicle", "scenarios", "fly", "scene"]


def vehicle(
    config: Optional[Path] = ConfigOpt,
    as_json: bool = JsonOpt,
) -> None:
    """The vehicle model: mass, inertia, allocation matrix B, hover thrusts, wrench limits."""
    from aerotact.config import build_config
    from aerotact.vehicle.params import VehicleModel
    from aerotact.vehicle.report import vehicle_summary

    try:
        cfg = build_config(*config_layers(config))
        summary = vehicle_summary(VehicleModel.from_config(cfg.vehicle), cfg.world.gravity_m_s2)
    except ValueError as exc:
        fail(exc)
    if as_json:
        emit(summary)
        return
    import numpy as np

    np.set_printoptions(precision=4, suppress=True)
    typer.echo(f"vehicle {summary['name']}: mass {summary['mass_kg']:.3f} kg")
    typer.echo(f"inertia [kg m^2]:\n{np.array(summary['inertia_kgm2'])}")
    typer.echo(f"allocation matrix B (thrusts -> [F; M] in body frame):\n{np.array(summary['allocation_matrix'])}")
    typer.echo(f"rank {summary['rank']}, condition number {summary['condition_number']:.3f}")
    typer.echo(f"hover thrust per rotor [N]: {np.array(summary['hover_thrust_n'])}")
    typer.echo(f"force range per body axis about hover [N]:\n{np.array(summary['force_range_n'])}")
    typer.echo(f"moment range per body axis about hover [N m]:\n{np.array(summary['moment_range_nm'])}")


def scenarios(as_json: bool = JsonOpt) -> None:
    """List the registered flight scenarios (reference flights and contact missions)."""
    from aerotact.sim.scenarios import SCENARIOS

    rows = {n: {"description": s.description, "duration_s": s.duration_s, "contact": s.contact}
            for n, s in SCENARIOS.items()}
    if as_json:
        emit({"scenarios": rows})
        return
    for n, r in rows.items():
        dur = f"{r['duration_s']:6.1f} s" if r["duration_s"] else "mission "
        typer.echo(f"{n:12s} {dur}  {r['description']}")


@field_flags("--duration", "--seed", "--force-source", "--force-ref", "--wall-tilt-deg", "--wind-mps",
             "--tactile-bias-n", "--force-model", "--texture-model", "--texture-batch", "--bias-state",
             "--tactile-noise", "--realism")
def fly(
    scenario: str = typer.Argument(..., help="Scenario name (see `aerotact scenarios`)."),
    out: Optional[Path] = typer.Option(
        None, "--out", help="Folder for timeseries.npz, metrics.json, config.yaml, flight.mcap, progress.json and a "
        "figure (tracking.png; push: force.png; texture_tour: texture_tour.png, texture_confusion.png, tour.json)."),
    force: bool = ForceOpt,
    flags: Optional[dict] = None,
    config: Optional[Path] = ConfigOpt,
    live: bool = LiveOpt,
    live_port: int = LivePortOpt,
    pace: Optional[float] = PaceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Fly a scenario in closed loop and report its metrics.

    Reference flights (hover, waypoints, step, pitch_hold) report tracking (RMSEs after the
    first 2 s). `push` flies the paper's force-tracking mission: take off, approach the wall,
    push at onboard.force.F_ref_n with the hybrid motion-force controller, retreat, land.
    `texture_tour` touches each textured panel twice, classifying every tactile frame (as
    `aerotact experiment texture-tour`). The flags set one configuration field each, over the
    --config file; --live streams any flight to Foxglove. `fly` flies the ideal plant unless
    --realism lab (or the file) says otherwise; the experiments and the demo fly the lab.
    """
    from aerotact.onboard.build import load_force_estimator
    from aerotact.sim import fly as run_flight
    from aerotact.sim.scenarios import get_scenario, scenario_config

    with user_errors(flags):
        sc = get_scenario(scenario)
        kw = live_kwargs(live, live_port, pace)
        check_out(out, force)
        cfg = scenario_config(scenario, *config_layers(config, flags))
        log_path = out / "flight.mcap" if out is not None else None
        if scenario == "texture_tour":
            summary, res = fly_tour(cfg, out, log_path, kw)
        else:
            # the force model loads before the log opens: a missing one leaves no empty log behind
            estimator = load_force_estimator(cfg.onboard.tactile.force_model) if sc.contact else None
            what = f" ({cfg.onboard.force_source}, {cfg.onboard.force.F_ref_n:g} N)" if sc.contact else ""
            typer.echo(f"flying {scenario!r}{what} ...", err=True)
            with open_flight_log(log_path, kw, cfg, start_files(out, cfg)) as log:
                res = run_flight(scenario, cfg, estimator=estimator, log=log)
    if scenario == "texture_tour":
        report_tour(summary, res, out, as_json)
    elif sc.contact:
        _report_push(res, out, as_json)
    else:
        _report_reference(res, out, as_json)


def _save(res, out: Optional[Path], figure) -> None:
    """``save_flight`` and the figure (``figure(folder)``) into ``out``, when given (each file
    moved into place when all are written)."""
    from aerotact.files import staged_files
    from aerotact.sim.scheduler import save_flight

    if out is None:
        return
    with staged_files(out) as stage:
        save_flight(res, stage)
        figure(stage)
    typer.echo(f"wrote {out}", err=True)


def _report_reference(res, out: Optional[Path], as_json: bool) -> None:
    from aerotact.sim.metrics import SETTLE_S
    from aerotact.sim.plots import plot_tracking

    _save(res, out, lambda o: plot_tracking(res.data, o / "tracking.png",
                                            title=f"aerotact fly {res.scenario} (seed {res.seed})"))
    m = res.metrics
    if m.get("ended_before_window"):
        window = {"step": "the response to the step at t = 2 s", "pitch_hold": "the hold at its 15 deg pitch"}.get(
            res.scenario, f"the time after the first {SETTLE_S:g} s")
        note(f"the {res.scenario} flight ended at t = {res.data['t'][-1]:.2f} s, before its metrics' window "
             f"({window}): those metrics are null (ended_before_window); fly longer (--duration)")
    if as_json:
        emit(m)
        return
    typer.echo(
        f"{res.scenario}: {m['duration_s']:.1f} s, pos RMSE {1000 * m['pos_rmse_m']:.2f} mm, "
        f"att RMSE {m['att_rmse_deg']:.3f} deg, max pos err {1000 * m['max_pos_err_m']:.2f} mm, "
        f"real-time factor {m['real_time_factor']:.1f}, saturated {100 * m['saturated_fraction']:.1f} %"
        + (f", CRASHED ({m.get('crash_reason')})" if m["crashed"] else "")
    )
    for k in ("settling_time_s", "overshoot_pct", "hold_max_pos_err_m", "hold_max_pitch_err_deg"):
        if k in m:
            typer.echo(f"  {k}: {m[k]:.4g}")


def _report_push(res, out: Optional[Path], as_json: bool) -> None:
    from aerotact.experiments.force_tracking import plot_traces

    _save(res, out, lambda o: plot_traces([res], o / "force.png", res.config.onboard.force.F_ref_n))
    m = {k: res.metrics[k] for k in PUSH_KEYS}
    push_notes(res.metrics)
    if as_json:
        emit(m)
        return
    typer.echo(
        f"{res.scenario} ({m['force_source']}): force RMSE {m['force_rmse_n']:.3f} N, overshoot "
        f"{m['force_overshoot_n']:.2f} N, undershoot {m['force_undershoot_n']:.2f} N, in-plane position RMSE "
        f"{m['pos_rmse_mm']:.2f} mm (std {m['pos_std_mm']:.2f}), contact {m['contact_time_s']:.1f} s, real-time "
        f"factor {m['real_time_factor']:.1f}" + (f", ABORTED: {res.metrics['abort_reason']}" if m["aborted"] else "")
    )


@field_flags("--wall-distance")
def scene(
    out: Path = typer.Option(Path("scene.png"), "--out", help="PNG file to write."),
    force: bool = ForceOpt,
    flags: Optional[dict] = None,
    config: Optional[Path] = ConfigOpt,
) -> None:
    """Render the scene (vehicle hovering before the wall) to a PNG, offscreen."""
    from aerotact.config import build_config
    from aerotact.files import atomic_path
    from aerotact.world import World

    try:
        check_out_file(out, force, example=" such as scene.png")
        cfg = build_config(*config_layers(config, flags))
        img = World(cfg.world, cfg.vehicle).render()
    except (ValueError, RuntimeError, InputError) as exc:
        fail(exc, flags)
    import matplotlib.image

    with atomic_path(out) as tmp:
        matplotlib.image.imsave(tmp, img)
    typer.echo(f"wrote {out}", err=True)
