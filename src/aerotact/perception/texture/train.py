"""Seeded training of the texture classifier.

In:  a train and a validation :class:`FrameSource` (camera frames (H, W, 3) uint8, each with the
     no-contact reference of its sensor, and labels: class indices, or ``CONTACT_LABEL`` for
     contact that is none of the classes, which is trained towards "not none" alone).
Out: a :class:`~aerotact.perception.texture.model.TextureClassifier` with the weights of the
     best validation epoch, and the training history.

AdamW (one fused kernel a step where PyTorch has it), one-cycle LR, the convolutions on the
smallest maps as one matrix product in the CPU steps (``TrainConfig.small_map_gemm``),
augmentation applied to a frame and its reference alike (light ranges, and the sensor-variation
ranges on a fraction ``variation_fraction`` of the frames; :class:`TrainConfig`), early stopping
on validation accuracy, a checkpoint after the first and the last epoch and every
``checkpoint_every_s`` between, and resume from it; fine-tuning starts from a trained model
(``TrainConfig.init_model``). PyTorch is imported only when training starts.

The checkpoint (format ``aerotact.texture-checkpoint/1``) holds only tensors, dicts, lists
and plain values (the model, optimiser and schedule state dicts, the NumPy and PyTorch random
states, the history), so it is read with ``torch.load(weights_only=True)``: a planted file
cannot run code, it is refused (:func:`load_checkpoint`).
"""

from __future__ import annotations

import copy
import functools
import math
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

import cv2
import numpy as np
from pydantic import Field, field_validator

from aerotact.configbase import BlockConfig
from aerotact.files import atomic_path
from aerotact.perception.texture.model import (
    DEFAULT_INPUT_SIZE,
    FRAME_SHAPE,
    TextureClassifier,
    build_resnet18,
    check_frames,
    check_reference,
    difference_input,
    normalise,
    parse_input_size,
    resize_frames,
)
from aerotact.types import CONTACT_LABEL, TEXTURE_CLASSES

__all__ = ["CHECKPOINT_FORMAT", "FrameSource", "TRAIN_PRESETS", "TrainConfig", "load_checkpoint", "resolve_precision",
           "train_classifier"]

CHECKPOINT_FORMAT = "aerotact.texture-checkpoint/1"


class FrameSource(Protocol):
    """What training and evaluation read: ``len``, ``labels`` (n,), ``frame(i)`` (H, W, 3) uint8
    and ``reference(i)``, the no-contact frame of frame i's sensor (H, W, 3) uint8 (needed for
    referenced input only)."""

    labels: np.ndarray

    def __len__(self) -> int: ...

    def frame(self, i: int) -> np.ndarray: ...

    def reference(self, i: int) -> np.ndarray: ...


# Training presets (``aerotact train texture --preset``): ``paper`` for the 3,000-per-class
# set (99.8 % test accuracy on the referenced input), ``quick`` for the demo's 200-per-class set (about 96 %).
TRAIN_PRESETS = {
    "paper": {"input_size": "120x160", "epochs": 3, "lr": 2e-3},
    "quick": {"input_size": "64x80", "epochs": 14, "lr": 1e-3},
}


class TrainConfig(BlockConfig):
    """Training settings of the texture classifier (``TRAIN_PRESETS`` override a few)."""

    input_size: tuple[int, int] = Field(
        DEFAULT_INPUT_SIZE, description="[px] Network input (h, w), or text such as '120x160'; frames are resized "
        "from the native 240 x 320. 120 x 160 keeps the texture at 0.11 mm/px and meets the 15 ms frame budget "
        "on onnxruntime (docs/texture.md).")
    epochs: int = Field(10, ge=1, description="Passes over the training split (early stopping may end sooner).")
    batch_size: int = Field(32, ge=2, description="[frames] Per optimiser step.")
    lr: float = Field(2e-3, gt=0, description="[1] Peak learning rate of the one-cycle schedule (AdamW); the "
                      "paper preset's value (99.8 % test accuracy, docs/texture.md).")
    weight_decay: float = Field(1e-4, ge=0, description="[1] AdamW weight decay.")
    augment: bool = Field(
        True, description="Augmentation, the same draw on a frame and its reference (they come from one sensor): "
        "shift +-3 % of the size (reflected border), then either the light ranges (gain U(0.9, 1.1) times "
        "U(0.97, 1.03) per channel, noise U(0, 2) grey levels) or, for a fraction variation_fraction of the frames, "
        "the sensor-variation ranges (illumination colour per channel U(0.75, 1.25) and a linear gradient of up to "
        "+-20 % across the view; gain U(0.8, 1.2); Gaussian blur sigma U(0, 1.2) px with probability 0.3; noise "
        "U(0, 3) grey levels); the noise is drawn per image. No flips or rotations by 90 deg: the LED lighting is "
        "directional, so those make images the sensor cannot produce.")
    variation_fraction: float = Field(
        0.0, ge=0, le=1, description="[1] Fraction of the training frames (drawn per frame) augmented with the "
        "sensor-variation ranges of `augment`, the rest with the light ones. 0 (light only) keeps the simulated "
        "accuracy on the default sensors' test frames at the quick preset (97.9 %; 94.6 % at 1) and passes the "
        "real-sensor checks (docs/texture.md, 'Simulated accuracy').")
    contrast_min: float = Field(
        1.0, gt=0, le=1, description="[1] Each contact frame's difference to its reference is scaled by a gain "
        "U(contrast_min, 1), drawn per frame, before the other augmentation (frame' = ref + g (frame - ref)), so "
        "that fainter presses than the simulator's (a stiffer gel, a weaker light) still read as contact; the "
        "no-contact frames are left as they are. 1: off (the default, and both presets': at 0.3 the paper preset "
        "called fewer real presses contact, not more; docs/texture.md, 'Faint presses'). Needs the difference input.")
    input_mode: Literal["difference", "raw"] = Field(
        "difference", description="'difference': the network reads each frame minus its sensor's no-contact "
        "reference (docs/texture.md, 'Real sensors'); 'raw': the frame alone (format /2 behaviour).")
    init_model: str | None = Field(
        None, description="A trained texture model (.pt) to fine-tune: its weights, input size, input mode and "
        "normalisation are taken; a different class list gets a new final layer.")
    seed: int = Field(0, ge=0, description="Seeds PyTorch and the NumPy stream of batch order and augmentation.")
    patience: int = Field(3, ge=0, description="[epochs] Early stopping: epochs without a better validation "
                          "accuracy (0: off), counted only once the one-cycle rate has fallen below half its peak "
                          "(near the peak the validation accuracy is noisy: the quick preset stopped at its sixth of "
                          "14 epochs at 77.5 %, the rate still at 76-94 % of its peak; docs/texture.md).")
    device: Literal["auto", "cpu", "cuda"] = Field(
        "auto", description="'auto' (CUDA when present, else CPU), 'cpu' or 'cuda'.")
    num_threads: int = Field(2, ge=1, description="CPU threads for PyTorch.")
    small_map_gemm: bool = Field(
        True, description="On the CPU, the training steps compute each convolution (kernel > 1) whose output map has "
        "at most 6 pixels as im2col and one matrix product instead of oneDNN's kernel, whose weight gradient is 2-4x "
        "slower there: ResNet18's layer4 at the quick demo's 48 x 64 (2 x 2 maps) and the quick preset's 64 x 80 "
        "(2 x 3). The same network at rounding level (at 48 x 64 the same test accuracy over 10 seeds; at 64 x 80 "
        "three seeds, 98.93 against 99.05 %); a quick-demo step takes about 0.77 of the time, an epoch 0.85-0.87 "
        "(docs/performance.md, twenty-first step). Validation, inference and the exported model use the ordinary "
        "kernels. False: oneDNN throughout (the arithmetic of models trained before).")
    precision: Literal["fp32", "bf16", "auto"] = Field(
        "fp32", description="Arithmetic of the training steps' forward pass: 'fp32'; 'bf16' (autocast: convolutions "
        "and matrix products in bfloat16, the weights, their gradients, the optimiser and the validation in float32); "
        "'auto': bf16 where the device computes it natively (a CPU with AVX512-BF16 or AMX, a CUDA GPU that supports "
        "it), else fp32. On an AVX512-BF16 CPU a quick-preset step is ~1.5x faster; without it bf16 is emulated "
        "and slower, which 'auto' avoids. The trained model is float32 either way. Both presets keep fp32: bf16 "
        "read 0.7 points lower test accuracy on the quick preset over three seeds (docs/texture.md, 'Training "
        "precision').")
    weights_path: str | None = Field(
        None, description="Local ResNet18 weights to start from (offline; see build_resnet18).")
    checkpoint: str | None = Field(
        None, description="File written after epochs (model, optimiser, schedule, RNG states, history; see "
        "checkpoint_every_s).")
    checkpoint_every_s: float = Field(
        30.0, ge=0, description="[s] The checkpoint is written after the first and the last epoch, and after any "
        "other epoch that ends this long or longer after the last write, so an interrupted run repeats at most "
        "this much and an epoch; 0: after every epoch. A write costs ~0.3 s (the weights and AdamW's two moments), "
        "2-3 % of a quick-preset epoch; a paper-preset epoch (minutes) is written every time.")
    resume: bool = Field(False, description="Continue from checkpoint when it exists.")
    time_limit_s: float | None = Field(
        None, ge=0, description="[s] Stop (after the current step) when training has run this long; the best "
        "model so far is kept. None: no limit.")
    cache_limit_bytes: int = Field(
        3_000_000_000, ge=0, description="[bytes] Frames resized to the input size are kept in memory when they "
        "fit; else decoded per batch.")

    @field_validator("input_size", mode="before")
    @classmethod
    def _parse_input_size(cls, value: Any) -> tuple[int, int]:
        return parse_input_size(value)


class _Frames:
    """Frames of a source (and, for referenced input, their references) resized to the input
    size, stacked on the last axis: (h, w, 3) or (h, w, 6) uint8, cached in memory or decoded
    on demand."""

    def __init__(self, src: FrameSource, input_size, frame_shape, cache_limit: int, progress=None,
                 referenced: bool = True):
        self.src, self.size, self.frame_shape, self.referenced = src, tuple(input_size), frame_shape, referenced
        n = len(src)
        ch = 6 if referenced else 3
        self.cache = None
        if n * self.size[0] * self.size[1] * ch <= cache_limit:
            self.cache = np.empty((n, *self.size, ch), np.uint8)
            for i in range(n):
                self.cache[i] = self._load(i)
                if progress is not None and (i + 1) % 256 == 0:
                    progress(256)

    def _load(self, i: int) -> np.ndarray:
        f = check_frames(self.src.frame(i), self.frame_shape)
        small = resize_frames(f, self.size)[0]
        if not self.referenced:
            return small
        ref = resize_frames(check_reference(self.src.reference(i), f)[None], self.size)[0]
        return np.concatenate([small, ref], -1)

    def batch(self, idx: np.ndarray) -> np.ndarray:
        if self.cache is not None:
            return self.cache[idx]
        return np.stack([self._load(int(i)) for i in idx])


def _net_input(xb: np.ndarray, mean, std) -> np.ndarray:
    """(N, h, w, 3|6) uint8 (frame, or frame + reference) -> network input (N, 3, h, w)."""
    if xb.shape[-1] == 6:
        return difference_input(xb[..., :3], xb[..., 3:], std)
    return normalise(xb, mean, std)


def _scale_contrast(x: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """(N, h, w, 6) uint8 frame + reference, (N,) gains -> the same with each frame replaced by
    ``ref + g (frame - ref)`` (rounded, clipped to [0, 255]); a gain of 1 leaves a frame as it is."""
    out = x.copy()
    for i in np.flatnonzero(gains != 1.0):
        ref = x[i, ..., 3:].astype(np.float32)
        f = ref + np.float32(gains[i]) * (x[i, ..., :3].astype(np.float32) - ref)
        out[i, ..., :3] = np.clip(np.rint(f), 0, 255).astype(np.uint8)
    return out


def _augment(x: np.ndarray, rng: np.random.Generator, variation_fraction: float = 0.0) -> np.ndarray:
    """(N, h, w, 3|6) uint8 (frame, or frame + reference) -> augmented uint8 (see
    ``TrainConfig.augment``): one geometric and photometric draw for both images of a pair,
    their own noise. A fraction ``variation_fraction`` of the frames (drawn per frame) gets the
    sensor-variation ranges, the others the light ones."""
    n, h, w, ch = x.shape
    out = np.empty_like(x)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    xx, yy = xx / max(1, w - 1) - 0.5, yy / max(1, h - 1) - 0.5
    varied = rng.random(n) < variation_fraction
    for i in range(n):
        dx, dy = rng.uniform(-0.03, 0.03, 2) * (w, h)
        M = np.array([[1, 0, dx], [0, 1, dy]], np.float32)
        img = cv2.warpAffine(x[i], M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        if img.ndim == 2:
            img = img[..., None]
        if varied[i]:
            colour = float(rng.uniform(0.8, 1.2)) * rng.uniform(0.75, 1.25, 3).astype(np.float32)
            gx, gy = rng.uniform(-0.2, 0.2, 2)
            ramp = (1.0 + gx * xx + gy * yy).astype(np.float32)[..., None]
            sigma = float(rng.uniform(0.0, 1.2)) if rng.random() < 0.3 else 0.0
            noise = float(rng.uniform(0, 3.0))
        else:
            colour = float(rng.uniform(0.9, 1.1)) * rng.uniform(0.97, 1.03, 3).astype(np.float32)
            ramp, sigma, noise = np.float32(1.0), 0.0, float(rng.uniform(0, 2.0))
        for lo in range(0, ch, 3):
            f = img[..., lo:lo + 3].astype(np.float32) * colour * ramp
            if sigma > 0.3:
                f = cv2.GaussianBlur(f, (0, 0), sigma)
            f += rng.normal(0.0, noise, f.shape).astype(np.float32)
            out[i, ..., lo:lo + 3] = np.clip(np.rint(f), 0, 255).astype(np.uint8)
    return out


def _channel_stats(frames: _Frames, n: int, rng: np.random.Generator) -> tuple[list, list]:
    """Per-channel mean and std of [0, 1] pixels (raw), or 0 and the RMS of the frame minus
    reference (referenced: a zero difference stays exactly zero)."""
    idx = rng.choice(n, size=min(n, 512), replace=False)
    b = frames.batch(np.sort(idx)).astype(np.float64) / 255.0
    if b.shape[-1] == 6:
        d = (b[..., :3] - b[..., 3:]).reshape(-1, 3)
        return [0.0, 0.0, 0.0], np.maximum(np.sqrt((d * d).mean(0)), 1e-3).tolist()
    x = b.reshape(-1, 3)
    return x.mean(0).tolist(), np.maximum(x.std(0), 1e-3).tolist()


def _accuracy(model, frames: _Frames, labels: np.ndarray, mean, std, device, classes: Sequence[str],
              batch: int = 64) -> tuple[float, float | None]:
    """(accuracy over the class-labelled frames, fraction of the ``CONTACT_LABEL`` frames called
    something other than ``none``, or None when there are none), as ``classification_metrics``."""
    import torch

    from aerotact.perception.texture.evaluate import classification_metrics

    model.eval()
    pred = []
    with torch.no_grad():
        for lo in range(0, len(labels), batch):
            idx = np.arange(lo, min(len(labels), lo + batch))
            x = torch.from_numpy(_net_input(frames.batch(idx), mean, std)).to(device)
            pred.append(model(x).argmax(1).cpu().numpy())
    m = classification_metrics(labels, np.concatenate(pred), classes)
    return m["accuracy"], m["contact_only"]["rate"] if "contact_only" in m else None


def _loss(logits, yb, none_id: int):
    """Mean training loss of a batch: cross-entropy for the class-labelled frames; for the
    ``CONTACT_LABEL`` frames (contact, none of the textures) -log(1 - p(none)), i.e. the
    log-likelihood of "some class other than none", which leaves the split among the textures
    free. A batch without such frames is the plain cross-entropy (bit for bit as before)."""
    import torch

    unknown = yb == CONTACT_LABEL
    if not bool(unknown.any()):
        return torch.nn.functional.cross_entropy(logits, yb)
    known = ~unknown
    total = torch.nn.functional.cross_entropy(logits[known], yb[known], reduction="sum")
    lu = logits[unknown]
    keep = torch.ones(lu.shape[1], dtype=torch.bool, device=lu.device)
    keep[none_id] = False
    total = total + (torch.logsumexp(lu, 1) - torch.logsumexp(lu[:, keep], 1)).sum()
    return total / len(yb)


@dataclass
class _Run:
    """What a training run carries from epoch to epoch: the model and its optimiser and
    schedule, the batch/augmentation stream, the input normalisation, the history and the best
    weights so far. A checkpoint holds all of it."""

    model: Any
    opt: Any
    sched: Any
    rng: np.random.Generator
    mean: list
    std: list
    hist: dict
    best_state: dict | None = None
    next_epoch: int = 0


def _check_splits(train: FrameSource, val: FrameSource, classes: Sequence[str]) -> None:
    """Raise ``ValueError`` for an empty split, labels outside ``classes`` or a class with no
    training frames."""
    nc = len(classes)
    for name, s in (("train", train), ("val", val)):
        if len(s) == 0:
            raise ValueError(f"the {name} split is empty")
        lab = np.asarray(s.labels)
        if lab.max() >= nc or (lab < 0).any() and (lab[lab < 0] != CONTACT_LABEL).any():
            raise ValueError(f"{name} labels must lie in [0, {nc - 1}] ({list(classes)}) or be CONTACT_LABEL "
                             f"{CONTACT_LABEL} (contact, no texture), got {lab.min()}..{lab.max()}")
        if (lab == CONTACT_LABEL).any() and "none" not in classes:
            raise ValueError(f"the {name} split has contact-only frames (label {CONTACT_LABEL}), which ask for 'not "
                             f"none'; the classes {list(classes)} have no 'none'")
        if (lab == CONTACT_LABEL).all():
            raise ValueError(f"the {name} split has only contact-only frames (label {CONTACT_LABEL}); it needs "
                             "class-labelled ones")
    lab = np.asarray(train.labels)
    counts = np.bincount(lab[lab >= 0], minlength=nc)
    if (counts == 0).any():
        missing = [c for c, n in zip(classes, counts) if n == 0]
        raise ValueError(f"the train split has no frames of class(es) {missing}")


def _pick_device(device: str) -> str:
    """``TrainConfig.device`` -> the torch device name; ``ValueError`` when CUDA is asked for
    but absent."""
    import torch

    dev = "cuda" if device == "auto" and torch.cuda.is_available() else ("cpu" if device == "auto" else device)
    if dev == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' but CUDA is not available; use 'auto' or 'cpu'")
    return dev


def resolve_precision(precision: str, device: str) -> str:
    """``TrainConfig.precision`` on ``device`` (``"cpu"`` / ``"cuda"``) -> ``"fp32"`` or ``"bf16"``:
    ``"auto"`` is bf16 only where it runs natively (CPU: AVX512-BF16 or AMX tiles; CUDA:
    ``torch.cuda.is_bf16_supported()``)."""
    import torch

    if precision not in ("fp32", "bf16", "auto"):
        raise ValueError(f"precision {precision!r}; allowed: 'fp32', 'bf16', 'auto'")
    if precision != "auto":
        return precision
    if device == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    cpu = torch.cpu
    native = getattr(cpu, "_is_avx512_bf16_supported", lambda: False)() or getattr(
        cpu, "_is_amx_tile_supported", lambda: False)()
    return "bf16" if native else "fp32"


def _new_run(cfg: TrainConfig, n_classes: int, steps: int, dev: str, mean: list, std: list, load_s: float,
             init: TextureClassifier | None = None) -> _Run:
    """A ResNet18 (fresh, or ``init``'s weights with a new final layer when its class count
    differs) with AdamW and the one-cycle schedule over ``cfg.epochs * steps`` steps."""
    import torch

    model = build_resnet18(n_classes, cfg.weights_path)
    if init is not None:
        own = model.state_dict()
        model.load_state_dict({k: v for k, v in init.model.state_dict().items() if own[k].shape == v.shape},
                              strict=False)
    model = model.to(dev)
    opt = _adamw(model.parameters(), cfg.lr, cfg.weight_decay)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=cfg.epochs * steps, pct_start=0.15)
    hist: dict = {"epochs": [], "best_epoch": -1, "best_val_acc": -1.0, "load_s": load_s, "train_s": 0.0}
    return _Run(model, opt, sched, np.random.default_rng(cfg.seed), mean, std, hist)


def _adamw(params, lr: float, weight_decay: float):
    """AdamW as one fused kernel a step where PyTorch has one for the parameters' device (CPU,
    CUDA, MPS, ...), else the per-tensor loop. The same update at rounding level (the same test
    accuracy over 10 seeds); on an AVX2 CPU ResNet18's step takes ~9 ms against 36-49 ms (two
    threads), 4-5 % of a quick-preset training (docs/performance.md, twentieth step). A
    checkpoint keeps the choice in its parameter groups, so a resumed run goes on with the
    arithmetic it began with."""
    import torch

    params = list(params)
    try:
        return torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay, fused=True)
    except RuntimeError:  # a device without the fused kernel
        return torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay)


# [px] Output maps up to this size take the im2col path (TrainConfig.small_map_gemm). Measured,
# fwd + bwd of a 3 x 3 convolution over 32 maps, 2 threads, AVX2: 512 channels at 2 x 2 0.51x
# oneDNN's time, 2 x 3 0.67x, 3 x 3 1.07x; 256 channels at 3 x 4 1.11x.
_GEMM_MAX_PIXELS = 6


def _conv_im2col(conv, x):
    """``conv(x)``; in training mode on the CPU, for an output map of at most
    ``_GEMM_MAX_PIXELS``, as im2col (``F.unfold``: (N, C_in k_h k_w, h_out w_out)) and one
    matrix product of (N h_out w_out, C_in k_h k_w) by the weights (C_in k_h k_w, C_out), whose
    backward is two more products and a fold. x: (N, C_in, H, W); returns (N, C_out, h_out,
    w_out)."""
    import torch

    n, _, h, w = x.shape
    (kh, kw), (sh, sw), (ph, pw) = conv.kernel_size, conv.stride, conv.padding
    oh, ow = (h + 2 * ph - kh) // sh + 1, (w + 2 * pw - kw) // sw + 1
    if not (conv.training and x.device.type == "cpu" and oh * ow <= _GEMM_MAX_PIXELS):
        return torch.nn.Conv2d.forward(conv, x)
    cols = torch.nn.functional.unfold(x, conv.kernel_size, padding=conv.padding, stride=conv.stride)
    y = cols.transpose(1, 2).reshape(n * oh * ow, -1) @ conv.weight.reshape(conv.out_channels, -1).t()
    if conv.bias is not None:
        y = y + conv.bias
    return y.reshape(n, oh * ow, -1).transpose(1, 2).reshape(n, -1, oh, ow)


@contextmanager
def _small_maps_as_gemm(model, enabled: bool) -> Iterator[int]:
    """While inside, the model's plain convolutions (one group, no dilation, zero padding given
    as numbers, kernel > 1) run through :func:`_conv_im2col`; yields how many. The weights and
    the state dict are untouched; on leaving, the modules' own ``forward`` is back. 1 x 1
    kernels keep oneDNN's (no gain measured on layer4's downsample)."""
    import torch

    patched = []
    if enabled:
        for m in model.modules():
            if (type(m) is torch.nn.Conv2d and m.groups == 1 and m.dilation == (1, 1) and m.padding_mode == "zeros"
                    and not isinstance(m.padding, str) and m.kernel_size != (1, 1)):
                m.forward = functools.partial(_conv_im2col, m)
                patched.append(m)
    try:
        yield len(patched)
    finally:
        for m in patched:
            del m.forward


def load_checkpoint(path: str | Path, map_location: str = "cpu") -> dict:
    """Read a training checkpoint with ``torch.load(weights_only=True)`` (tensors, dicts, lists
    and plain values only: nothing in the file runs) and check its format.

    Raises
    ------
    ValueError
        Naming the file: not loadable that way (a planted pickle, a truncated or foreign file),
        or not a checkpoint of this format.
    """
    import torch

    path = Path(path)
    try:
        c = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # noqa: BLE001 - the unpickler and the zip reader raise many types
        raise ValueError(f"training checkpoint {str(path)!r} is not a file of plain tensors and values that "
                         f"torch.load(weights_only=True) reads; it is not used ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    fmt = c.get("format") if isinstance(c, dict) else type(c).__name__
    if fmt != CHECKPOINT_FORMAT:
        raise ValueError(f"{str(path)!r} has checkpoint format {fmt!r}; this aerotact reads {CHECKPOINT_FORMAT!r}")
    return c


def _resume(run: _Run, ckpt: Path, dev: str, input_size: Sequence[int], classes: Sequence[str],
            precision: str = "fp32") -> None:
    """Restore ``run`` from the checkpoint written by :func:`_save_checkpoint` after its last
    epoch; ``ValueError`` when the checkpoint is for another input size, class list or
    precision (checkpoints from before ``precision`` are fp32)."""
    import torch

    c = load_checkpoint(ckpt, dev)
    if tuple(c["input_size"]) != tuple(input_size) or list(c["classes"]) != list(classes):
        raise ValueError(f"checkpoint {str(ckpt)!r} is for input {c['input_size']} and classes {c['classes']}; "
                         f"this run uses {list(input_size)} and {list(classes)}")
    trained = c.get("precision", "fp32")
    if trained != precision:
        raise ValueError(f"checkpoint {str(ckpt)!r} was trained in {trained}; this run trains in "
                         f"{precision} (resume with precision {trained!r}, or start afresh)")
    run.model.load_state_dict(c["model"])
    run.opt.load_state_dict(c["optimizer"])
    run.sched.load_state_dict(c["scheduler"])
    run.best_state, run.hist, run.next_epoch = c["best_state"], c["history"], c["epoch"] + 1
    run.mean, run.std = c["mean"], c["std"]
    run.rng.bit_generator.state = c["np_rng"]
    torch.set_rng_state(c["torch_rng"])


def _save_checkpoint(run: _Run, ckpt: Path, epoch: int, input_size: Sequence[int], classes: Sequence[str],
                     precision: str = "fp32") -> None:
    """Write everything :func:`_resume` needs to continue after ``epoch``."""
    import torch

    # written beside and moved into place: an interrupt mid-write keeps the last good one
    with atomic_path(ckpt) as part:
        torch.save({"format": CHECKPOINT_FORMAT, "model": run.model.state_dict(), "optimizer": run.opt.state_dict(),
                    "scheduler": run.sched.state_dict(), "best_state": run.best_state, "history": run.hist,
                    "epoch": epoch, "mean": run.mean, "std": run.std, "np_rng": run.rng.bit_generator.state,
                    "torch_rng": torch.get_rng_state(), "input_size": list(input_size), "classes": list(classes),
                    "precision": precision},
                   part)


def _train_epoch(run: _Run, frames: _Frames, y: np.ndarray, cfg: TrainConfig, steps: int, dev: str,
                 progress: Callable[[int], None] | None, t0: float,
                 none_id: int = -1, precision: str = "fp32") -> tuple[float, float, int, bool]:
    """One pass over the training frames in a shuffled order, one optimiser and schedule step
    per batch (a last batch of one frame is skipped: batch norm needs two). ``none_id``: the
    no-contact class, whose frames keep their contrast (``cfg.contrast_min``). ``precision``:
    ``"fp32"`` or ``"bf16"`` (the forward pass and the loss under autocast; see
    :func:`resolve_precision`).

    Returns
    -------
    train_loss, train_acc : float
        Means over the frames seen.
    seen : int
        Frames trained on.
    out_of_time : bool
        ``cfg.time_limit_s`` since ``t0`` (a ``time.perf_counter`` value) ran out, ending the
        epoch early.
    """
    import torch

    run.model.train()
    order = run.rng.permutation(len(y))
    tot_loss, tot_ok, seen = 0.0, 0, 0
    out_of_time = False
    for b in range(steps):
        idx = np.sort(order[b * cfg.batch_size:(b + 1) * cfg.batch_size])
        if len(idx) < 2:
            continue
        xb = frames.batch(idx)
        if cfg.augment:
            if cfg.contrast_min < 1.0:
                # Drawn only when on, so that the batch and augmentation stream is the same as before without it.
                g = run.rng.uniform(cfg.contrast_min, 1.0, len(idx))
                xb = _scale_contrast(xb, np.where(y[idx] == none_id, 1.0, g))
            xb = _augment(xb, run.rng, cfg.variation_fraction)
        x = torch.from_numpy(_net_input(xb, run.mean, run.std)).to(dev)
        yb = torch.from_numpy(y[idx]).to(dev)
        run.opt.zero_grad(set_to_none=True)
        with torch.autocast(device_type=dev, dtype=torch.bfloat16, enabled=precision == "bf16"):
            logits = run.model(x)
            loss = _loss(logits, yb, none_id)
        loss.backward()
        run.opt.step()
        run.sched.step()
        tot_loss += float(loss.detach()) * len(idx)
        pred = logits.argmax(1)
        tot_ok += int(torch.where(yb == CONTACT_LABEL, pred != none_id, pred == yb).sum())
        seen += len(idx)
        if progress is not None:
            progress(len(idx))
        if cfg.time_limit_s is not None and time.perf_counter() - t0 > cfg.time_limit_s:
            out_of_time = True
            break
    return tot_loss / max(1, seen), tot_ok / max(1, seen), seen, out_of_time


# Early stopping counts an epoch without gain only when the rate at its end is below this
# fraction of the peak (TrainConfig.patience).
_PATIENCE_LR_FRACTION = 0.5


def _stale_epochs(hist: dict, peak_lr: float) -> int:
    """Epochs since the best one that count towards early stopping: those that ended with the
    rate below ``_PATIENCE_LR_FRACTION`` of ``peak_lr`` (records without ``lr_end``, from
    before it was kept, all count)."""
    if hist["best_epoch"] < 0:
        return 0
    later = [e for e in hist["epochs"] if e["epoch"] > hist["best_epoch"]]
    return sum(1 for e in later if e.get("lr_end", 0.0) < _PATIENCE_LR_FRACTION * peak_lr)


def _record_epoch(run: _Run, rec: dict) -> bool:
    """Append an epoch's record to the history and keep a copy of the weights when its
    validation accuracy is the best so far; return whether it is."""
    hist = run.hist
    hist["epochs"].append(rec)
    if rec["val_acc"] > hist["best_val_acc"]:
        hist["best_val_acc"], hist["best_epoch"] = rec["val_acc"], rec["epoch"]
        run.best_state = copy.deepcopy({k: v.detach().cpu() for k, v in run.model.state_dict().items()})
        return True
    return False


def train_classifier(
    train: FrameSource,
    val: FrameSource,
    config: TrainConfig | None = None,
    classes: Sequence[str] = TEXTURE_CLASSES,
    frame_shape: Sequence[int] = FRAME_SHAPE,
    progress: Callable[[int], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> tuple[TextureClassifier, dict]:
    """Train ResNet18 on frames (seeded; early stopping on ``val``; checkpoint/resume).

    Parameters
    ----------
    train, val : FrameSource
        Frames (H, W, 3) uint8 of ``frame_shape`` and labels (indices into ``classes``).
    config : TrainConfig
    classes : sequence of str
    frame_shape : (int, int)
    progress : callable(k)
        Called with the number of training frames just processed.
    log : callable(str)
        One line per epoch.

    Returns
    -------
    TextureClassifier
        With the weights of the best validation epoch.
    dict
        History: per epoch ``train_loss``, ``train_acc``, ``val_acc``, ``epoch_s``; ``best_epoch``,
        ``best_val_acc``, ``train_s``, ``stopped`` (why it ended).

    Raises
    ------
    ValueError
        An empty split, labels outside the classes, a class with no training frames.
    """
    import torch

    cfg = config or TrainConfig()
    _check_splits(train, val, classes)
    init = _init_model(cfg, frame_shape)
    if init is not None:
        cfg = cfg.model_copy(update={"input_size": init.input_size, "input_mode": init.input_mode})
    if cfg.contrast_min < 1.0 and cfg.augment:
        if cfg.input_mode != "difference":
            raise ValueError(f"contrast_min {cfg.contrast_min} scales a frame's difference to its reference; the "
                             f"input mode {cfg.input_mode!r} has no reference (use 'difference', or contrast_min 1)")
        if "none" not in classes:
            raise ValueError(f"contrast_min {cfg.contrast_min} leaves the no-contact class as it is; the classes "
                             f"{list(classes)} have no 'none' (add it, or contrast_min 1)")
    none_id = list(classes).index("none") if "none" in classes else -1
    dev = _pick_device(cfg.device)
    precision = resolve_precision(cfg.precision, dev)
    torch.set_num_threads(cfg.num_threads)
    torch.manual_seed(cfg.seed)
    y_tr = np.asarray(train.labels, np.int64)
    y_va = np.asarray(val.labels, np.int64)
    t_load = time.perf_counter()
    ref = cfg.input_mode == "difference"
    f_tr = _Frames(train, cfg.input_size, frame_shape, cfg.cache_limit_bytes, referenced=ref)
    f_va = _Frames(val, cfg.input_size, frame_shape, cfg.cache_limit_bytes, referenced=ref)
    if init is not None:
        mean, std = list(init.mean), list(init.std)
    else:
        mean, std = _channel_stats(f_tr, len(y_tr), np.random.default_rng(cfg.seed + 1))
    steps = int(math.ceil(len(y_tr) / cfg.batch_size))
    run = _new_run(cfg, len(classes), steps, dev, mean, std, time.perf_counter() - t_load, init)
    ckpt = Path(cfg.checkpoint) if cfg.checkpoint else None
    if cfg.resume and ckpt is not None and ckpt.is_file():
        _resume(run, ckpt, dev, cfg.input_size, classes, precision)
    hist = run.hist
    t0 = time.perf_counter() - hist["train_s"]
    stopped = "epochs"
    t_written = -math.inf  # the first epoch of a run is always written
    with _small_maps_as_gemm(run.model, cfg.small_map_gemm and dev == "cpu"):
        for epoch in range(run.next_epoch, cfg.epochs):
            te = time.perf_counter()
            loss, acc, seen, out_of_time = _train_epoch(run, f_tr, y_tr, cfg, steps, dev, progress, t0, none_id,
                                                          precision)
            val_acc, val_contact = _accuracy(run.model, f_va, y_va, run.mean, run.std, dev, classes)
            rec = {"epoch": epoch, "train_loss": loss, "train_acc": acc, "val_acc": val_acc,
                   "epoch_s": time.perf_counter() - te, "frames": seen,
                   "lr_end": float(run.opt.param_groups[0]["lr"])}
            if val_contact is not None:
                rec["val_contact_only_as_contact"] = val_contact
            _record_epoch(run, rec)
            bad = _stale_epochs(hist, cfg.lr)
            hist["train_s"] = time.perf_counter() - t0
            if log is not None:
                extra = "" if val_contact is None else f", contact-only frames as contact {val_contact:.4f}"
                log(f"epoch {epoch + 1}/{cfg.epochs}: loss {rec['train_loss']:.4f} train acc {rec['train_acc']:.4f} "
                    f"val acc {val_acc:.4f}{extra} ({rec['epoch_s']:.0f} s)")
            ends = epoch + 1 == cfg.epochs or out_of_time or (cfg.patience > 0 and bad >= cfg.patience)
            if ckpt is not None and (ends or time.perf_counter() - t_written >= cfg.checkpoint_every_s):
                _save_checkpoint(run, ckpt, epoch, cfg.input_size, classes, precision)
                t_written = time.perf_counter()
            if out_of_time:
                stopped = "time_limit"
                break
            if cfg.patience > 0 and bad >= cfg.patience:
                stopped = "early_stopping"
                break
    hist["stopped"] = stopped
    hist["train_s"] = time.perf_counter() - t0
    run.model.load_state_dict(run.best_state)
    run.model.to("cpu").eval()
    info = {"train_config": cfg.model_dump(mode="json"),
            "history": hist, "n_train": int(len(y_tr)), "n_val": int(len(y_va)), "device": dev,
            "precision": precision}
    if init is not None:
        info["init_model"] = {"path": cfg.init_model, "classes": list(init.classes), "info": init.info}
    return TextureClassifier(run.model, classes, cfg.input_size, frame_shape, run.mean, run.std, info,
                             cfg.input_mode), hist


def _init_model(cfg: TrainConfig, frame_shape: Sequence[int]) -> TextureClassifier | None:
    """The model ``cfg.init_model`` names (None when unset); ``ValueError`` when it takes other
    frames than ``frame_shape``."""
    if cfg.init_model is None:
        return None
    init = TextureClassifier.load(cfg.init_model)
    if tuple(init.frame_shape) != tuple(frame_shape):
        raise ValueError(f"init model {init.name} takes {init.frame_shape[0]}x{init.frame_shape[1]} frames; the data "
                         f"has {frame_shape[0]}x{frame_shape[1]}")
    return init
