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
from typing import Optional

import typer

from aerotact import __version__

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="aerotact: aerial interaction with tactile sensing (fully-actuated hexarotor + GelSight).",
)


from aerotact.cli_common import _InputError, _emit, _fail, _jsonable  # noqa: E402
from aerotact import cli_logs  # noqa: E402  (only needs cli_common; its options are used below)


def _load(config: Optional[Path]):
    from aerotact.config import Config, load_config

    return load_config(config) if config is not None else Config()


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
    rows["push"] = {"description": "Take off, approach the wall, push at --force-ref for 12 s with the "
                    "hybrid motion-force controller, retreat, land (tactile pipeline in the loop).",
                    "duration_s": None}
    rows["texture_tour"] = {"description": "Take off, touch each of the six textured panels twice at 5 N for "
                            "11 s without landing, classifying every tactile frame (the paper's Fig. 5; "
                            "same as `aerotact experiment texture-tour`).", "duration_s": None}
    if as_json:
        _emit({"scenarios": rows})
        return
    for n, r in rows.items():
        dur = f"{r['duration_s']:6.1f} s" if r["duration_s"] else "mission "
        typer.echo(f"{n:12s} {dur}  {r['description']}")


DEFAULT_FORCE_MODEL = Path("runs/cache/quick/force_knn.force")  # what `make demo` builds
_PUSH_KEYS = ("force_source", "force_rmse_n", "force_overshoot_n", "force_undershoot_n", "pos_rmse_mm",
              "pos_std_mm", "contact_time_s", "aborted", "real_time_factor")


def _push_config(force_source, force_ref, wall_tilt_deg, wind_mps, tactile_bias_n, force_model, config,
                 bias_state="both", tactile_noise="jitter"):
    from aerotact.control.force import ForceControlConfig
    from aerotact.estimation.fusion import BIAS_STATES, TACTILE_NOISE, FusionConfig
    from aerotact.sim.push import PushConfig

    if tactile_noise not in TACTILE_NOISE:
        raise _InputError(f"--tactile-noise must be one of {', '.join(TACTILE_NOISE)}, got {tactile_noise!r}")
    if bias_state not in BIAS_STATES:
        raise _InputError(f"--bias-state must be one of {', '.join(BIAS_STATES)}, got {bias_state!r}")

    if not (math.isfinite(force_ref) and force_ref > 0):
        raise _InputError(f"--force-ref must be a positive force in N, got {force_ref}")
    if not force_model.is_file():
        raise _InputError(
            f"tactile force model {str(force_model)!r} not found; `make demo` builds the default one, or make it "
            f"with `aerotact dataset force "
            f"--out runs/cache/force.h5 && aerotact train force --data runs/cache/force.h5 --model knn "
            f"--out {force_model}`"
        )
    cfg = _load(config)
    if wall_tilt_deg:
        cfg = cfg.with_updates(world={"wall": {"tilt_deg": wall_tilt_deg}})
    push = PushConfig(
        force_source=force_source,
        force_model=str(force_model),
        force=ForceControlConfig(F_ref_n=force_ref, u_max_n=max(20.0, 3 * force_ref)),
        wind_mps=wind_mps,
        tactile_bias_n=tactile_bias_n,
        fusion=FusionConfig(**FusionConfig.bias_flags(bias_state), tactile_noise=tactile_noise),
    )
    return push, cfg


@app.command()
def fly(
    scenario: str = typer.Argument(..., help="Scenario name (see `aerotact scenarios`), `push` or `texture_tour`."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Flight time [s]."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of every noise source."),
    out: Optional[Path] = typer.Option(
        None, "--out", help="Folder for timeseries.npz, a plot, metrics.json, config.yaml."
    ),
    force_source: str = typer.Option("fused", "--force-source", help="push: ft | tactile | fused"),
    force_ref: float = typer.Option(5.0, "--force-ref", help="push: reference push force [N]."),
    wall_tilt_deg: float = typer.Option(0.0, "--wall-tilt-deg", help="push: lean of the wall [deg]."),
    wind_mps: float = typer.Option(0.0, "--wind-mps", help="push: mean gusting lateral wind [m/s]."),
    tactile_bias_n: float = typer.Option(0.0, "--tactile-bias-n", help="push: extra push the tactile estimate reads [N]."),
    force_model: Path = typer.Option(DEFAULT_FORCE_MODEL, "--force-model", help="push: tactile force model file."),
    bias_state: str = typer.Option("both", "--bias-state", help="push, fused: bias states: both (F/T drift and tactile offset) | ft | tactile | none (the paper's filter)"),
    tactile_noise: str = typer.Option("jitter", "--tactile-noise", help="push, fused: tactile noise: calibration (test RMSE) | estimator (per-frame spread) | jitter (measured in the contact)"),
    config: Optional[Path] = ConfigOpt,
    live: bool = cli_logs.LiveOpt,
    live_port: int = cli_logs.LivePortOpt,
    pace: Optional[float] = cli_logs.PaceOpt,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Fly a scenario in closed loop and report tracking metrics (RMSEs after the first 2 s).

    `push` flies the paper's force-tracking mission: take off, approach the wall, push at
    --force-ref with the hybrid motion-force controller for 12 s, retreat, land. With --out
    it also writes the flight's MCAP log (flight.mcap); --live streams it to Foxglove.
    """
    if scenario == "push":
        _fly_push_cli(seed, duration, out, force_source, force_ref, wall_tilt_deg, wind_mps,
                      tactile_bias_n, force_model, config, as_json, bias_state, tactile_noise,
                      (live, live_port, pace))
        return
    if scenario == "texture_tour":
        from aerotact import cli_demo

        cli_demo.experiment_texture_tour(seed=seed or 0, passes=2, force_model=force_model,
                                         texture_model=cli_demo.DEFAULT_TEXTURE_MODEL, force_source=force_source,
                                         out=out, force=False, live=live, live_port=live_port, pace=pace,
                                         as_json=as_json)
        return
    if live:
        _fail(_InputError("--live streams push flights (`aerotact fly push --live`); the scenarios are "
                          "plain motion flights without a log"))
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


def _pair(text: str, name: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in text.split(","))
    except ValueError:
        raise _InputError(f"{name} must be two numbers 'FX,FY' in N, got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise _InputError(f"{name} must be finite, got {text!r}")
    return a, b


@app.command()
def render(
    texture: str = typer.Option("flat", "--texture", help="Texture pressed (see aerotact.types.TEXTURE_CLASSES)."),
    force: float = typer.Option(5.0, "--force", help="Normal force [N], >= 0."),
    shear: Optional[str] = typer.Option(None, "--shear", help="Shear 'FX,FY' [N] in the sensor frame (x right, y down the image)."),
    torque: float = typer.Option(0.0, "--torque", help="Torque about the sensor normal [N m]."),
    renderer: str = typer.Option("fast", "--renderer", help="fast | taxim"),
    sheet: bool = typer.Option(False, "--sheet", help="Render the contact sheet: every texture at 2, 5, 10 N with and without shear, plus the reference."),
    out: Optional[Path] = typer.Option(None, "--out", help="PNG file to write."),
    repeat: int = typer.Option(0, "--repeat", help="Also time N renders of this press."),
    seed: int = typer.Option(0, "--seed", help="Sensor pattern and noise seed."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Render one simulated GelSight frame from a static press (no flight), or a contact sheet."""
    import time

    import numpy as np

    from aerotact.sensors.gelsight import GelContact, GelSightModel
    from aerotact.sensors.gelsight.camera import TILE_MM
    from aerotact.sensors.gelsight.sheet import contact_sheet
    from aerotact.sensors.gelsight.textures import make_texture, sample_patch
    from aerotact.types import TEXTURE_CLASSES

    try:
        if texture not in TEXTURE_CLASSES:
            raise _InputError(f"unknown texture {texture!r}; allowed: {', '.join(TEXTURE_CLASSES)}")
        if not (math.isfinite(force) and force >= 0):
            raise _InputError(f"--force must be a finite number >= 0 N, got {force}")
        if not math.isfinite(torque):
            raise _InputError(f"--torque must be finite, got {torque}")
        if repeat < 0:
            raise _InputError(f"--repeat must be >= 0, got {repeat}")
        fx, fy = _pair(shear, "--shear") if shear else (0.0, 0.0)
        model = GelSightModel(seed=seed, renderer=renderer)
        cfg = model.config
        rng = np.random.default_rng(seed)
        if sheet:
            if out is None:
                raise _InputError("--sheet needs --out FILE.png")
            out.parent.mkdir(parents=True, exist_ok=True)
            contact_sheet(model, seed=seed, path=out)
            typer.echo(f"wrote {out}", err=True)
            if as_json:
                _emit({"renderer": renderer, "sheet": str(out)})
            return
        contact = None
        if texture != "none" and force > 0:
            tile = make_texture(texture, np.random.default_rng([seed, TEXTURE_CLASSES.index(texture)]),
                                size_mm=TILE_MM, pitch_mm=cfg.pixel_pitch_mm)
            patch = sample_patch(tile, cfg.pixel_pitch_mm, (TILE_MM / 2, TILE_MM / 2), 0.0, cfg.shape,
                                 cfg.pixel_pitch_mm)
            contact = GelContact(normal_force_n=force, shear_force_n=(fx, fy), torque_nm=torque,
                                 texture_mm=patch)
        image, truth = model.frame(contact, rng)
    except (ValueError, ImportError, _InputError) as exc:
        _fail(exc)
    result = {"renderer": renderer, "texture": texture, "force_n": force, "shear_n": [fx, fy],
              "torque_nm": torque, "in_contact": truth.in_contact,
              "max_marker_disp_px": float(np.abs(truth.marker_displacement_px).max())}
    if out is not None:
        import cv2

        out.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(out), image[..., ::-1])
        typer.echo(f"wrote {out}", err=True)
    if repeat:
        state = model.gel_state(contact)
        from aerotact.sensors.gelsight.markers import displaced_markers_px

        marker_px = displaced_markers_px(model.markers, state, cfg)
        render_ms, frame_ms = [], []
        for _ in range(min(10, repeat)):  # warm-up
            model.renderer.render(state, marker_px, rng)
        for _ in range(repeat):
            t0 = time.perf_counter()
            model.renderer.render(state, marker_px, rng)
            t1 = time.perf_counter()
            model.frame(contact, rng)
            t2 = time.perf_counter()
            render_ms.append((t1 - t0) * 1e3)
            frame_ms.append((t2 - t1) * 1e3)
        result.update({
            "ms_per_frame_median": float(np.median(render_ms)),
            "ms_per_frame_with_contact_median": float(np.median(frame_ms)),
            "frames": repeat,
        })
    if as_json:
        _emit(result)
        return
    typer.echo(f"{texture} {force:g} N: max marker motion {result['max_marker_disp_px']:.2f} px")
    if repeat:
        typer.echo(f"render {result['ms_per_frame_median']:.2f} ms/frame (median of {repeat}); "
                   f"with contact mechanics {result['ms_per_frame_with_contact_median']:.2f} ms")


dataset_app = typer.Typer(no_args_is_help=True, help="Generate datasets (simulated rigs) or import real recordings.")
train_app = typer.Typer(no_args_is_help=True, help="Train models on a dataset.")
eval_app = typer.Typer(no_args_is_help=True, help="Evaluate models on a dataset's test split.")
app.add_typer(dataset_app, name="dataset")
app.add_typer(train_app, name="train")
app.add_typer(eval_app, name="eval")


def _progress_bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sample", file=sys.stderr, dynamic_ncols=True)


@dataset_app.command("force")
def dataset_force(
    train: int = typer.Option(10_000, "--train", help="Training presses (paper: 10,000)."),
    test: int = typer.Option(1_300, "--test", help="Test presses (paper: 1,300), disjoint seeds."),
    seed: int = typer.Option(0, "--seed", help="Dataset seed."),
    sensor_seed: int = typer.Option(0, "--sensor-seed", help="Which simulated sensor (marker pattern, background)."),
    workers: int = typer.Option(0, "--workers", help="Processes; 0: 2 when there are over 2,000 presses, else 1."),
    max_shear_fraction: float = typer.Option(1.0, "--max-shear-fraction", help="Shear up to this fraction of the friction limit."),
    out: Path = typer.Option(..., "--out", help="HDF5 file to write."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Simulate the paper's tabletop calibration rig through the real image pipeline."""
    import os
    import time

    from aerotact.datasets.force import generate_dataset, save_dataset

    try:
        if train <= 0 or test <= 0:
            raise _InputError(f"--train and --test must be positive, got {train} and {test}")
        if workers < 0:
            raise _InputError(f"--workers must be >= 0, got {workers}")
        if out.exists() and out.is_dir():
            raise _InputError(f"--out {str(out)!r} is a folder; give a file name such as force.h5")
        from aerotact.datasets.force import RigConfig

        rig = RigConfig(max_shear_fraction=max_shear_fraction)
        w = workers or (min(2, os.cpu_count() or 1) if train + test > 2000 else 1)
        t0 = time.perf_counter()
        with _progress_bar(train + test, "force dataset") as bar:
            ds = generate_dataset(train, test, seed, rig=rig, sensor_seed=sensor_seed, progress=bar.update,
                                  workers=w)
        out.parent.mkdir(parents=True, exist_ok=True)
        save_dataset(ds, out)
    except (ValueError, _InputError) as exc:
        _fail(exc)
    wall = time.perf_counter() - t0
    res = {"out": str(out), "n_train": train, "n_test": test, "seed": seed,
           "valid_fraction": float((ds.train.valid.sum() + ds.test.valid.sum()) / (train + test)),
           "wall_s": wall, "samples_per_s": (train + test) / wall}
    if as_json:
        _emit(res)
    else:
        typer.echo(f"wrote {out}: {train} train + {test} test presses in {wall:.1f} s", err=True)


@dataset_app.command("force-import")
def dataset_force_import(
    frames: Path = typer.Argument(..., help="Folder of frames or a video of your sensor."),
    labels: Path = typer.Argument(..., help="CSV: frame,t_s,fx_n,fy_n,fz_n[,texture] (docs/datasets.md)."),
    ref: Optional[Path] = typer.Option(None, "--ref", help="No-contact reference image (default: first frame)."),
    test_fraction: float = typer.Option(0.115, "--test-fraction", help="Last part of the recording kept for testing."),
    out: Path = typer.Option(..., "--out", help="HDF5 file to write."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Turn a real recording (frames + force CSV) into a force dataset for `train force`."""
    import numpy as np

    from aerotact.datasets.force import ForceDataset, load_recording, save_dataset

    try:
        if not 0 < test_fraction < 1:
            raise _InputError(f"--test-fraction must lie in (0, 1), got {test_fraction}")
        split, ref_px = load_recording(frames, labels, ref)
        n = len(split)
        k = int(round(n * (1 - test_fraction)))
        if k < 1 or k >= n:
            raise _InputError(f"{n} labelled frames cannot be split with --test-fraction {test_fraction}")

        ds = ForceDataset(split.subset(slice(0, k)), split.subset(slice(k, n)), ref_px,
                          {"source": "real", "frames": str(frames)},
                          {"source": "real recording", "labels": str(labels), "test_fraction": test_fraction})
        save_dataset(ds, out)
    except (ValueError, _InputError) as exc:
        _fail(exc)
    res = {"out": str(out), "n_train": k, "n_test": n - k, "valid_fraction": float(np.mean(split.valid))}
    if as_json:
        _emit(res)
    else:
        typer.echo(f"wrote {out}: {k} train + {n - k} test frames", err=True)


@train_app.command("force")
def train_force(
    data: Path = typer.Option(..., "--data", help="Force dataset (HDF5)."),
    model: str = typer.Option("knn", "--model", help="knn | knn_weighted | ridge | mlp"),
    out: Path = typer.Option(..., "--out", help="Model file to write."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Fit a force estimator on a dataset's training split (valid frames only)."""
    from aerotact.datasets.force import load_dataset
    from aerotact.perception.evaluate import train_force_model
    from aerotact.perception.force import ESTIMATORS

    try:
        if model not in ESTIMATORS:
            raise _InputError(f"unknown force estimator {model!r}; known: {', '.join(ESTIMATORS)}")
        r = train_force_model(load_dataset(data), model, out, str(data))
    except (ValueError, _InputError) as exc:
        _fail(exc)
    res = {k: r[k] for k in ("model", "out", "n_train", "fit_s", "test_rmse_n")}
    if as_json:
        _emit(res)
    else:
        typer.echo(f"trained {model} on {r['n_train']} presses in {r['fit_s']:.1f} s -> {out}", err=True)


@eval_app.command("force")
def eval_force(
    data: Path = typer.Option(..., "--data", help="Force dataset (HDF5); its test split is used."),
    model: Optional[Path] = typer.Option(None, "--model", help="Model file from `train force`."),
    compare: bool = typer.Option(False, "--compare", help="Train every estimator on the training split and compare them on the test split."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """RMSE of the 3-D force error (and per axis, MAE, single-frame latency) on the test split."""
    from aerotact.datasets.force import load_dataset
    from aerotact.perception.evaluate import fit_estimator, force_metrics, single_frame_ms
    from aerotact.perception.force import ESTIMATORS, load_model

    try:
        if (model is None) == (not compare):
            raise _InputError("give --model MODEL, or --compare to train and compare every estimator")
        ds = load_dataset(data)
        te, tr = ds.test, ds.train
        Xt, Ft = te.features[te.valid], te.forces[te.valid]
        if compare:
            typer.echo("training and evaluating: " + ", ".join(ESTIMATORS), err=True)
            rows = {}
            for name in ESTIMATORS:
                est = fit_estimator(name, tr.features[tr.valid], tr.forces[tr.valid], ds.reference_px)
                rows[name] = {"model": name, "n_train": int(tr.valid.sum()), "n_test": int(len(Xt)),
                              **force_metrics(est.predict(Xt).force, Ft),
                              "ms_per_sample": single_frame_ms(est, Xt)}
                typer.echo(f"  {name}: rmse {rows[name]['rmse_n']:.3f} N", err=True)
            res = {"models": rows, "best": min(rows, key=lambda k: rows[k]["rmse_n"]),
                   "n_invalid_test": int((~te.valid).sum())}
        else:
            est, header = load_model(model)
            if header["n_markers"] != len(ds.reference_px):
                raise _InputError(f"model tracks {header['n_markers']} markers, dataset {len(ds.reference_px)}")
            res = {"model": header["estimator"], "n_train": int(header["metadata"].get("n_train", -1)),
                   "n_test": int(len(Xt)), **force_metrics(est.predict(Xt).force, Ft),
                   "ms_per_sample": single_frame_ms(est, Xt), "n_invalid_test": int((~te.valid).sum())}
    except (ValueError, _InputError) as exc:
        _fail(exc)
    if as_json:
        _emit(res)
        return
    if compare:
        for name, r in res["models"].items():
            typer.echo(f"{name:13s} rmse {r['rmse_n']:.3f} N  mae {r['mae_n']:.3f} N  {r['ms_per_sample']:.3f} ms/frame")
    else:
        typer.echo(f"{res['model']}: rmse {res['rmse_n']:.3f} N on {res['n_test']} test presses "
                   f"(per axis {[round(v, 3) for v in res['rmse_xyz_n']]}), {res['ms_per_sample']:.3f} ms/frame")


@app.command()
def track(
    source: Path = typer.Argument(..., help="Video file or folder of frames; the first frame is the reference unless --ref."),
    ref: Optional[Path] = typer.Option(None, "--ref", help="No-contact reference image."),
    markers: int = typer.Option(39, "--markers", help="Markers tracked (the N nearest the centre)."),
    bgr: bool = typer.Option(False, "--bgr", help="Ignored for files (OpenCV decodes them); kept for symmetry."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for frames with displacement arrows and a video."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Track GelSight markers through a video or a folder of frames."""
    import time

    import cv2
    import numpy as np

    from aerotact.datasets.force import read_frames
    from aerotact.perception.markers import MarkerSource, MarkerTracker

    per_frame, ms = [], []
    lost = 0
    try:
        stream = read_frames(source)
        tracker = None
        writer = None
        if ref is not None:
            r = cv2.imread(str(ref), cv2.IMREAD_COLOR)
            if r is None:
                raise _InputError(f"cannot read reference image {str(ref)!r}")
            tracker = MarkerTracker(r[..., ::-1].copy(), n_markers=markers)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        k = 0
        for name, img in stream:
            if tracker is None:
                tracker = MarkerTracker(img, n_markers=markers)
                continue
            if img.shape[:2] != tuple(tracker.shape):
                raise _InputError(f"frame {name!r} is {img.shape[1]} x {img.shape[0]} px; the reference is "
                                  f"{tracker.shape[1]} x {tracker.shape[0]}")
            t0 = time.perf_counter()
            fld = tracker.update(img)
            ms.append((time.perf_counter() - t0) * 1e3)
            lost += int(np.count_nonzero(fld.source >= MarkerSource.INTERPOLATED))
            d = np.linalg.norm(fld.displacement_px, axis=1)
            per_frame.append({"index": k, "name": name, "mean_disp_px": float(d.mean()),
                              "max_disp_px": float(d.max()), "valid": bool(fld.frame_valid)})
            if out is not None:
                vis = img[..., ::-1].copy()
                for p0, p1, src in zip(fld.reference_px, fld.position_px, fld.source):
                    color = (0, 200, 0) if src == MarkerSource.TRACKED else (0, 0, 255)
                    a = tuple(int(round(v)) for v in p0)
                    b = tuple(int(round(v)) for v in p0 + 3.0 * (p1 - p0))
                    cv2.arrowedLine(vis, a, b, color, 1, cv2.LINE_AA, tipLength=0.25)
                cv2.imwrite(str(out / f"track_{k:05d}.png"), vis)
                if writer is None:
                    writer = cv2.VideoWriter(str(out / "track.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 30,
                                             (vis.shape[1], vis.shape[0]))
                writer.write(vis)
            k += 1
        if tracker is None:
            raise _InputError(f"{str(source)!r} holds no frames")
        if writer is not None:
            writer.release()
    except (ValueError, _InputError) as exc:
        _fail(exc)
    res = {"frames": len(per_frame), "markers_detected": int(tracker.grid.positions_px.shape[0]),
           "markers_tracked": tracker.n_markers, "lost_events": lost, "per_frame": per_frame,
           "ms_per_frame_median": float(np.median(ms)) if ms else None}
    if as_json:
        _emit(res)
        return
    typer.echo(f"{res['frames']} frames, {res['markers_detected']} markers detected, {res['markers_tracked']} tracked, "
               f"{lost} lost events, {res['ms_per_frame_median']} ms/frame")


def _fly_push_cli(seed, duration, out, force_source, force_ref, wall_tilt_deg, wind_mps, tactile_bias_n,
                  force_model, config, as_json, bias_state="both", tactile_noise="jitter",
                  live=(False, 8765, None)) -> None:
    import numpy as np

    from aerotact.config import ConfigError, save_config
    from aerotact.experiments.force_tracking import plot_traces
    from aerotact.sim.push import fly_push

    try:
        push, cfg = _push_config(force_source, force_ref, wall_tilt_deg, wind_mps, tactile_bias_n,
                                 force_model, config, bias_state, tactile_noise)
        kw = cli_logs.live_kwargs(*live)
        if out is not None and out.exists() and not out.is_dir():
            raise _InputError(f"--out {str(out)!r} exists and is not a folder")
        typer.echo(f"flying push ({force_source}, {force_ref:g} N) ...", err=True)
        with cli_logs.open_flight_log(out / "flight.mcap" if out else None, kw) as log:
            res = fly_push(push, cfg, seed=seed or 0, duration_s=duration, log=log)
    except KeyboardInterrupt:
        typer.echo("\ninterrupted; the flight log is closed and readable", err=True)
        raise typer.Exit(code=130) from None
    except (ConfigError, ValueError, KeyError, _InputError, FileNotFoundError) as exc:
        _fail(exc)
    m = {k: res.metrics[k] for k in _PUSH_KEYS}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "timeseries.npz", **res.data)
        plot_traces([res], out / "force.png", push.force.F_ref_n)
        save_config(cfg, out / "config.yaml")
        (out / "metrics.json").write_text(json.dumps(_jsonable({**res.metrics, "mission": res.mission}), indent=2) + "\n")
        typer.echo(f"wrote {out}", err=True)
    if as_json:
        _emit(m)
        return
    typer.echo(
        f"push ({m['force_source']}): force RMSE {m['force_rmse_n']:.3f} N, overshoot {m['force_overshoot_n']:.2f} N, "
        f"undershoot {m['force_undershoot_n']:.2f} N, in-plane position RMSE {m['pos_rmse_mm']:.2f} mm "
        f"(std {m['pos_std_mm']:.2f}), contact {m['contact_time_s']:.1f} s, real-time factor "
        f"{m['real_time_factor']:.1f}" + (f", ABORTED: {res.metrics['abort_reason']}" if m["aborted"] else "")
    )


experiment_app = typer.Typer(no_args_is_help=True, help="The paper's experiments.")
app.add_typer(experiment_app, name="experiment")


@experiment_app.command("force-tracking")
def experiment_force_tracking(
    seeds: int = typer.Option(10, "--seeds", help="Flights per force source."),
    force_ref: float = typer.Option(5.0, "--force-ref", help="Reference push force [N]."),
    wall_tilt_deg: float = typer.Option(0.0, "--wall-tilt-deg", help="Lean of the wall [deg]."),
    wind_mps: float = typer.Option(0.0, "--wind-mps", help="Mean gusting lateral wind [m/s]."),
    tactile_bias_n: float = typer.Option(0.0, "--tactile-bias-n", help="Extra push the tactile estimate reads [N]."),
    force_model: Path = typer.Option(DEFAULT_FORCE_MODEL, "--force-model", help="Tactile force model file."),
    bias_state: str = typer.Option("both", "--bias-state", help="Fused filter's bias states: both (F/T drift and tactile offset) | ft | tactile | none (the paper's filter)"),
    tactile_noise: str = typer.Option("jitter", "--tactile-noise", help="Fused filter's tactile noise: calibration (test RMSE) | estimator (per-frame spread) | jitter (measured in the contact)"),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for table.md, force_traces.png, results.json, logs/*.mcap."),
    config: Optional[Path] = ConfigOpt,
    live: bool = cli_logs.LiveOpt,
    live_port: int = cli_logs.LivePortOpt,
    pace: Optional[float] = cli_logs.PaceOpt,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Table II: F/T, tactile and fused force feedback on identical seeds and disturbances."""
    from aerotact.config import ConfigError
    from aerotact.experiments.force_tracking import plot_traces, run_force_tracking, table_markdown

    try:
        if seeds < 1:
            raise _InputError(f"--seeds must be >= 1, got {seeds}")
        push, cfg = _push_config("fused", force_ref, wall_tilt_deg, wind_mps, tactile_bias_n, force_model, config,
                                 bias_state, tactile_noise)
        from tqdm import tqdm

        kw = cli_logs.live_kwargs(live, live_port, pace)

        def logs(src, s):
            return cli_logs.open_flight_log(out / "logs" / f"push_{src}_seed{s}.mcap" if out else None, kw)

        with tqdm(total=3 * seeds, desc="force tracking", unit="flight", file=sys.stderr) as bar:
            summary, kept = run_force_tracking(push, seeds, cfg, progress=lambda _m: bar.update(1),
                                               log_factory=logs if (out or live) else None)
    except KeyboardInterrupt:
        typer.echo("\ninterrupted; the finished flight logs are closed and readable", err=True)
        raise typer.Exit(code=130) from None
    except (ConfigError, ValueError, _InputError, FileNotFoundError) as exc:
        _fail(exc)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text(table_markdown(summary) + "\n")
        plot_traces(kept, out / "force_traces.png", force_ref)
        (out / "results.json").write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
        typer.echo(f"wrote {out}", err=True)
    if as_json:
        keys = set(_PUSH_KEYS) - {"force_source"}
        res = {"seeds": seeds, "per_seed": [{k: r[k] for k in ("seed", *_PUSH_KEYS)} for r in summary["per_seed"]]}
        for src in ("ft", "tactile", "fused"):
            res[src] = {k: v for k, v in summary[src].items() if k.removesuffix("_std") in keys}
        _emit(res)
        return
    typer.echo(table_markdown(summary))


from aerotact import cli_texture  # noqa: E402  (uses the helpers above)

dataset_app.command("texture")(cli_texture.dataset_texture)
train_app.command("texture")(cli_texture.train_texture)
eval_app.command("texture")(cli_texture.eval_texture)

app.command("replay")(cli_logs.replay)

from aerotact import cli_demo  # noqa: E402  (uses cli_common and cli_logs)

app.command("demo")(cli_demo.demo)
experiment_app.command("texture-tour")(cli_demo.experiment_texture_tour)

from aerotact import cli_bench  # noqa: E402  (uses cli_common)

app.command("bench")(cli_bench.bench)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
