"""``aerotact sweep SPEC.yaml --out DIR``: a Monte Carlo sweep of flights over any fields of
the configuration tree and seeds, on Ray (a local runtime by default; ``--address`` joins a
cluster) or a local process pool (``--backend local``); docs/sweeps.md.

Everything that can be wrong in the input (the spec, a field path, a value, a model file, the
output folder, the cluster address) is refused with one ``error: ...`` line and exit status 2
before any flight. ``--json`` prints ``{"flights", "done", "skipped", "failed", "wall_s",
"results", ...}``; the progress bar goes to stderr. Ctrl-C (or SIGTERM) cancels the flights still
running, keeps the rows finished (``results.parquet``) and exits with status 130; the rerun resumes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

import typer

from aerotact.cli.common import ForceOpt, InputError, JsonOpt, emit, progress_bar, user_errors

__all__ = ["sweep"]

MAX_WORKERS = 1024


def _check_dir(out: Path, force: bool) -> None:
    """DIR: absent, empty, a sweep's own folder (its results or its spec.yaml: resumed), or
    anything with --force."""
    from aerotact.cli.common import check_out
    from aerotact.sweep.run import RESULTS

    if out.is_dir() and ((out / RESULTS).is_file() or (out / "spec.yaml").is_file()):
        check_out(out, True)  # a sweep's folder: resumed (--force: started over)
        return
    check_out(out, force)


@contextmanager
def _term_as_interrupt() -> Iterator[None]:
    """While the flights run, SIGTERM (a batch system's time limit, `kill`) stops the sweep as
    Ctrl-C does: the flights running are cancelled, the finished rows written."""
    import signal
    import threading

    def stop(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _with_realism(s, profile: str):
    """The spec with ``realism.profile`` fixed (``--realism``)."""
    from aerotact.sim.realism import PROFILES

    if profile not in PROFILES:
        raise InputError(f"unknown --realism {profile!r}; known: {', '.join(PROFILES)}")
    if "realism.profile" in s.grid:
        raise InputError("--realism fixes realism.profile, which the spec's grid varies; give one of the two")
    return s.model_copy(update={"set": {**s.set, "realism.profile": profile}})


def sweep(
    spec: Path = typer.Argument(..., help="Sweep spec (YAML; docs/sweeps.md).", show_default=False),
    out: Path = typer.Option(..., "--out", help="Folder for results.parquet, summary.md, fig_*.png, spec.yaml, "
                             "logs/ (a sweep's folder is resumed)."),
    address: Optional[str] = typer.Option(None, "--address", help="Ray cluster to join: auto (one started on this "
                                          "machine with `ray start --head`), HOST:PORT or ray://HOST:PORT; default: "
                                          "a local Ray runtime of --workers CPUs."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Flights at a time (default: this machine's CPUs; "
                                          "on a cluster: its CPUs)."),
    backend: str = typer.Option("ray", "--backend", help="ray | local (a process pool on this machine, no Ray)."),
    retries: int = typer.Option(2, "--retries", help="Retries of a flight lost to a transient error (a worker that "
                                "died, OSError, MemoryError)."),
    force_model: Optional[Path] = typer.Option(None, "--force-model", help="Tactile force model, instead of the "
                                               "spec's models.force (default: onboard.tactile.force_model)."),
    texture_model: Optional[Path] = typer.Option(None, "--texture-model", help="Texture model (.onnx or .pt), "
                                                 "instead of the spec's models.texture."),
    realism: Optional[str] = typer.Option(None, "--realism", help="How real the simulated plant is: ideal (the "
                                          "vehicle is its model) | lab (model error, Dryden air, rotor and wall "
                                          "aerodynamics, timing; docs/realism.md). Sets realism.profile for every "
                                          "flight (as the spec's set)."),
    logs: bool = typer.Option(False, "--logs", help="Write each flight's MCAP log to DIR/logs/."),
    no_figures: bool = typer.Option(False, "--no-figures", help="Write summary.md without the figures."),
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """A sweep of flights over a grid and random draws of config fields and seeds, on Ray."""
    import shutil

    from aerotact.executor import ExecutorError, SerialExecutor, check_address, make_executor
    from aerotact.sweep import load_spec, prepare, run_sweep, write_summary
    from aerotact.sweep.run import RESULTS

    ex = None
    with user_errors(interrupted=f"the finished flights are in {out / RESULTS}; rerun the same command to resume"):
        try:
            if backend not in ("ray", "local"):
                raise InputError(f"--backend {backend!r}; allowed: ray, local")
            if workers is not None and not 1 <= workers <= MAX_WORKERS:
                raise InputError(f"--workers must be in 1..{MAX_WORKERS}, got {workers}")
            if not 0 <= retries <= 10:
                raise InputError(f"--retries must be in 0..10, got {retries}")
            if address is not None and backend != "ray":
                raise InputError(f"--address {address!r} joins a Ray cluster; it needs --backend ray")
            _check_dir(out, force)
            s = load_spec(spec)
            if force_model is not None or texture_model is not None:
                from aerotact.sweep.spec import ModelsSpec

                s = s.model_copy(update={"models": ModelsSpec(force=force_model or s.models.force,
                                                              texture=texture_model or s.models.texture)})
            if realism is not None:
                s = _with_realism(s, realism)
            p = prepare(s, out, force=force)
            check_address(address)
            # nothing left to fly (a rerun of a finished sweep): no runtime to start
            ex = make_executor(backend, workers, address, retries) if p.todo else SerialExecutor()
        except ExecutorError as err:
            raise InputError(str(err)) from None
        if force and (out / RESULTS).exists():
            (out / RESULTS).unlink()
            if (out / "logs").is_dir():
                shutil.rmtree(out / "logs")
        out.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(spec, out / "spec.yaml") if spec.resolve() != (out / "spec.yaml").resolve() else None
        typer.echo(f"sweep: {len(p.flights)} flights, {len(p.flights) - len(p.todo)} already done; "
                   f"{ex.name} backend, {ex.workers} at a time", err=True)
        with _term_as_interrupt(), ex, progress_bar(len(p.todo), "sweep", unit="flight", mininterval=0.5) as bar:
            def tick(row: dict) -> None:
                bar.update(1)
                if row["status"] != "done":
                    bar.write(f"  failed: flight {row['index']} (seed {row['seed']}): {row['error']}")

            res = run_sweep(p, ex, progress=tick, logs=logs)
        summ = write_summary(res["rows"], s, p.metrics, out, figures=not no_figures)
    body = {k: res[k] for k in ("flights", "done", "skipped", "failed", "wall_s", "results")}
    body.update(summary=summ["summary"], figures=summ["figures"], backend=ex.name if p.todo else backend,
                workers=ex.workers if p.todo else 0)
    if as_json:
        emit(body)
    else:
        typer.echo(f"{body['flights']} flights: {body['done']} done, {body['skipped']} skipped, {body['failed']} "
                   f"failed in {body['wall_s']:.1f} s; {body['results']}, {body['summary']}")
