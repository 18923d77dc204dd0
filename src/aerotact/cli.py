"""Command line: a thin layer over the library's ``run``-style functions.

Every verb has ``--help``; verbs that produce results take ``--json`` and then print exactly
one JSON object on stdout, with progress and messages on stderr. Errors in the input print
``error: ...`` on stderr and exit with status 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, Optional

import typer

from aerotact import __version__

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="aerotact: aerial interaction with tactile sensing (fully-actuated hexarotor + GelSight).",
)


class _InputError(Exception):
    pass


def _jsonable(x: Any) -> Any:
    """Plain JSON types; non-finite floats become null (strict JSON has no Infinity/NaN)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x


def _emit(obj: dict) -> None:
    sys.stdout.write(json.dumps(_jsonable(obj)) + "\n")
    sys.stdout.flush()


def _err(msg: str) -> None:
    typer.echo(f"error: {msg}", err=True)


def _load(config: Optional[Path]):
    from aerotact.config import Config, load_config

    return load_config(config) if config is not None else Config()


def _fail(exc: Exception) -> None:
    msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    _err(str(msg))
    raise typer.Exit(code=2)


@app.callback(invoke_without_command=True)
def _root(
    version: bool = typer.Option(False, "--version", help="Print the version and exit."),
) -> None:
    if version:
        typer.echo(__version__)
        raise typer.Exit()


ConfigOpt = typer.Option(None, "--config", help="YAML config file (fields not given keep defaults).")


@app.command()
def vehicle(
    config: Optional[Path] = ConfigOpt,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """The vehicle model: mass, inertia, allocation matrix B, hover thrusts, wrench limits."""
    from aerotact.config import ConfigError
    from aerotact.vehicle.params import VehicleModel
    from aerotact.vehicle.report import vehicle_summary

    try:
        cfg = _load(config)
        summary = vehicle_summary(VehicleModel.from_config(cfg.vehicle), cfg.world.gravity_m_s2)
    except (ConfigError, ValueError) as exc:
        _fail(exc)
    if as_json:
        _emit(summary)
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


@app.command()
def scenarios(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """List the registered flight scenarios."""
    from aerotact.sim.scenarios import SCENARIOS

    rows = {n: {"description": s.description, "duration_s": s.duration_s} for n, s in SCENARIOS.items()}
    if as_json:
        _emit({"scenarios": rows})
        return
    for n, r in rows.items():
        typer.echo(f"{n:12s} {r['duration_s']:6.1f} s  {r['description']}")


@app.command()
def fly(
    scenario: str = typer.Argument(..., help="Scenario name (see `aerotact scenarios`)."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Flight time [s]."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of every noise source."),
    out: Optional[Path] = typer.Option(
        None, "--out", help="Folder for timeseries.npz, tracking.png, metrics.json, config.yaml."
    ),
    config: Optional[Path] = ConfigOpt,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Fly a scenario in closed loop and report tracking metrics (RMSEs after the first 2 s)."""
    from aerotact.config import ConfigError, save_config
    from aerotact.sim import fly as run_flight
    from aerotact.sim.plots import plot_tracking

    try:
        cfg = _load(config)
        if duration is not None and not (duration > 0 and math.isfinite(duration)):
            raise _InputError(f"--duration must be a positive number of seconds, got {duration}")
        if out is not None and out.exists() and not out.is_dir():
            raise _InputError(f"--out {str(out)!r} exists and is not a folder")
        typer.echo(f"flying {scenario!r} ...", err=True)
        res = run_flight(scenario, cfg, duration_s=duration, seed=seed)
    except (ConfigError, ValueError, KeyError, _InputError) as exc:
        _fail(exc)
    m = dict(res.metrics)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        np_path = out / "timeseries.npz"
        import numpy as np

        np.savez_compressed(np_path, **res.data)
        plot_tracking(res.data, out / "tracking.png", title=f"aerotact fly {scenario} (seed {res.seed})")
        save_config(res.config, out / "config.yaml")
        (out / "metrics.json").write_text(json.dumps(_jsonable(m), indent=2) + "\n")
        typer.echo(f"wrote {np_path}, {out / 'tracking.png'}, {out / 'metrics.json'}", err=True)
    if as_json:
        _emit(m)
        return
    typer.echo(
        f"{scenario}: {m['duration_s']:.1f} s, pos RMSE {1000 * m['pos_rmse_m']:.2f} mm, "
        f"att RMSE {m['att_rmse_deg']:.3f} deg, max pos err {1000 * m['max_pos_err_m']:.2f} mm, "
        f"real-time factor {m['real_time_factor']:.1f}, saturated {100 * m['saturated_fraction']:.1f} %"
        + (f", CRASHED ({m.get('crash_reason')})" if m["crashed"] else "")
    )
    for k in ("settling_time_s", "overshoot_pct", "hold_max_pos_err_m", "hold_max_pitch_err_deg"):
        if k in m:
            typer.echo(f"  {k}: {m[k]:.4g}")


@app.command()
def scene(
    out: Path = typer.Option(Path("scene.png"), "--out", help="PNG file to write."),
    wall_distance: Optional[float] = typer.Option(
        None, "--wall-distance", help="Distance of the wall from the vehicle's start [m]."
    ),
    config: Optional[Path] = ConfigOpt,
) -> None:
    """Render the scene (vehicle hovering before the wall) to a PNG, offscreen."""
    from aerotact.config import ConfigError
    from aerotact.world import World

    try:
        cfg = _load(config)
        if wall_distance is not None:
            cfg = cfg.with_updates(world={"wall": {"distance_m": wall_distance}})
        img = World(cfg.world, cfg.vehicle).render()
    except (ConfigError, ValueError, RuntimeError) as exc:
        _fail(exc)
    import matplotlib.image

    out.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(out, img)
    typer.echo(f"wrote {out}", err=True)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
