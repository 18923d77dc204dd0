"""Running a sweep: its flights through an executor (Ray by default), one row per flight in a
Parquet file that a rerun resumes.

:func:`prepare` does everything that can fail before a flight: it reads the models once
(their bytes and SHA-256; each is loaded here too, so a bad file is refused now), expands the
spec into its flights with their resolved configurations (``sweep.spec.expand``) and reads the
rows already in ``DIR/results.parquet``. :func:`run_sweep` then flies what is missing: each
flight one task carrying its configuration and seed, the models' bytes shared once
(``ray.put``) and loaded once per worker process, failures recorded as rows (``status``
``failed`` with the error), never dropped. Rows are written as they come (the file rewritten
atomically at most every ``FLUSH_S`` seconds and at the end, Ctrl-C included), so an
interrupted sweep keeps its finished flights, and the rerun skips every row whose
``config_hash`` is already there as ``done`` (a failed row is flown again and replaced).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
import os
import socket
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aerotact.sweep.spec import Flight, SpecError, SweepSpec, expand, flight_metrics_keys

__all__ = ["Prepared", "prepare", "run_sweep", "fly_task", "read_rows", "RESULTS", "FLUSH_S", "BASE_COLUMNS"]

RESULTS = "results.parquet"
FLUSH_S = 2.0
# columns of every row besides the factors and the metrics
BASE_COLUMNS = ("flight", "index", "cell", "draw", "seed", "status", "error", "wall_s", "cpu_s", "maxrss_mb",
                "node", "git_commit", "config_hash", "finished_at", "log")


@dataclass
class Prepared:
    """A sweep ready to fly: its flights, the models to share, the rows already present."""

    spec: SweepSpec
    out: Path
    flights: list[Flight]
    shared: dict[str, Any]
    models: dict[str, str]  # kind -> absolute path
    checksums: dict[str, str]  # kind -> sha256
    rows: list[dict] = field(default_factory=list)  # rows of results.parquet before this run
    metrics: tuple[str, ...] = ()

    @property
    def todo(self) -> list[Flight]:
        done = {r["config_hash"] for r in self.rows if r.get("status") == "done"}
        return [f for f in self.flights if f.hash not in done]


def _model_paths(spec: SweepSpec) -> dict[str, str]:
    """The models a flight of ``spec`` needs: the spec's, else the configuration's own."""
    from aerotact.sim.scenarios import get_scenario
    from aerotact.sweep.spec import _configure, base_layers

    if not get_scenario(spec.flight).contact:
        return {}
    try:  # the flight's own configuration under the grid (a tour brings its texture model)
        cfg = _configure(spec, base_layers(spec, {}))
    except ValueError as err:
        raise SpecError(f"the base configuration: {str(err).removeprefix('invalid configuration: ')}") from None
    out = {"force": str(spec.models.force or cfg.onboard.tactile.force_model)}
    if spec.flight == "texture_tour":
        tex = spec.models.texture or cfg.onboard.texture.model
        if not str(tex):
            raise SpecError("a texture_tour sweep needs a texture model: models: {texture: PATH} (.onnx or .pt)")
        out["texture"] = str(tex)
    for k, p in out.items():
        where = f"models.{k}" if getattr(spec.models, k) is not None else (
            "onboard.tactile.force_model" if k == "force" else "onboard.texture.model")
        if not Path(p).is_file():
            raise SpecError(f"{where}: the {k} model {p!r} does not exist (train one with `aerotact train {k}`, "
                            "or give models: {" + k + ": PATH})")
        out[k] = str(Path(p).absolute())
    return out


def _read_models(paths: dict[str, str]) -> tuple[dict, dict]:
    """The models' bytes and checksums; each loaded once here, so a bad file fails now."""
    from aerotact.onboard.build import load_force_estimator

    shared, sums = {}, {}
    for k, p in paths.items():
        data = Path(p).read_bytes()
        sums[k] = hashlib.sha256(data).hexdigest()
        shared[k] = {"bytes": data, "sha256": sums[k], "suffix": Path(p).suffix}
    if "force" in paths:
        load_force_estimator(paths["force"])
    if "texture" in paths:
        from aerotact.config import Config
        from aerotact.onboard.build import load_texture_recognizer

        load_texture_recognizer(paths["texture"], Config().onboard.texture)
    return shared, sums


def read_rows(path: Path) -> list[dict]:
    """The rows of a results file (``SpecError`` naming it when it is not one)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as err:
        raise SpecError(f"{str(path)!r} is not a readable Parquet results file ({err}); move it away or pass "
                        "--force to start the sweep over") from None
    missing = [c for c in ("config_hash", "status") if c not in table.column_names]
    if missing:
        raise SpecError(f"{str(path)!r} is not a sweep's results file (no {', '.join(missing)} column); move it "
                        "away or pass --force")
    return table.to_pylist()


def prepare(spec: SweepSpec, out: str | Path, force: bool = False) -> Prepared:
    """Everything before the first flight (module docstring). ``out`` must be absent, empty,
    or a sweep's folder (resumed); ``force`` discards its rows and starts over."""
    out = Path(out)
    models = _model_paths(spec)
    shared, sums = _read_models(models)
    flights = expand(spec, models, sums)
    rows: list[dict] = []
    res = out / RESULTS
    if res.exists() and not force:
        rows = read_rows(res)
    metrics = tuple(spec.metrics) if spec.metrics is not None else flight_metrics_keys(spec.flight)
    return Prepared(spec, out, flights, shared, models, sums, rows, metrics)


# ----------------------------------------------------------------------------- in the worker

_LOADED: dict[str, Any] = {}


def _model_file(entry: dict) -> str:
    """The shared model's bytes as a file of this worker (once per process and checksum)."""
    key = "file:" + entry["sha256"]
    if key not in _LOADED:
        folder = Path(tempfile.gettempdir()) / "aerotact-sweep-models"
        folder.mkdir(exist_ok=True)
        p = folder / f"{entry['sha256'][:16]}{entry['suffix']}"
        if not p.is_file():
            tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
            tmp.write_bytes(entry["bytes"])
            os.replace(tmp, p)
        _LOADED[key] = str(p)
    return _LOADED[key]


def _force_estimator(shared: dict):
    entry = shared.get("force")
    if entry is None:
        return None
    key = "force:" + entry["sha256"]
    if key not in _LOADED:
        from aerotact.onboard.build import load_force_estimator

        _LOADED[key] = load_force_estimator(_model_file(entry))
    return _LOADED[key]


def _plain(v: Any) -> Any:
    if isinstance(v, (bool, int, str)) or v is None:
        return v
    if isinstance(v, float):
        return v
    try:
        import numpy as np

        if isinstance(v, np.generic):
            return v.item()
    except ImportError:  # pragma: no cover
        pass
    return json.dumps(v, default=str)


def fly_task(task: dict, shared: dict) -> dict:
    """Fly one flight of a sweep (in a worker): ``task`` = ``{"flight", "config", "log"}``;
    returns its metrics (plain values) and the worker's host name."""
    from aerotact.logs import flight_log

    cfg = task["config"]
    est = _force_estimator(shared)
    with flight_log(task.get("log") or None) as log:
        if log is not None:
            log.metadata("flight", {"kind": task["flight"], "seed": str(cfg.sim.seed), "config_hash": task["hash"]})
        if task["flight"] == "texture_tour":
            from aerotact.experiments.texture_recognition import run_texture_tour
            from aerotact.onboard.build import load_texture_recognizer

            tex = load_texture_recognizer(_model_file(shared["texture"]), cfg.onboard.texture)
            summary, r = run_texture_tour(cfg, log=log, estimator=est, texture=tex)
            metrics = {**r.metrics, **{k: summary.get(k) for k in ("accuracy_per_step", "accuracy_post_contact",
                                                                     "time_to_correct_s_median", "contacts_reached")}}
        else:
            from aerotact.sim.scheduler import fly

            metrics = fly(task["flight"], cfg, estimator=est, log=log).metrics
    return {"metrics": {k: _plain(v) for k, v in metrics.items()}, "node": socket.gethostname()}


# ----------------------------------------------------------------------------- rows


def _row(p: Prepared, f: Flight, outcome, commit: str, log: str) -> dict:
    row: dict[str, Any] = {"flight": p.spec.flight, "index": f.index, "cell": f.cell, "draw": f.draw, "seed": f.seed}
    row.update({k: _plain(v) for k, v in f.values.items()})
    value = outcome.value or {}
    got = value.get("metrics", {})
    for m in p.metrics:
        row[m] = got.get(m, "" if m.endswith("_reason") else None) if outcome.ok else None
    row.update(status="done" if outcome.ok else "failed", error=outcome.error, wall_s=_nan(outcome.wall_s),
               cpu_s=_nan(outcome.cpu_s), maxrss_mb=_nan(outcome.maxrss_mb), node=value.get("node", ""),
               git_commit=commit, config_hash=f.hash,
               finished_at=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"), log=log)
    return row


def _nan(x: float) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def _write(path: Path, rows: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from aerotact.files import atomic_path

    cols: list[str] = []
    for r in rows:  # every row gets every column (a factor or metric another spec had: null)
        cols.extend(k for k in r if k not in cols)
    table = pa.Table.from_pylist([{c: r.get(c) for c in cols} for r in rows])
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def run_sweep(p: Prepared, executor, progress: Callable[[dict], None] | None = None, logs: bool = False,
              fly_fn: Callable = fly_task) -> dict:
    """Fly ``p.todo`` through ``executor`` (``aerotact.executor``), writing
    ``p.out/results.parquet`` as rows come. ``progress(row)`` after each flight. ``fly_fn``:
    the task function (``fly_task``; a test may wrap it).

    Returns ``{"flights", "done", "skipped", "failed", "wall_s", "results", "rows"}``:
    ``done``/``failed`` count this run's flights, ``skipped`` those already done, ``rows``
    every row of this spec's flights (the summary's input). On Ctrl-C the rows so far are
    written and ``KeyboardInterrupt`` propagates.
    """
    from aerotact.metadata import run_metadata

    t0 = time.perf_counter()
    p.out.mkdir(parents=True, exist_ok=True)
    todo = p.todo
    todo_hashes = {f.hash for f in todo}
    # failed rows of flights flown again are replaced; every other row stays
    kept = [r for r in p.rows if r.get("config_hash") not in todo_hashes]
    new: list[dict] = []
    commit = run_metadata().get("git_commit") or ""
    res = p.out / RESULTS
    log_dir = p.out / "logs"
    tasks = [{"flight": p.spec.flight, "config": f.config, "hash": f.hash,
              "log": str(log_dir / f"{f.name}.mcap") if logs else ""} for f in todo]
    last = time.perf_counter()
    n_done = n_failed = 0
    try:
        for o in executor.map(fly_fn, tasks, shared=p.shared, errors="record"):
            f = todo[o.index]
            row = _row(p, f, o, commit, tasks[o.index]["log"])
            new.append(row)
            n_done += o.ok
            n_failed += not o.ok
            if progress is not None:
                progress(row)
            if time.perf_counter() - last > FLUSH_S:
                _write(res, kept + new)
                last = time.perf_counter()
    finally:
        if new or (kept and not res.exists()):  # nothing flown and nothing before: no file yet
            _write(res, kept + new)
    mine = {f.hash for f in p.flights}
    rows = [r for r in kept + new if r.get("config_hash") in mine]
    order = {f.hash: f.index for f in p.flights}
    rows.sort(key=lambda r: order[r["config_hash"]])
    return {"flights": len(p.flights), "done": n_done, "skipped": len(p.flights) - len(todo), "failed": n_failed,
            "wall_s": time.perf_counter() - t0, "results": str(res), "rows": rows}
