"""The texture path: ``dataset texture``, ``train texture``, ``eval texture``, ``classify``.

``--json`` prints exactly one JSON object on stdout; progress bars (tqdm) and messages go to
stderr; bad input prints ``error: ...`` on stderr and exits with status 2. ``--out`` is checked
before any work (an existing file, or a non-empty folder, only with ``--force``); files are
written atomically.

Presets (``train texture --preset``): ``paper`` = 120 x 160 input, 3 epochs, lr 2e-3 (3,000
frames per class); ``quick`` = 64 x 80 input, 14 epochs, lr 1e-3, for ``dataset texture
--per-class 200`` (the demo: about 12.5 s per epoch, 2.9 min, on 2 idle CPU cores).
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import typer

from aerotact.cli.common import (
    ForceOpt,
    InputError,
    JsonOpt,
    check_out,
    check_out_file,
    emit,
    fail,
    jsonable,
    progress_bar,
)

__all__ = ["classify", "dataset_texture", "train_texture", "eval_texture"]


def _bar(total: int, desc: str):
    return progress_bar(total, desc, unit="frame", mininterval=1.0)


def dataset_texture(
    per_class: int = typer.Option(3000, "--per-class", help="Training frames per class (paper: 3,000)."),
    val_per_class: Optional[int] = typer.Option(None, "--val-per-class", help="Default: per-class / 5 (at least 8)."),
    test_per_class: Optional[int] = typer.Option(None, "--test-per-class", help="Default: per-class / 5 (at least 8)."),
    seed: int = typer.Option(0, "--seed", min=0, help="Dataset seed (splits use disjoint streams of it)."),
    workers: int = typer.Option(1, "--workers", help="Processes."),
    encoding: str = typer.Option("jpeg", "--encoding", help="jpeg (q95, ~26 kB/frame) | png (lossless, ~125 kB)."),
    sensor_seeds: str = typer.Option("0,1,2,3", "--sensor-seeds", help="Simulated sensor instances, comma-separated."),
    panels: int = typer.Option(4, "--panels", help="Panel instances per texture and split."),
    backgrounds: Optional[str] = typer.Option(
        None, "--backgrounds", help="Real no-contact backgrounds to lay simulated contacts on, comma-separated: "
        "taxim:gelsight_mini, taxim:gelsight (the taxim package's real sensors) or a folder of your sensor's "
        "no-contact PNG/JPEG frames. Leave the sensor you validate on out."),
    background_fraction: float = typer.Option(0.25, "--background-fraction", help="Fraction of frames laid on "
                                              "--backgrounds (docs/texture.md: at 0.5 one held-out sensor failed)."),
    indenters: float = typer.Option(0.0, "--indenters", help="Untextured ball presses per split, as a multiple of "
                                    "the frames per class (1: as many as a class), labelled contact-only: training "
                                    "asks of them 'not none' (docs/texture.md, 'Untextured contact'). 0: none."),
    no_sensor_variation: bool = typer.Option(False, "--no-sensor-variation", help="Every simulated sensor with the "
                                             "default marker layout (no spacing/size/darkness/missing variation)."),
    out: Path = typer.Option(..., "--out", help="HDF5 file to write."),
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Simulate GelSight frames of the 7 texture classes (train/val/test with disjoint seeds)."""
    from aerotact.datasets.texture import TextureGenConfig, generate_dataset, save_dataset
    from aerotact.datasets.texture.generate import n_indenters
    from aerotact.limits import MAX_FRAMES_PER_CLASS

    try:
        for name, v in (("--per-class", per_class), ("--val-per-class", val_per_class),
                        ("--test-per-class", test_per_class)):
            if v is not None and v <= 0:
                raise InputError(f"{name} must be positive, got {v}")
            if v is not None and v > MAX_FRAMES_PER_CLASS:
                raise InputError(f"{name} {v} is more than {MAX_FRAMES_PER_CLASS:,} frames per class (the dataset is "
                                 "held in memory before it is written: 5 GB at that size; aerotact.limits); the paper "
                                 "uses 3,000")
        if workers < 1:
            raise InputError(f"--workers must be >= 1, got {workers}")
        check_out_file(out, force, example=" such as texture.h5")
        try:
            sensors = tuple(int(v) for v in sensor_seeds.split(",") if v.strip())
        except ValueError:
            raise InputError(f"--sensor-seeds {sensor_seeds!r} must be integers separated by commas") from None
        if not sensors or min(sensors) < 0:
            raise InputError(f"--sensor-seeds {sensor_seeds!r} must be one or more integers >= 0 separated by commas")
        if not (math.isfinite(background_fraction) and 0 <= background_fraction <= 1):
            raise InputError(f"--background-fraction {background_fraction:g} must be a fraction in [0, 1]")
        if not (math.isfinite(indenters) and 0 <= indenters <= 10):
            raise InputError(f"--indenters {indenters:g} must be a multiple of the frames per class in [0, 10]")
        bgs = tuple(v.strip() for v in (backgrounds or "").split(",") if v.strip())
        from aerotact.datasets.texture import load_backgrounds

        load_backgrounds(bgs)  # a bad source fails here, before any frame is simulated
        cfg = TextureGenConfig(encoding=encoding, sensor_seeds=sensors, n_panels=panels, backgrounds=bgs,
                               background_fraction=background_fraction, sensor_variation=not no_sensor_variation,
                               indenters=indenters)
        nv = val_per_class or max(8, per_class // 5)
        nt = test_per_class or max(8, per_class // 5)
        total = sum(7 * n + n_indenters(cfg, n) for n in (per_class, nv, nt))
        t0 = time.perf_counter()
        with _bar(total, "texture dataset") as bar:
            ds = generate_dataset(per_class, seed, nv, nt, config=cfg, progress=bar.update, workers=workers)
        gen_s = time.perf_counter() - t0
        save_dataset(ds, out)
    except (ValueError, InputError) as exc:
        fail(exc)
    wall = time.perf_counter() - t0
    res = {"out": str(out), "per_class": {k: int(v) for k, v in ds.meta["per_class"].items()},
           "indenters": ds.meta["indenters"], "seed": seed,
           "frames": total, "wall_s": wall, "frames_per_s": total / gen_s, "bytes": out.stat().st_size,
           "split_seeds": ds.meta["split_seeds"]}
    if as_json:
        emit(res)
    else:
        typer.echo(f"wrote {out}: {total} frames in {wall:.1f} s ({total / gen_s:.0f} frames/s)", err=True)


def train_texture(
    data: Path = typer.Option(..., "--data", help="Texture dataset: HDF5 file, or an ImageFolder tree of real frames."),
    out: Path = typer.Option(..., "--out", help="Model file to write (.pt); the ONNX export goes beside it."),
    force: bool = ForceOpt,
    preset: str = typer.Option("paper", "--preset", help="paper (120x160, 3 epochs: 99.8 % on the 3,000-per-class set, docs/texture.md) | quick (64x80, 14 epochs)."),
    epochs: Optional[int] = typer.Option(None, "--epochs", help="Default: from the preset."),
    input_size: Optional[str] = typer.Option(None, "--input-size", help="H x W, e.g. 240x320, 120x160, 96x128."),
    batch_size: int = typer.Option(32, "--batch-size"),
    lr: Optional[float] = typer.Option(None, "--lr", help="Peak learning rate (one-cycle); default from the preset."),
    patience: int = typer.Option(3, "--patience", help="Early stopping on val accuracy, counted once the one-cycle "
                                 "rate is below half its peak (0: off)."),
    seed: int = typer.Option(0, "--seed"),
    no_augment: bool = typer.Option(False, "--no-augment", help="Turn augmentation off."),
    variation_fraction: Optional[float] = typer.Option(
        None, "--variation-fraction", help="Fraction of training frames given the sensor-variation augmentation "
        "(illumination colour and gradient, gain, blur), in [0, 1]; the others get the light one (shift, gain, "
        "noise). Default 0: the variation ranges cost simulated accuracy and did not help on real sensors "
        "(docs/texture.md)."),
    contrast_min: Optional[float] = typer.Option(
        None, "--contrast-min", help="Each contact frame's difference to its reference is scaled by U(this, 1), so "
        "that fainter presses than the simulator's read as contact; in (0, 1]. Default 1 (off): 0.3 made the paper "
        "preset miss more real presses, not fewer (docs/texture.md)."),
    device: str = typer.Option("auto", "--device", help="auto | cpu | cuda."),
    threads: int = typer.Option(2, "--threads", help="CPU threads."),
    precision: Optional[str] = typer.Option(
        None, "--precision", help="fp32 | bf16 | auto (bf16 where the CPU or GPU computes it natively, e.g. "
        "AVX512-BF16, else fp32): the training steps' forward pass; the model is float32 either way. Default: from "
        "the preset."),
    small_map_gemm: bool = typer.Option(
        True, "--small-map-gemm/--no-small-map-gemm", help="On the CPU, the training steps' convolutions on maps of "
        "at most 6 pixels (layer4 at 48 x 64 and 64 x 80) as im2col and one matrix product (faster; the same "
        "accuracy at rounding level); --no-small-map-gemm: oneDNN's kernels throughout, the arithmetic of models "
        "trained before."),
    weights: Optional[Path] = typer.Option(None, "--weights", help="Local ResNet18 weights to start from (offline)."),
    resume: bool = typer.Option(False, "--resume", help="Continue from OUT.ckpt."),
    time_limit_s: Optional[float] = typer.Option(None, "--time-limit-s", help="Stop training after this long."),
    max_imbalance: float = typer.Option(3.0, "--max-imbalance", help="ImageFolder: largest/smallest class allowed."),
    init: Optional[Path] = typer.Option(None, "--init", help="Fine-tune this trained model (.pt): its weights, "
                                        "input size, input mode and normalisation; a new final layer when --classes "
                                        "differ from its classes."),
    classes: Optional[str] = typer.Option(None, "--classes", help="ImageFolder class folders, comma-separated, in "
                                          "class-id order (default: the 7 texture classes), e.g. none,contact for "
                                          "real frames of presses and no-contact frames."),
    input_mode: str = typer.Option("difference", "--input-mode", help="difference (frame minus the sensor's "
                                   "no-contact reference: transfers to real sensors) | raw (the frame alone)."),
    as_json: bool = JsonOpt,
) -> None:
    """Train ResNet18 (from scratch, or fine-tune --init) on the train split; early stopping on val; writes .pt + .onnx."""
    from aerotact.datasets.texture import load_texture_data
    from aerotact.perception.texture import TRAIN_PRESETS as PRESETS
    from aerotact.perception.texture import TrainConfig, export_onnx, parse_input_size, train_classifier

    try:
        if preset not in PRESETS:
            raise InputError(f"unknown --preset {preset!r}; known: {', '.join(PRESETS)}")
        if out.suffix.lower() == ".onnx":
            raise InputError(f"--out {str(out)!r} names the ONNX export; give the .pt file (the .onnx goes beside it)")
        check_out_file(out, force, example=" such as tex.pt")
        check_out_file(out.with_suffix(".onnx"), force, flag="--out's ONNX export")
        p = PRESETS[preset]
        hw = parse_input_size(input_size or p["input_size"])
        if input_mode not in ("difference", "raw"):
            raise InputError(f"unknown --input-mode {input_mode!r}; allowed: difference, raw")
        if precision is not None and precision not in ("fp32", "bf16", "auto"):
            raise InputError(f"unknown --precision {precision!r}; allowed: fp32, bf16, auto")
        if variation_fraction is not None and not 0.0 <= variation_fraction <= 1.0:
            raise InputError(f"--variation-fraction {variation_fraction} must lie in [0, 1] (the fraction of "
                             "training frames given the sensor-variation augmentation)")
        if contrast_min is not None and not 0.0 < contrast_min <= 1.0:
            raise InputError(f"--contrast-min {contrast_min} must lie in (0, 1] (the smallest gain on a contact "
                             "frame's difference to its reference; 1: off)")
        if init is not None and not init.is_file():
            raise InputError(f"--init model {str(init)!r} does not exist")
        kw = {"max_imbalance": max_imbalance} if data.is_dir() else {}
        if classes is not None:
            names = tuple(c.strip() for c in classes.split(",") if c.strip())
            if not data.is_dir():
                raise InputError("--classes names the class folders of an ImageFolder --data; an HDF5 dataset carries "
                                 "its own classes")
            if len(names) < 2 or len(set(names)) != len(names) or "none" not in names:
                raise InputError(f"--classes {classes!r} must be two or more distinct names including 'none' (the "
                                 "no-contact class)")
            kw["classes"] = names
        ckpt = Path(str(out) + ".ckpt")
        if resume and not ckpt.is_file():
            raise InputError(f"--resume: there is no checkpoint {str(ckpt)!r} to continue from (training writes it "
                             "beside --out after its first epoch and then every 30 s); leave --resume out to start "
                             "afresh")
        ds = load_texture_data(data, **kw)
        if "train" not in ds.splits or "val" not in ds.splits:
            raise InputError(f"{str(data)!r} needs train and val splits; it has {sorted(ds.splits)}")
        if weights is not None:
            _check_weights(weights, len(ds.classes))
        cfg = TrainConfig(input_size=hw, epochs=p["epochs"] if epochs is None else epochs, batch_size=batch_size,
                          lr=p["lr"] if lr is None else lr,
                          patience=patience, seed=seed, augment=not no_augment, device=device, num_threads=threads,
                          weights_path=str(weights) if weights else None, checkpoint=str(ckpt),
                          resume=resume, time_limit_s=time_limit_s, input_mode=input_mode,
                          init_model=str(init) if init else None,
                          precision=precision or p.get("precision", "fp32"), small_map_gemm=small_map_gemm,
                          **({} if variation_fraction is None else {"variation_fraction": variation_fraction}),
                          **({} if contrast_min is None else {"contrast_min": contrast_min}))
        tr = ds["train"]
        with _bar(cfg.epochs * len(tr), "train texture") as bar:
            clf, hist = train_classifier(tr, ds["val"], cfg, ds.classes, ds.frame_shape, progress=bar.update,
                                         log=lambda s: bar.write(s, file=sys.stderr))
        clf.info["data"] = str(data)
        clf.info["dataset_meta"] = ds.meta
        clf.save(out)
        onnx_path = export_onnx(clf, out.with_suffix(".onnx"))
    except (ValueError, InputError) as exc:
        fail(exc, params={"max_imbalance": "--max-imbalance"})
    res = {"out": str(out), "onnx": str(onnx_path), "input_size": list(clf.input_size), "n_train": len(tr),
           "input_mode": clf.input_mode, "classes": list(clf.classes), "init": str(init) if init else None,
           "n_val": len(ds["val"]), "epochs_run": len(hist["epochs"]), "best_epoch": hist["best_epoch"] + 1,
           "best_val_acc": hist["best_val_acc"], "train_s": hist["train_s"], "load_s": hist["load_s"],
           "stopped": hist["stopped"], "device": clf.info["device"],
           "precision": clf.info["precision"]}
    if as_json:
        emit(res)
    else:
        typer.echo(f"trained on {len(tr)} frames in {hist['train_s']:.0f} s: best val acc "
                   f"{hist['best_val_acc']:.4f} (epoch {hist['best_epoch'] + 1}) -> {out}, {onnx_path}", err=True)


def _check_weights(weights: Path, n_classes: int) -> None:
    """``--weights`` must be a state_dict torch reads safely (``weights_only``), before training."""
    import pickle

    from aerotact.perception.texture.model import build_resnet18

    try:
        build_resnet18(n_classes, weights)
    except (pickle.UnpicklingError, RuntimeError, EOFError, AttributeError, TypeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"--weights {str(weights)!r} is not a ResNet18 state_dict that torch loads with "
                         f"weights_only=True ({first})") from None


def eval_texture(
    model: Path = typer.Option(..., "--model", help="Model file (.pt from `train texture`, or its .onnx)."),
    data: Path = typer.Option(..., "--data", help="Texture dataset (HDF5 or ImageFolder tree)."),
    split: str = typer.Option("test", "--split", help="Split to evaluate."),
    backend: str = typer.Option("onnx", "--backend", help="onnx (onnxruntime, the real-time path) | torch (eager)."),
    int8: bool = typer.Option(False, "--int8", help="Static int8 quantisation (calibrated on 128 val/train frames)."),
    threads: int = typer.Option(2, "--threads", help="CPU threads."),
    sequences: int = typer.Option(0, "--sequences", help="Also simulate N contact sequences per texture and score the temporal belief."),
    after_s: float = typer.Option(1.0, "--after-s", help="Belief checked this long after contact starts [s]."),
    repeat: int = typer.Option(100, "--repeat", help="Single-frame timing repetitions."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for confusion_matrix.png and eval.json."),
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Per-frame accuracy, per-class accuracy, confusion matrix and single-frame latency on a split."""
    import numpy as np

    from aerotact.datasets.texture import generate_sequences, load_texture_data
    from aerotact.files import staged_files
    from aerotact.perception import texture as tx

    try:
        for flag, v, lo in (("--threads", threads, 1), ("--sequences", sequences, 0), ("--repeat", repeat, 1)):
            if v < lo:
                raise InputError(f"{flag} {v} must be >= {lo}")
        if not (math.isfinite(after_s) and after_s >= 0):
            raise InputError(f"--after-s {after_s:g} must be a finite time >= 0 s after the contact starts")
        check_out(out, force)
        if backend not in ("onnx", "torch"):
            raise InputError(f"unknown --backend {backend!r}; allowed: onnx, torch")
        if int8 and backend != "onnx":
            raise InputError("--int8 needs --backend onnx")
        if model.suffix.lower() == ".onnx" and backend == "torch":
            raise InputError("an .onnx model runs with --backend onnx; give the .pt file for torch")
        ds = load_texture_data(data, max_imbalance=None) if data.is_dir() else load_texture_data(data)
        sp = ds[split]
        if len(sp) == 0:
            raise InputError(f"split {split!r} of {str(data)!r} is empty")
        tmp = tempfile.TemporaryDirectory()
        if model.suffix.lower() == ".onnx":
            net = tx.OnnxTextureModel(model, threads, classes=ds.classes)
        else:
            clf = tx.TextureClassifier.load(model, classes=ds.classes)
            net = clf
            if backend == "onnx":
                net = tx.OnnxTextureModel(tx.export_onnx(clf, Path(tmp.name) / "m.onnx"), threads)
        if tuple(net.frame_shape) != tuple(ds.frame_shape):
            raise InputError(f"model takes {net.frame_shape[0]}x{net.frame_shape[1]} frames, the dataset has "
                              f"{ds.frame_shape[0]}x{ds.frame_shape[1]}")
        if int8:
            cal, ref0 = tx.calibration_frames(ds["val"] if "val" in ds.splits else ds["train"],
                                              referenced=net.referenced)
            q = tx.quantize_onnx(net.path, Path(tmp.name) / "m_int8.onnx", cal, "static", reference=ref0)
            net = tx.OnnxTextureModel(q, threads)
        if backend == "torch":
            import torch

            torch.set_num_threads(threads)
        with _bar(len(sp), f"eval {split}") as bar:
            probs = tx.predict_split(net, sp, progress=bar.update)
        res = tx.classification_metrics(sp.labels, probs.argmax(1), ds.classes)
        timing = np.stack([sp.frame(i) for i in range(0, len(sp), max(1, len(sp) // 20))])
        res["ms_per_frame_median"] = tx.median_ms_per_frame(net, timing, repeat=repeat,
                                                            reference=sp.reference(0) if net.referenced else None)
        res.update(model=str(model), data=str(data), split=split, backend=backend + ("-int8" if int8 else ""),
                   input_size=list(net.input_size), threads=threads)
        if sequences > 0:
            typer.echo(f"simulating {sequences} contact sequences per texture", err=True)
            seqs = generate_sequences(sequences, seed=int(ds.meta.get("seed", 0)))
            res["sequences"] = tx.sequence_accuracy(net, seqs, after_s=after_s)
        if out is not None:
            with staged_files(out) as stage:
                tx.plot_confusion(np.asarray(res["confusion_matrix"]), ds.classes, stage / "confusion_matrix.png",
                                  f"{split}: accuracy {res['accuracy']:.4f} ({res['n']} frames)")
                (stage / "eval.json").write_text(json.dumps(jsonable(res), indent=1))
            res["confusion_png"] = str(out / "confusion_matrix.png")
        tmp.cleanup()
    except (ValueError, KeyError, InputError) as exc:
        fail(exc)
    if as_json:
        emit(res)
        return
    typer.echo(f"{split}: accuracy {res['accuracy']:.4f} on {res['n']} frames, "
               f"{res['ms_per_frame_median']:.2f} ms/frame ({res['backend']})")
    for c, a in res["per_class_accuracy"].items():
        typer.echo(f"  {c:14s} {a if a is None else round(a, 4)}")
    if "contact_only" in res:
        co = res["contact_only"]
        typer.echo(f"  contact-only (indenter) frames called contact: {co['as_contact']} / {co['n']}")


def classify(
    input_path: Path = typer.Argument(..., metavar="INPUT", help="A video file or a folder of frames (sorted by name)."),
    model: Path = typer.Option(..., "--model", help="Texture model (.pt or .onnx) with referenced input."),
    ref: Optional[Path] = typer.Option(None, "--ref", help="The sensor's no-contact frame (image); default: the "
                                       "first frame of INPUT."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for the annotated video (classified.mp4, or "
                                       ".avi when mp4v is not available) and classify.json."),
    threads: int = typer.Option(1, "--threads", help="CPU threads (onnxruntime; the in-loop path uses 1)."),
    rate_hz: float = typer.Option(30.0, "--rate-hz", help="Frame rate of a folder of frames [Hz] (a video's own "
                                  "rate is used)."),
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Contact and texture of every frame of a video or frame folder, against the sensor's reference."""
    import numpy as np

    from aerotact.files import staged_files
    from aerotact.perception import texture as tx
    from aerotact.perception.texture.frames_in import fit_frame, open_frames, read_image

    try:
        if threads < 1:
            raise InputError(f"--threads {threads} must be >= 1")
        if not (math.isfinite(rate_hz) and 0 < rate_hz <= 10_000):
            raise InputError(f"--rate-hz {rate_hz:g} must be a frame rate in (0, 10000] Hz")
        check_out(out, force)
        if not model.is_file():
            raise InputError(f"--model {str(model)!r} does not exist")
        net = tx.load_model(model, threads, classes=None)
        if not net.referenced:
            raise InputError(f"model {str(model)!r} reads raw frames (input_mode 'raw'); classify reads frames relative "
                             "to the sensor's reference: retrain it with `aerotact train texture`")
        src = open_frames(input_path, net.frame_shape, rate_hz)
        rec = tx.TextureRecognizer(net, frame_rate_hz=src.rate_hz)
        if ref is not None:
            rec.set_reference(fit_frame(read_image(ref), net.frame_shape, f"--ref {str(ref)!r}"))
        per_frame, ms, shown = [], [], []
        for k, (_, frame) in enumerate(src):
            t0 = time.perf_counter()
            est = rec.update(frame, k / src.rate_hz)
            ms.append((time.perf_counter() - t0) * 1e3)
            per_frame.append({"index": k, "label": est.texture, "p_none": float(est.probs[rec.none_id]),
                              "belief": [float(v) for v in est.belief]})
            if out is not None:
                shown.append(_annotate(frame, est, rec.none_id))
        res = {"frames": len(per_frame), "classes": list(net.classes), "per_frame": per_frame,
               "ms_per_frame_median": float(np.median(ms)), "model": str(model), "input": str(input_path),
               "reference": str(ref) if ref is not None else "first frame", "rate_hz": src.rate_hz}
        if out is not None:
            with staged_files(out) as stage:
                video = _write_video(stage, shown, src.rate_hz)
                (stage / "classify.json").write_text(json.dumps(jsonable(res), indent=1))
            res["video"] = str(out / video.name)
    except (ValueError, InputError) as exc:
        fail(exc)
    if as_json:
        emit(res)
        return
    labels = [p["label"] for p in res["per_frame"]]
    typer.echo(f"{res['frames']} frames, {sum(lab != 'none' for lab in labels)} in contact; "
               f"{res['ms_per_frame_median']:.2f} ms/frame")


def _annotate(frame, est, none_id: int):
    """The frame (BGR, for the video) with the label and p(none) written on it."""
    import cv2

    img = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    colour = (0, 200, 0) if est.texture == "none" else (0, 0, 255)
    cv2.putText(img, f"{est.texture}  p(none) {est.probs[none_id]:.2f}", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                colour, 1, cv2.LINE_AA)
    return img


def _write_video(folder: Path, frames: list, rate_hz: float) -> Path:
    """Write BGR frames as ``classified.mp4`` (mp4v), else ``classified.avi`` (MJPG)."""
    import cv2

    h, w = frames[0].shape[:2]
    for name, codec in (("classified.mp4", "mp4v"), ("classified.avi", "MJPG")):
        path = folder / name
        vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*codec), float(rate_hz), (w, h))
        if vw.isOpened():
            for f in frames:
                vw.write(f)
            vw.release()
            if path.is_file() and path.stat().st_size > 0:
                return path
        vw.release()
        path.unlink(missing_ok=True)
    raise ValueError("OpenCV could write neither an mp4v nor an MJPG video here")
