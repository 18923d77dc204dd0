"""The main job (``aerotact demo``, what ``make demo`` runs): the paper's experiments in
simulation, from nothing to a report.

Stages, each timed:

1. ``force_data``: the simulated tabletop calibration rig (``datasets.force``).
2. ``force_model``: the paper's kNN (K = 50) fitted on it, scored on the test presses.
3. ``texture_data``: GelSight frames of the six textures and no contact (``datasets.texture``).
4. ``texture_model``: ResNet18 trained on them, exported to ONNX and quantised to int8 (the
   network the tour flies, ``DemoProfile.tour_int8``), both scored on the test split.
5. ``force_tracking``: Table II: F/T, tactile and fused force feedback, ``seeds`` push
   flights each on identical seeds (``experiments.force_tracking``).
6. ``texture_tour``: the six-panel tour, twice per panel (``experiments.texture_recognition``).
7. ``report``: figures, ``report.md``, ``report.html``, ``metrics.json``.

Datasets and models live in a cache folder and are reused when their parameters match and
their checksums hold (``aerotact.app.cache``); every flight is logged as MCAP under
``<out>/logs``. Flights run in worker processes (one per core) unless a live view is asked for.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from aerotact.app.cache import ArtifactCache
from aerotact.files import staged_files
from aerotact.jsonable import jsonable
from aerotact.metadata import run_metadata

__all__ = ["DemoProfile", "PROFILES", "Progress", "run_demo", "DEFAULT_CACHE"]

DEFAULT_CACHE = Path("runs/cache")
PAPER_KNN_RMSE_N = 0.91  # paper, Sec. IV-A: kNN force RMSE on its calibration set


@dataclass(frozen=True)
class DemoProfile:
    """Sizes of one demo run.

    Attributes
    ----------
    name : str
    force_train, force_test : int
        Calibration presses (paper: 10,000 / 1,300).
    texture_per_class : int
        Training frames per texture class (paper: 3,000); val and test get a fifth each.
    texture_preset : str
        ``quick`` or ``paper`` (``perception.texture.TRAIN_PRESETS``).
    seeds : int
        Flights per force source in the Table II comparison (the issue asks >= 10 for claims).
    tour_passes : int
        Contacts per panel in the texture tour.
    snapshot_every : int
        Tour frames kept for the tactile strip (every n-th).
    push_force_time_s, tour_force_time_s : float
        Force control per push flight and per tour contact [s] (the issue: >= 10 s).
    tour_int8 : bool
        The tour recognises textures with the int8 network (``texture.quantize_onnx``, static
        ranges from 128 validation frames: the onboard choice, 4x faster than fp32 on one core
        at 64 x 80) rather than the fp32 export; both are evaluated on the test frames.
    tour_texture_batch : int
        The tour's ``onboard.texture.batch`` unless the user's configuration sets it: the same
        estimates bit for bit, each a few frames later. The tour alone on one core ran 1.1-1.2x
        faster at 4; in the demo, beside the pushes, the gain was within the noise
        (docs/performance.md, issue 18).
    texture_input_size : str, optional
        Network input ``"HxW"`` instead of the preset's. The quick demo trains the quick preset at
        48 x 64 (its own 64 x 80 costs 1.4x the training: the demo's 4 minutes; over five seeds
        98.3 % test accuracy against 98.8 % over six at 64 x 80; docs/performance.md, issue 18).
    """

    name: str
    force_train: int
    force_test: int
    texture_per_class: int
    texture_preset: str
    seeds: int
    tour_passes: int = 2
    snapshot_every: int = 15
    push_force_time_s: float = 12.0
    tour_force_time_s: float = 11.0
    tour_int8: bool = True
    tour_texture_batch: int = 4
    texture_input_size: str | None = None


PROFILES = {
    # the tour touches each panel once: one contact per texture, as in the paper
    "quick": DemoProfile("quick", 3000, 500, 200, "quick", 3, tour_passes=1, texture_input_size="48x64"),
    "paper": DemoProfile("paper", 10_000, 1300, 3000, "paper", 10),
}

STAGES = ("force_data", "force_model", "texture_data", "texture_model", "force_tracking", "texture_tour", "report")


class Progress:
    """What the demo tells its caller; the CLI draws bars, the default says nothing.

    ``stage(name, total, unit)`` starts a stage with ``total`` steps, ``advance(n)`` moves it,
    ``done(name, seconds)`` ends it, ``note(text)`` is a one-line message.
    """

    def stage(self, name: str, total: int | None, unit: str) -> None: ...

    def advance(self, n: int = 1) -> None: ...

    def done(self, name: str, seconds: float) -> None: ...

    def note(self, text: str) -> None: ...


# ----------------------------------------------------------------------------- build stages


def _builder(executor: str):
    """The executor a dataset builder gets: None (its own local pool of two processes) unless
    Ray is asked for."""
    from contextlib import nullcontext

    from aerotact.executor import make_executor

    return make_executor("ray", min(2, os.cpu_count() or 1)) if executor == "ray" else nullcontext(None)


def _force_stage(profile: DemoProfile, cache: ArtifactCache, progress: Progress, executor: str = "local") -> dict:
    from aerotact.datasets.force import generate_dataset, load_dataset, save_dataset
    from aerotact.perception.evaluate import train_force_model
    from aerotact.perception.force import load_model

    timing = {}
    params = {"n_train": profile.force_train, "n_test": profile.force_test, "seed": 0, "sensor_seed": 0,
              "code": _code_digest(*_FORCE_CODE)}
    t0 = time.perf_counter()
    progress.stage("force_data", profile.force_train + profile.force_test, "press")

    def build_data(tmp: Path) -> None:
        with _builder(executor) as ex:
            ds = generate_dataset(profile.force_train, profile.force_test, 0, progress=progress.advance,
                                  workers=min(2, os.cpu_count() or 1), executor=ex)
        save_dataset(ds, tmp)

    data_path, built = cache.get_or_build("force.h5", params, build_data, validate=load_dataset)
    if not built:
        progress.note(f"force dataset: reusing {data_path}")
    timing["force_data"] = time.perf_counter() - t0
    progress.done("force_data", timing["force_data"])

    t0 = time.perf_counter()
    progress.stage("force_model", None, "")
    ds = load_dataset(data_path)
    fit: dict = {}

    def build_model(tmp: Path) -> None:
        fit.update(train_force_model(ds, "knn", tmp, str(data_path)))

    model_params = {"data": cache.digest("force.h5"), "model": "knn", "code": _code_digest("aerotact.perception.force")}
    model_path, _ = cache.get_or_build("force_knn.force", model_params, build_model, validate=load_model)
    _, header = load_model(model_path)
    meta = header.get("metadata", {})
    timing["force_model"] = time.perf_counter() - t0
    progress.done("force_model", timing["force_model"])
    te = ds.test
    return {
        "timing": timing,
        "data": str(data_path),
        "model": str(model_path),
        "metrics": {"rmse_n": meta.get("test_rmse_n"), "rmse_xyz_n": meta.get("test_rmse_xyz_n"),
                    "n_train": int(meta.get("n_train", int(ds.train.valid.sum()))), "n_test": int(te.valid.sum()),
                    "estimator": "knn", "k": 50, "paper_rmse_n": PAPER_KNN_RMSE_N},
        "dataset": ds,
    }


def _code_digest(*modules: str) -> str:
    """SHA-256 of the source of the modules (and packages) that make an artifact, so a cached
    dataset or model is rebuilt when the code that made it changes, not only its parameters."""
    import hashlib
    import importlib.util

    h = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        origin = Path(spec.origin) if spec and spec.origin else None
        files = sorted(origin.parent.glob("*.py")) if origin and origin.name == "__init__.py" else [origin]
        for f in files:
            if f is not None and f.is_file():
                h.update(f.name.encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


# What each cached artifact is made by (its code digest is part of the cache parameters).
_FORCE_CODE = ("aerotact.datasets.force", "aerotact.sensors.gelsight", "aerotact.perception.markers")
_TEXTURE_CODE = ("aerotact.datasets.texture", "aerotact.sensors.gelsight")
_TRAIN_CODE = ("aerotact.perception.texture",)
# How the demo quantises its texture network (part of the model's cache key): static ranges from
# this many validation frames, drawn with this seed (texture.calibration_frames).
_INT8 = {"frames": 128, "seed": 0, "mode": "static"}


def _texture_stage(profile: DemoProfile, cache: ArtifactCache, progress: Progress, executor: str = "local") -> dict:
    from aerotact.configbase import with_fields
    from aerotact.datasets.texture import generate_dataset, load_dataset, save_dataset
    from aerotact.perception.texture import (
        TRAIN_PRESETS,
        OnnxTextureModel,
        TrainConfig,
        classification_metrics,
        calibration_frames,
        export_onnx,
        parse_input_size,
        predict_split,
        quantize_onnx,
        train_classifier,
    )
    from aerotact.perception.texture.train import _pick_device, resolve_precision

    timing = {}
    n = profile.texture_per_class
    nv = max(8, n // 5)
    params = {"per_class": n, "val_per_class": nv, "test_per_class": nv, "seed": 0,
              "code": _code_digest(*_TEXTURE_CODE)}
    t0 = time.perf_counter()
    progress.stage("texture_data", 7 * (n + 2 * nv), "frame")

    def build_data(tmp: Path) -> None:
        with _builder(executor) as ex:
            ds = generate_dataset(n, 0, nv, nv, progress=progress.advance, workers=min(2, os.cpu_count() or 1),
                                  executor=ex)
        save_dataset(ds, tmp)

    data_path, built = cache.get_or_build("texture.h5", params, build_data,
                                          validate=lambda p: load_dataset(p, ["test"]))
    if not built:
        progress.note(f"texture dataset: reusing {data_path}")
    timing["texture_data"] = time.perf_counter() - t0
    progress.done("texture_data", timing["texture_data"])

    t0 = time.perf_counter()
    preset = {**TRAIN_PRESETS[profile.texture_preset],
              **({"input_size": profile.texture_input_size} if profile.texture_input_size else {})}
    cfg = TrainConfig(input_size=parse_input_size(preset["input_size"]), epochs=preset["epochs"], lr=preset["lr"],
                      seed=0, num_threads=min(2, os.cpu_count() or 1), precision=preset.get("precision", "fp32"))
    ds = load_dataset(data_path)
    progress.stage("texture_model", cfg.epochs * len(ds["train"]), "frame")
    hist: dict = {}

    import hashlib

    import onnx
    import onnxruntime
    import torch

    # "auto" precision resolved on this machine: a model trained in bf16 is not reused for an fp32 run
    mparams = {"data": cache.digest("texture.h5"), "preset": profile.texture_preset, **preset,
               "precision": resolve_precision(cfg.precision, _pick_device(cfg.device)),
               "int8": {**_INT8, "onnx": onnx.__version__},
               "code": _code_digest(*_TRAIN_CODE), "torch": torch.__version__, "onnxruntime": onnxruntime.__version__}
    # The per-epoch checkpoint is named after everything the model depends on, so an interrupted
    # training resumes where it stopped (paper preset: ~9 min an epoch) and never on other data.
    key = hashlib.sha256(json.dumps(mparams, sort_keys=True).encode()).hexdigest()[:12]
    ckpt = cache.root / f"texture.{key}.ckpt"

    def build_model(tmp: Path) -> None:
        resume = ckpt.is_file() and _checkpoint_loads(ckpt)
        if resume:
            progress.note(f"texture training: resuming from {ckpt.name}")
        clf, h = train_classifier(ds["train"], ds["val"], with_fields(cfg, checkpoint=str(ckpt), resume=resume),
                                  ds.classes, ds.frame_shape, progress=progress.advance, log=progress.note)
        hist.update(h)
        clf.info["data"] = str(data_path)
        clf.save(tmp)
        export_onnx(clf, tmp.with_suffix(".onnx"))
        # The onboard network: int8 with static ranges from validation frames (texture.quantize_onnx).
        progress.note("texture model: int8 quantisation (128 validation frames)")
        fp32 = tmp.with_suffix(".onnx")
        cal, cal_ref = calibration_frames(ds["val"], _INT8["frames"], _INT8["seed"],
                                          referenced=OnnxTextureModel(fp32, 1).referenced)
        quantize_onnx(fp32, tmp.with_name("texture_int8.tmp.onnx"), cal, _INT8["mode"], reference=cal_ref)
        ckpt.unlink(missing_ok=True)

    def validate(p: Path) -> None:
        for f in ("texture.onnx", "texture_int8.onnx"):
            OnnxTextureModel(p.with_name(f), 1)

    pt_path, _ = cache.get_or_build("texture.pt", mparams, build_model,
                                    companions=("texture.onnx", "texture_int8.onnx"), validate=validate)
    onnx_path, int8_path = pt_path.with_suffix(".onnx"), pt_path.with_name("texture_int8.onnx")
    sp = ds["test"]
    test = {}
    for tag, path in (("fp32", onnx_path), ("int8", int8_path)):
        probs = predict_split(OnnxTextureModel(path, min(2, os.cpu_count() or 1)), sp)
        test[tag] = classification_metrics(sp.labels, probs.argmax(1), ds.classes)
    timing["texture_model"] = time.perf_counter() - t0
    progress.done("texture_model", timing["texture_model"])
    return {"timing": timing, "data": str(data_path), "model": str(pt_path), "onnx": str(onnx_path),
            "onnx_int8": str(int8_path),
            "metrics": {"test_accuracy": test["fp32"]["accuracy"], "test_accuracy_int8": test["int8"]["accuracy"],
                        "n_test": test["fp32"]["n"], "input_size": list(cfg.input_size),
                        "preset": profile.texture_preset, "precision": mparams["precision"],
                        "confusion_matrix": test["fp32"]["confusion_matrix"], "classes": list(ds.classes)}}


def _checkpoint_loads(path: Path) -> bool:
    """Whether a training checkpoint reads back as plain tensors and values (one cut short while
    being written, a foreign or a planted one does not: it is deleted and training starts over)."""
    from aerotact.perception.texture.train import load_checkpoint

    try:
        load_checkpoint(path)
        return True
    except ValueError:
        path.unlink(missing_ok=True)
        return False


# ----------------------------------------------------------------------------- flights


@dataclass
class _Job:
    kind: str  # "push" or "tour"
    config: object  # the flight's whole configuration (its seed and force source included)
    log_path: str = ""
    live: dict = field(default_factory=dict)  # FlightLog live keywords (live, live_port, pace)
    snapshot_every: int = 0

    @property
    def seed(self) -> int:
        return self.config.sim.seed


_WORKER: dict = {}


def _estimator(path: str):
    """One loaded force model per process (loading the kNN's 10k x 78 table takes ~0.2 s)."""
    if path not in _WORKER:
        from aerotact.onboard.build import load_force_estimator

        _WORKER[path] = load_force_estimator(path)
    return _WORKER[path]


def _run_job(job: _Job):
    """Fly one job (in a worker process or in-line); returns (job kind, seed, result, summary)."""
    from aerotact.experiments.texture_recognition import run_texture_tour
    from aerotact.logs import flight_log
    from aerotact.sim import fly

    cfg = job.config
    est = _estimator(cfg.onboard.tactile.force_model)
    with flight_log(job.log_path or None, **job.live) as log:
        if log is not None:
            log.metadata("flight", {"kind": job.kind, "force_source": cfg.onboard.force_source, "seed": str(job.seed)})
        if job.kind == "tour":
            summary, r = run_texture_tour(cfg, log=log, estimator=est, snapshot_every=job.snapshot_every)
            return job.kind, job.seed, r, summary
        r = fly("push", cfg, estimator=est, log=log)
        return job.kind, job.seed, r, None


def _run_jobs(jobs: list[_Job], workers: int, on_done: Callable, executor: str = "local") -> None:
    """Fly the jobs through the executor (``aerotact.executor``): one worker flies them here,
    in order; more, a process pool (``executor="local"``) or Ray (``"ray"``). Ctrl-C or a
    failed flight stops the workers (the pool gives a worker closing its log 15 s)."""
    from aerotact.executor import make_executor

    backend = "serial" if workers <= 1 and executor == "local" else executor
    with make_executor(backend, workers) as ex:
        for o in ex.map(_run_job, jobs):
            on_done(o.value)


# ----------------------------------------------------------------------------- main job


def run_demo(
    profile: DemoProfile | str = "quick",
    out: str | Path | None = None,
    cache_dir: str | Path = DEFAULT_CACHE,
    rebuild: bool = False,
    live: dict | None = None,
    workers: int | None = None,
    progress: Progress | None = None,
    layers: list[dict] | None = None,
    executor: str = "local",
) -> dict:
    """Run the whole demo; returns ``metrics.json``'s content (also written to ``out``).

    Parameters
    ----------
    profile : DemoProfile or ``"quick"`` / ``"paper"``
    out : path
        Report folder (must be empty or absent: the CLI checks; default ``runs/demo-<time>``).
    cache_dir : path
        Datasets and models; per profile in ``<cache_dir>/<profile>``.
    rebuild : bool
        Rebuild cached datasets and models.
    live : dict
        ``FlightLog`` live keywords (``live``, ``live_port``, ``pace``): stream every flight
        to a Foxglove WebSocket server (flights then run one at a time).
    workers : int
        Flight processes (default: one per core, at most 2; 1 with ``live``).
    layers : list of dict, optional
        Configuration layers (a user's file, partial nested dicts) for the flights: over the
        profile's timing and the lab realism profile (``sim.realism.EXPERIMENT_LAYER``), under the
        models the demo builds; ``realism: {profile: ideal}`` (``--realism ideal``) flies the ideal plant.
    executor : str
        Where the flights and the dataset chunks run (``aerotact.executor``): ``local`` (a
        process pool on this machine, the default) or ``ray`` (a local Ray runtime of
        ``workers`` CPUs).
    """
    from aerotact.app.report import write_report
    from aerotact.config import build_config
    from aerotact.experiments.force_tracking import summarise
    from aerotact.onboard.config import FORCE_SOURCES
    from aerotact.sim.realism import EXPERIMENT_LAYER
    from aerotact.sim.scenarios import tour_config

    if isinstance(profile, str) and profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; known: {', '.join(PROFILES)}")
    prof = PROFILES[profile] if isinstance(profile, str) else profile
    progress = progress or Progress()
    layers = [EXPERIMENT_LAYER, *(layers or [])]  # the lab plant unless the layers say otherwise
    # the user's settings are checked before anything is built (a bad field fails in seconds, not
    # after the datasets and models)
    build_config(*layers)
    tour_config(*layers, passes=prof.tour_passes)
    if prof.texture_input_size is not None:
        from aerotact.perception.texture import parse_input_size

        try:
            parse_input_size(prof.texture_input_size)
        except ValueError as exc:
            raise ValueError(f"profile {prof.name!r}: texture_input_size: {exc}") from None
    out = Path(out or f"runs/demo-{time.strftime('%Y%m%d-%H%M%S')}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(exist_ok=True)
    cache = ArtifactCache(Path(cache_dir) / prof.name, rebuild)
    t_all = time.perf_counter()
    timing: dict = {}

    force = _force_stage(prof, cache, progress, executor)
    timing.update(force.pop("timing"))
    tex = _texture_stage(prof, cache, progress, executor)
    timing.update(tex.pop("timing"))

    # The profile's timing under the user's layers, the models the demo built over them. The
    # fused filter is ours (the defaults: both bias states, the tactile noise measured in the
    # contact; docs/force_control.md has the ablation against the paper's).
    force_model = {"onboard": {"tactile": {"force_model": force["model"]}}}
    cfg = build_config({"onboard": {"mission": {"force_time_s": prof.push_force_time_s}}}, *layers, force_model,
                       {"onboard": {"texture": {"model": ""}}})
    tour_cfg = tour_config({"onboard": {"mission": {"force_time_s": prof.tour_force_time_s},
                                        "texture": {"batch": prof.tour_texture_batch}}}, *layers,
                           force_model, {"onboard": {"force_source": "fused",
                                       "texture": {"model": tex["onnx_int8" if prof.tour_int8 else "onnx"]}}},
                           passes=prof.tour_passes)
    live = dict(live or {})
    w = 1 if live.get("live") else (workers or max(1, min(2, os.cpu_count() or 1)))
    jobs = [_Job("tour", tour_cfg.with_updates(sim={"seed": 0}), str(out / "logs" / "texture_tour.mcap"), live,
                 prof.snapshot_every)]
    for src in FORCE_SOURCES:
        for s in range(prof.seeds):
            jobs.append(_Job("push", cfg.with_updates(onboard={"force_source": src}, sim={"seed": s}),
                             str(out / "logs" / f"push_{src}_seed{s}.mcap"), live))
    per_seed, kept, tour, wall_push = [], {}, {}, []
    t0 = time.perf_counter()
    progress.stage("flights", len(jobs), "flight")

    def on_done(res) -> None:
        kind, seed, r, summary = res
        if kind == "tour":
            tour.update(result=r, summary=summary)
            timing["texture_tour"] = r.wall_s
        else:
            wall_push.append(r.wall_s)
            per_seed.append({"seed": seed, **r.metrics})
            if seed == 0:
                kept[r.force_source] = r
        progress.advance(1)

    _run_jobs(jobs, w, on_done, executor)
    flights_s = time.perf_counter() - t0
    progress.done("flights", flights_s)
    per_seed.sort(key=lambda r: (FORCE_SOURCES.index(r["force_source"]), r["seed"]))
    ft_summary = summarise(per_seed, prof.seeds)
    # The flights run side by side: "flights" is the stage's wall time; the two experiments'
    # entries are the summed wall time of their own flights (their cost on one core).
    timing["flights"] = flights_s
    timing["force_tracking"] = float(sum(wall_push))

    t0 = time.perf_counter()
    progress.stage("report", None, "")
    tour_summary = dict(tour["summary"])
    metrics = {
        "profile": asdict(prof),
        "force_estimation": force["metrics"],
        "texture_classifier": {k: v for k, v in tex["metrics"].items() if k != "confusion_matrix"},
        "force_tracking": ft_summary,
        "texture_tour": tour_summary,
        "timing": timing,
        "artifacts": {"force_model": force["model"], "texture_model": tex["onnx"],
                      "texture_model_int8": tex["onnx_int8"],
                      "tour_texture_model": tex["onnx_int8" if prof.tour_int8 else "onnx"],
                      "texture_model_torch": tex["model"],
                      "datasets": {"force": force["data"], "texture": tex["data"]},
                      "cache_notes": cache.notes,
                      "logs": sorted(str(p) for p in (out / "logs").glob("*.mcap"))},
        "versions": run_metadata(),
    }
    timing["total_s"] = time.perf_counter() - t_all  # before the report; updated after it
    with staged_files(out) as stage:  # each report file moved into place when all are written
        write_report(stage, metrics, kept=[kept[s] for s in FORCE_SOURCES if s in kept], tour=tour["result"],
                     force_dataset=force["dataset"], force_model=force["model"], texture_eval=tex["metrics"],
                     config=cfg)
        timing["report"] = time.perf_counter() - t0
        timing["total_s"] = time.perf_counter() - t_all
        progress.done("report", timing["report"])
        (stage / "metrics.json").write_text(json.dumps(jsonable(metrics), indent=1) + "\n")
    return metrics


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run `aerotact demo`")
