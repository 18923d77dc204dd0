"""The main job: ``aerotact demo`` (``aerotact.app.demo.run_demo``), the whole paper in
simulation with a report.

``--json`` prints exactly one JSON object on stdout; progress bars and messages go to stderr;
bad input prints ``error: ...`` on stderr and exits with status 2; Ctrl-C stops cleanly
(finished flight logs stay intact) and exits with status 130.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Optional

import typer

from aerotact.cli.common import ConfigOpt, ForceOpt, InputError, check_out, emit, fail, progress_bar
from aerotact.cli.logs import LiveOpt, LivePortOpt, PaceOpt, live_kwargs

__all__ = ["demo"]


class _Bars:
    """The demo's progress as one tqdm bar per stage on stderr (with rate and time left)."""

    def __init__(self) -> None:
        self.bar = None

    def stage(self, name: str, total, unit: str) -> None:
        self._close()
        self.bar = progress_bar(total, name, unit=unit or "it", mininterval=1.0)

    def advance(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def done(self, name: str, seconds: float) -> None:
        self._close()
        typer.echo(f"  {name}: {seconds:.1f} s", err=True)

    def note(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(f"  {text}", file=sys.stderr)
        else:
            typer.echo(f"  {text}", err=True)

    def _close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def demo(
    profile: str = typer.Option("quick", "--profile", help="quick (3.6 min on 2 quiet AVX-512 cores, 4.2-4.8 "
                                "on 2 AVX2-only ones; about twice that under load) | paper (the paper's sizes: "
                                "hours)."),
    out: Optional[Path] = typer.Option(None, "--out", help="Report folder (default runs/demo-<timestamp>)."),
    force: bool = ForceOpt,
    cache: Path = typer.Option(Path("runs/cache"), "--cache", help="Cache of datasets and models (per profile)."),
    rebuild: bool = typer.Option(False, "--rebuild", help="Rebuild the cached datasets and models."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Flight processes (default: one per core, at most 2)."),
    executor: str = typer.Option("local", "--executor", help="Where flights and dataset chunks run: local (a process "
                                 "pool) | ray (a local Ray runtime of --workers CPUs; docs/sweeps.md)."),
    live: bool = LiveOpt,
    live_port: int = LivePortOpt,
    pace: Optional[float] = PaceOpt,
    config: Optional[Path] = ConfigOpt,
    realism: Optional[str] = typer.Option(None, "--realism", help="How real the simulated plant is: lab (the "
                                          "default: model error, Dryden air, rotor and wall aerodynamics, timing; "
                                          "docs/realism.md) | ideal. Sets realism.profile."),
    as_json: bool = typer.Option(False, "--json", help="Print metrics.json on stdout."),
) -> None:
    """The whole paper in simulation: calibrate the force estimator, train the texture model,
    fly the force-tracking comparison (Table II) and the texture tour, write a report.

    Reruns reuse the cached datasets and models (checksummed; a corrupted one is rebuilt).
    The report folder gets report.md, report.html, metrics.json, the figures and an MCAP
    log of every flight (open in Foxglove, or `aerotact replay`). --config FILE configures
    the flights (over the profile's timing, under the models the demo builds).
    """
    from aerotact.app.demo import PROFILES, run_demo
    from aerotact.config import read_layer
    from aerotact.sim.scenarios import scenario_config, tour_config

    try:
        if profile not in PROFILES:
            raise InputError(f"unknown --profile {profile!r}; known: {', '.join(PROFILES)}")
        if workers is not None and workers < 1:
            raise InputError(f"--workers must be >= 1, got {workers}")
        if executor not in ("local", "ray"):
            raise InputError(f"--executor {executor!r}; allowed: local, ray")
        if executor == "ray" and live:
            raise InputError("--executor ray with --live: the live view flies one flight at a time in this process; "
                             "leave --executor out")
        if cache.exists() and not cache.is_dir():
            raise InputError(f"--cache {str(cache)!r} is a file; give the folder of the cached datasets and models")
        out = out or Path(f"runs/demo-{time.strftime('%Y%m%d-%H%M%S')}")
        check_out(out, force)
        kw = live_kwargs(live, live_port, pace)
        layers = [read_layer(config)] if config is not None else []
        if realism is not None:
            layers.append({"realism": {"profile": realism}})
        if layers:  # fail now, not after the datasets and models are built: the flights as they will fly
            scenario_config("push", *layers)
            tour_config(*layers)
    except (InputError, ValueError) as exc:
        fail(exc)
    bars = _Bars()
    typer.echo(f"aerotact demo ({profile}) -> {out}", err=True)
    if live:
        typer.echo(f"live: open ws://localhost:{live_port} in Foxglove (Open connection -> Foxglove WebSocket); "
                   "flights run one after another, each on this port", err=True)
    try:
        metrics = run_demo(profile, out, cache, rebuild, live=kw, workers=workers, progress=bars, layers=layers,
                           executor=executor)
    except KeyboardInterrupt:
        bars._close()
        logs = sorted((out / "logs").glob("*.mcap")) if (out / "logs").is_dir() else []
        typer.echo(f"\ninterrupted: {len(logs)} flight log(s) in {out / 'logs'} are closed and readable (a flight "
                   "cut short ends where it stopped); the cache keeps the datasets and models already built (a rerun "
                   "reuses them)", err=True)
        raise typer.Exit(code=130) from None
    except (ValueError, FileNotFoundError, OSError) as exc:
        bars._close()
        fail(exc)
    bars._close()
    if as_json:
        emit(metrics)
        return
    ft, tt, fe = metrics["force_tracking"], metrics["texture_tour"], metrics["force_estimation"]
    typer.echo(f"kNN force RMSE {fe['rmse_n']:.2f} N (paper {fe['paper_rmse_n']:.2f} N)")
    typer.echo("force RMSE [N] / in-plane position RMSE [mm] over {} seeds: ".format(ft["seeds"]) + ", ".join(
        f"{s} {ft[s]['force_rmse_n']:.2f} / {ft[s]['pos_rmse_mm']:.2f}" for s in ("ft", "tactile", "fused")))
    tc = metrics["texture_classifier"]
    typer.echo(f"texture classifier: test {tc['test_accuracy']:.1%} fp32, {tc['test_accuracy_int8']:.1%} int8 "
               f"(the tour flies {Path(metrics['artifacts']['tour_texture_model']).name})")
    typer.echo(f"texture tour: per-step {tt['accuracy_per_step']:.1%}, post-contact {tt['accuracy_post_contact']:.0%}")
    typer.echo(f"report: {out / 'report.md'} (and report.html); total {metrics['timing']['total_s'] / 60:.1f} min")
