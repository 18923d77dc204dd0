"""The paper's experiments: ``experiment force-tracking`` (Table II: F/T, tactile and fused
force feedback on identical seeds) and ``experiment texture-tour`` (Fig. 5), each configured
as the flights it makes (``push``, ``texture_tour``): the scenario's own settings, the
``--config`` file and the flags, in that order. ``fly texture_tour`` uses the tour's helpers
here (:func:`fly_tour`, :func:`report_tour`).

``--json`` prints exactly one JSON object on stdout; progress goes to stderr; bad input prints
``error: ...`` on stderr and exits with status 2; Ctrl-C stops cleanly (finished flight logs
stay intact) and exits with status 130. ``--out`` is checked before the flights (a non-empty
folder only with ``--force``); the result files are written atomically (``aerotact.files``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from aerotact.cli.common import (
    ConfigOpt,
    ForceOpt,
    InputError,
    JsonOpt,
    check_out,
    config_layers,
    emit,
    field_flags,
    jsonable,
    note,
    progress_bar,
    push_notes,
    user_errors,
)
from aerotact.cli.logs import LiveOpt, LivePortOpt, PaceOpt, live_kwargs, open_flight_log, start_files

__all__ = ["experiment_force_tracking", "experiment_texture_tour", "fly_tour", "report_tour", "PUSH_KEYS",
           "TOUR_KEYS"]

# what a push flight reports with --json (`fly push`, and per seed in `experiment force-tracking`)
PUSH_KEYS = ("force_source", "force_rmse_n", "force_overshoot_n", "force_undershoot_n", "pos_rmse_mm",
             "pos_std_mm", "contact_time_s", "aborted", "ended_before_contact", "ended_during_force", "flight_end_s",
             "real_time_factor")
# what the texture tour reports with --json
TOUR_KEYS = ("accuracy_per_step", "accuracy_post_contact", "time_to_correct_s_median", "classes",
             "confusion_matrix", "contacts_reached", "aborted", "real_time_factor")


@field_flags("--force-ref", "--wall-tilt-deg", "--wind-mps", "--tactile-bias-n", "--force-model", "--bias-state",
             "--tactile-noise", "--realism")
def experiment_force_tracking(
    seeds: int = typer.Option(10, "--seeds", help="Flights per force source (seeds 0 .. N-1)."),
    flags: Optional[dict] = None,
    out: Optional[Path] = typer.Option(
        None, "--out", help="Folder for table.md, force_traces.png, results.json, config.yaml, progress.json, "
        "logs/*.mcap."),
    force: bool = ForceOpt,
    config: Optional[Path] = ConfigOpt,
    live: bool = LiveOpt,
    live_port: int = LivePortOpt,
    pace: Optional[float] = PaceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Table II: F/T, tactile and fused force feedback on identical seeds and disturbances.

    Flies the lab realism profile unless --realism or the --config file says otherwise
    (docs/realism.md)."""
    from aerotact.config import save_config
    from aerotact.experiments.force_tracking import plot_traces, run_force_tracking, table_markdown
    from aerotact.files import staged_files
    from aerotact.limits import MAX_SEEDS
    from aerotact.sim.realism import EXPERIMENT_LAYER
    from aerotact.sim.scenarios import scenario_config

    with user_errors(flags, interrupted="the finished flight logs are closed and readable"):
        if not 1 <= seeds <= MAX_SEEDS:
            raise InputError(f"--seeds must be in 1..{MAX_SEEDS} ({3 * MAX_SEEDS:,} push flights, about four hours; "
                             f"aerotact.limits), got {seeds}")
        kw = live_kwargs(live, live_port, pace)
        check_out(out, force)
        cfg = scenario_config("push", EXPERIMENT_LAYER, *config_layers(config, flags))

        def logs(src, s):  # each flight's own config in its log; the experiment's in --out
            return open_flight_log(out / "logs" / f"push_{src}_seed{s}.mcap" if out else None, kw,
                                   cfg.with_updates(onboard={"force_source": src}, sim={"seed": s}),
                                   start_files(out, cfg))

        with progress_bar(3 * seeds, "force tracking", unit="flight") as bar:
            summary, kept = run_force_tracking(cfg, seeds, progress=lambda _m: bar.update(1),
                                               log_factory=logs if (out or live) else None)
    for r in summary["per_seed"]:
        push_notes(r, f"the {r['force_source']} flight of seed {r['seed']}")
    if out is not None:
        with staged_files(out) as stage:
            (stage / "table.md").write_text(table_markdown(summary) + "\n")
            plot_traces(kept, stage / "force_traces.png", cfg.onboard.force.F_ref_n)
            (stage / "results.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
            save_config(cfg, stage / "config.yaml")
        typer.echo(f"wrote {out}", err=True)
    if as_json:
        keys = set(PUSH_KEYS) - {"force_source"}
        res = {"seeds": seeds, "per_seed": [{k: r[k] for k in ("seed", *PUSH_KEYS)} for r in summary["per_seed"]]}
        for src in ("ft", "tactile", "fused"):
            res[src] = {k: v for k, v in summary[src].items() if k.removesuffix("_std") in keys}
        emit(res)
        return
    typer.echo(table_markdown(summary))


@field_flags("--seed", "--force-model", "--texture-model", "--texture-batch", "--force-source", "--realism")
def experiment_texture_tour(
    passes: int = typer.Option(2, "--passes", help="Contacts per panel."),
    flags: Optional[dict] = None,
    config: Optional[Path] = ConfigOpt,
    out: Optional[Path] = typer.Option(
        None, "--out", help="Folder for tour.json, texture_tour.png, texture_confusion.png, texture_tour.mcap, "
        "timeseries.npz, metrics.json, config.yaml, progress.json."),
    force: bool = ForceOpt,
    live: bool = LiveOpt,
    live_port: int = LivePortOpt,
    pace: Optional[float] = PaceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """The texture tour: one flight touching each of the six panels `--passes` times at 5 N
    for 11 s, classifying every tactile frame online with the temporal belief (paper Fig. 5).
    Flies the lab realism profile unless --realism or the --config file says otherwise."""
    from aerotact.sim.realism import EXPERIMENT_LAYER
    from aerotact.sim.scenarios import tour_config

    with user_errors(flags, interrupted="the log is closed and readable"):
        if passes < 1:
            raise InputError(f"--passes must be >= 1, got {passes}")
        kw = live_kwargs(live, live_port, pace)
        check_out(out, force)
        cfg = tour_config(EXPERIMENT_LAYER, *config_layers(config, flags), passes=passes)
        summary, r = fly_tour(cfg, out, out / "texture_tour.mcap" if out is not None else None, kw)
    report_tour(summary, r, out, as_json)


def fly_tour(cfg, out: Optional[Path], log_path: Optional[Path], live_kw: dict):
    """Load the tour's models (before the log opens: a missing one leaves no empty log) and fly
    it, starting ``out``'s files as it opens; ``(summary, result)`` of ``run_texture_tour``."""
    from aerotact.experiments.texture_recognition import run_texture_tour
    from aerotact.onboard.build import load_force_estimator, load_texture_recognizer

    estimator = load_force_estimator(cfg.onboard.tactile.force_model)
    texture = load_texture_recognizer(cfg.onboard.texture.model, cfg.onboard.texture)
    typer.echo(f"flying the texture tour ({len(cfg.onboard.mission.contacts_uv_m)} contacts) ...", err=True)
    with open_flight_log(log_path, live_kw, cfg, start_files(out, cfg)) as log:
        return run_texture_tour(cfg, log=log, estimator=estimator, texture=texture)


def report_tour(summary: dict, result, out: Optional[Path], as_json: bool) -> None:
    """Write the tour's files into ``out`` (when given) and print its summary."""
    import numpy as np

    from aerotact.experiments.texture_recognition import plot_tour
    from aerotact.files import staged_files
    from aerotact.perception.texture import plot_confusion
    from aerotact.sim.scheduler import save_flight

    planned = len(summary.get("expected", ())) or len(result.config.onboard.mission.contacts_uv_m)
    if summary["contacts_reached"] < planned:
        why = f"the mission aborted ({summary['abort_reason']})" if summary["aborted"] else (
            "its duration ran out (sim.duration_s, --duration)")
        note(f"the tour ended at t = {summary['sim_s']:.2f} s after {summary['contacts_reached']} of its {planned} "
             f"contacts: {why}; the contacts it never made count as wrong")
    if out is not None:
        with staged_files(out) as stage:
            save_flight(result, stage)
            plot_tour(result, summary, stage / "texture_tour.png")
            plot_confusion(np.asarray(summary["confusion_matrix"]), summary["classes"],
                           stage / "texture_confusion.png")
            (stage / "tour.json").write_text(json.dumps(jsonable(summary), indent=1) + "\n")
        typer.echo(f"wrote {out}", err=True)
    if as_json:
        emit({k: summary[k] for k in TOUR_KEYS})
        return
    typer.echo(f"texture tour: per-step accuracy {summary['accuracy_per_step']:.1%} (paper 93.4 %), post-contact "
               f"{summary['accuracy_post_contact']:.0%} of {len(summary['contacts'])} contacts (paper 100 %), median "
               f"time to a stable correct belief {summary['time_to_correct_s_median']:.2f} s")
