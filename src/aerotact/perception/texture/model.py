"""The texture network: ResNet18, its preprocessing, and the model file.

``build_resnet18`` makes the torchvision network (random init or a local weights file);
:class:`TextureClassifier` holds it with its class list and preprocessing: the full camera
frame is resized to the model input size (``cv2.INTER_AREA``; 120 x 160 keeps the texture at
0.11 mm/px), scaled to [0, 1] and normalised per channel with the training set's mean/std.

Input modes (``input_mode`` of the model file, :data:`INPUT_MODES`):

- ``"difference"`` (the default since format /3): the network sees the frame relative to the
  sensor's own no-contact reference (taken at start, as the marker tracker's): both are
  resized, and the input is ``(frame - reference) / (255 std)`` per RGB channel, so it is zero
  wherever nothing touches the gel, whatever the sensor's background and lighting;
- ``"raw"``: the frame alone, ``(frame / 255 - mean) / std`` (what format /2 models read).

A model is never given the other kind of input: a reference handed to a raw model, or frames
without a reference handed to a difference model, are refused naming the model.

Model file (``.pt``, read with ``torch.load(weights_only=True)``): a dict with ``format``
(``aerotact.texture-model/3``), ``arch``, ``state_dict``, ``classes``, ``input_size`` (H, W),
``frame_shape`` (H, W), ``input_mode``, ``mean``/``std`` (3, RGB, of [0, 1] pixels; the mean
is 0 for ``"difference"``), ``info`` (training
record, JSON text) and ``sha256`` (of the header and every tensor, :func:`state_sha256`). The
ONNX file (``export``) carries the same header in its ``metadata_props``, with the SHA-256 of
its graph (``runtime.onnx_sha256``); :func:`check_header` checks the format of both and what a
caller requires.

PyTorch is imported only by the functions that need it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from aerotact.files import atomic_path, header_text, payload_sha256
from aerotact.jit import njit as _jit
from aerotact.types import TEXTURE_CLASSES

__all__ = [
    "MODEL_FORMAT",
    "DEFAULT_INPUT_SIZE",
    "FRAME_SHAPE",
    "INPUT_MODES",
    "ReferencedInput",
    "TextureClassifier",
    "check_reference",
    "difference_input",
    "build_resnet18",
    "check_header",
    "state_sha256",
    "parse_input_size",
    "check_frames",
    "resize_frames",
    "normalise",
]

MODEL_FORMAT = "aerotact.texture-model/3"
# Format /2 models read raw frames only; they are refused with this hint.
_RAW_ONLY_FORMAT = "aerotact.texture-model/2"
INPUT_MODES = ("difference", "raw")
DEFAULT_INPUT_SIZE = (120, 160)
FRAME_SHAPE = (240, 320)


# ---------------------------------------------------------------------------- preprocessing


def parse_input_size(text: str | Sequence[int]) -> tuple[int, int]:
    """``"120x160"`` (H x W, px) or a pair -> (H, W); each side in [32, 1024] and a multiple of 8."""
    if isinstance(text, str):
        parts = text.lower().replace(" ", "").split("x")
        try:
            hw = tuple(int(p) for p in parts)
        except ValueError:
            hw = ()
    else:
        hw = tuple(int(v) for v in text)
    if len(hw) != 2 or not all(32 <= v <= 1024 and v % 8 == 0 for v in hw):
        raise ValueError(f"input size {text!r} must be H x W (e.g. 120x160) with each side in [32, 1024] "
                         "and a multiple of 8")
    return hw  # type: ignore[return-value]


def check_frames(frames: np.ndarray, frame_shape: Sequence[int] | None = FRAME_SHAPE) -> np.ndarray:
    """Validate camera frames -> (N, H, W, 3) uint8 (a single frame gets N = 1).

    Raises
    ------
    ValueError
        Wrong dtype (must be uint8 RGB as the camera delivers), wrong rank or channel count, or
        a frame size other than ``frame_shape`` (H, W).
    """
    a = np.asarray(frames)
    if a.dtype != np.uint8:
        raise ValueError(f"frames must be uint8 RGB as the camera delivers them, got dtype {a.dtype}")
    if a.ndim == 3:
        a = a[None]
    if a.ndim != 4 or a.shape[-1] != 3:
        raise ValueError(f"frames must be (H, W, 3) or (N, H, W, 3) RGB, got shape {a.shape}")
    if frame_shape is not None and tuple(a.shape[1:3]) != tuple(frame_shape):
        raise ValueError(f"frame shape {a.shape[1]}x{a.shape[2]} (H x W) does not match the model's "
                         f"{frame_shape[0]}x{frame_shape[1]}")
    return a


def resize_frames(frames: np.ndarray, input_size: Sequence[int]) -> np.ndarray:
    """Resize (N, H, W, 3) uint8 to (N, h, w, 3) uint8 with area averaging (no-op when equal)."""
    h, w = int(input_size[0]), int(input_size[1])
    if frames.shape[1:3] == (h, w):
        return frames
    out = np.empty((frames.shape[0], h, w, 3), np.uint8)
    for i, f in enumerate(frames):
        out[i] = cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA)
    return out


def normalise(small: np.ndarray, mean: Sequence[float], std: Sequence[float]) -> np.ndarray:
    """(N, h, w, 3) uint8 -> (N, 3, h, w) float32: ``(x / 255 - mean) / std`` per RGB channel."""
    m = np.asarray(mean, np.float32) * 255.0
    s = np.asarray(std, np.float32) * 255.0
    if _lut_channels_first_c is not None and small.ndim == 4 and small.dtype == np.uint8 and small.shape[-1] == 3:
        # the 256 values a channel can take, computed as below: the same bits, one look-up a pixel
        table = (np.arange(256, dtype=np.float32)[None] - m[:, None]) / s[:, None]
        return _lut_channels_first_c(small, np.empty((0, 1, 1, 3), np.uint8), table, 0)
    x = (small.astype(np.float32) - m) / s
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


def _lut_channels_first(small, ref, table, offset):
    """``out[k, c, i, j] = table[c, small[k, i, j, c] - ref[k, i, j, c] + offset]``: (N, h, w, 3)
    uint8 -> (N, 3, h, w) float32, ``ref`` (N, h, w, 3) or (1, h, w, 3) (one for all) or
    (0, ...) (none) uint8; ``table`` (3, T) float32."""
    n, h, w, nc = small.shape
    out = np.empty((n, nc, h, w), np.float32)
    for k in range(n):
        kr = k if ref.shape[0] > 1 else 0
        for c in range(nc):
            t = table[c]
            for i in range(h):
                for j in range(w):
                    v = np.int32(small[k, i, j, c]) + offset
                    if ref.shape[0] > 0:
                        v -= np.int32(ref[kr, i, j, c])
                    out[k, c, i, j] = t[v]
    return out


_lut_channels_first_c = _jit(_lut_channels_first)  # None where numba does not load: the NumPy passes


def check_reference(reference: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Validate a no-contact reference against the (N, H, W, 3) uint8 frames it goes with ->
    (H, W, 3) uint8.

    Raises
    ------
    ValueError
        The reference is not uint8, not one (H, W, 3) RGB frame (a grey or 4-channel image is
        another sensor layout), or its size differs from the frames'.
    """
    r = np.asarray(reference)
    if r.dtype != np.uint8:
        raise ValueError(f"the reference frame must be uint8 RGB as the camera delivers it, got dtype {r.dtype}")
    if r.ndim == 4 and r.shape[0] == 1:
        r = r[0]
    if r.ndim != 3 or r.shape[-1] != 3:
        raise ValueError(f"the reference frame must be one (H, W, 3) RGB frame of the same sensor as the frames, "
                         f"got shape {r.shape}")
    if tuple(r.shape[:2]) != tuple(frames.shape[1:3]):
        raise ValueError(f"the reference frame is {r.shape[0]}x{r.shape[1]} (H x W) but the frames are "
                         f"{frames.shape[1]}x{frames.shape[2]}: take the reference with the same sensor and "
                         "camera mode as the frames")
    return r


def difference_input(small: np.ndarray, ref_small: np.ndarray, std: Sequence[float]) -> np.ndarray:
    """Resized frames (N, h, w, 3) uint8 and reference (h, w, 3), or one per frame (N, h, w, 3),
    uint8 -> network input (N, 3, h, w) float32: ``(frame - reference) / (255 std)`` per RGB
    channel (exactly 0 where the frame equals the reference). Training and inference both use it."""
    s = np.asarray(std, np.float32) * 255.0
    r = ref_small[None] if ref_small.ndim == 3 else ref_small
    if (_lut_channels_first_c is not None and small.ndim == 4 and small.dtype == np.uint8 == r.dtype
            and small.shape[-1] == 3 and r.shape[1:] == small.shape[1:] and r.shape[0] in (1, small.shape[0])):
        # the 511 differences a channel can take, divided as below (the subtraction of two
        # integers is exact in float32): the same bits, one look-up a pixel
        table = np.arange(-255, 256, dtype=np.float32)[None] / s[:, None]
        return _lut_channels_first_c(small, r, table, 255)
    x = (small.astype(np.float32) - r.astype(np.float32)) / s
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


class ReferencedInput:
    """Preprocessing shared by the PyTorch and the ONNX model: the input mode, the sensor's
    reference (:meth:`set_reference`) and :meth:`preprocess`. Needs ``name``, ``input_mode``,
    ``input_size``, ``frame_shape``, ``mean`` and ``std`` on the instance."""

    _ref_small: np.ndarray | None = None

    @property
    def referenced(self) -> bool:
        """Whether the model reads frames relative to a no-contact reference."""
        return self.input_mode == "difference"

    def set_reference(self, reference: np.ndarray | None) -> None:
        """Keep the sensor's no-contact frame (H, W, 3) uint8 (of ``frame_shape``) for the
        frames that follow; None forgets it. ``ValueError`` for a raw model (naming it) or a
        reference of another size or layout."""
        if reference is None:
            self._ref_small = None
            return
        if not self.referenced:
            raise ValueError(f"model {self.name} reads raw frames (input_mode 'raw'): it cannot use a reference "
                             "frame; give frames alone, or retrain with `aerotact train texture` (referenced input)")
        ref = check_reference(reference, np.empty((1, *self.frame_shape, 3), np.uint8))
        # a copy: at the input size resize_frames returns its input, which the caller may reuse
        self._ref_small = resize_frames(ref[None], self.input_size)[0].copy()

    def preprocess(self, frames: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """Camera frames (H, W, 3) or (N, H, W, 3) uint8 -> network input (N, 3, h, w) float32.

        ``reference`` (H, W, 3) uint8 is the no-contact frame the frames are taken relative to
        (default: the one of :meth:`set_reference`); a raw model refuses one.
        """
        a = check_frames(frames, self.frame_shape)
        small = resize_frames(a, self.input_size)
        if not self.referenced:
            if reference is not None:
                raise ValueError(f"model {self.name} reads raw frames (input_mode 'raw'): it cannot use a "
                                 "reference frame; give frames alone, or retrain with `aerotact train texture`")
            return normalise(small, self.mean, self.std)
        if reference is not None:
            ref_small = resize_frames(check_reference(reference, a)[None], self.input_size)[0]
        elif self._ref_small is not None:
            ref_small = self._ref_small
        else:
            raise ValueError(f"model {self.name} reads frames relative to the sensor's no-contact reference "
                             "(input_mode 'difference'): give a reference frame (set_reference, --ref)")
        return difference_input(small, ref_small, self.std)


# ---------------------------------------------------------------------------- model


def build_resnet18(num_classes: int = len(TEXTURE_CLASSES), weights_path: str | Path | None = None):
    """torchvision ``resnet18(num_classes=...)``, random init or from a local weights file.

    Parameters
    ----------
    num_classes : int
    weights_path : path, optional
        A ResNet18 ``state_dict`` (e.g. torchvision's ImageNet file, copied by hand: nothing is
        downloaded). Layers whose shapes differ (the final ``fc``) keep their random init.
    """
    import torch
    import torchvision

    model = torchvision.models.resnet18(weights=None, num_classes=num_classes)
    if weights_path is not None:
        p = Path(weights_path)
        if not p.is_file():
            raise ValueError(f"weights file {str(p)!r} does not exist")
        state = torch.load(p, map_location="cpu", weights_only=True)
        if isinstance(state, dict) and "state_dict" in state:
            state = state["state_dict"]
        own = model.state_dict()
        usable = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
        if len(usable) < len(own) // 2:
            raise ValueError(f"weights file {str(p)!r} does not look like a ResNet18 state_dict "
                             f"({len(usable)} of {len(own)} tensors match)")
        model.load_state_dict(usable, strict=False)
    return model


class TextureClassifier(ReferencedInput):
    """A trained network with its preprocessing and class list.

    Parameters
    ----------
    model : torch.nn.Module
        Maps (N, 3, h, w) float32 to (N, n_classes) logits.
    classes : sequence of str
    input_size : (int, int)
        Network input (h, w), px.
    frame_shape : (int, int)
        Camera frame (H, W) the model accepts, px.
    mean, std : sequence of 3 float
        Normalisation of [0, 1] RGB pixels (``"difference"``: of the difference, mean 0).
    info : dict
        Training record.
    input_mode : str
        ``"difference"`` (frame minus the sensor's no-contact reference) or ``"raw"``.
    name : str
        How errors name the model (its file once loaded).
    """

    def __init__(self, model, classes=TEXTURE_CLASSES, input_size=DEFAULT_INPUT_SIZE, frame_shape=FRAME_SHAPE,
                 mean=(0.0, 0.0, 0.0), std=(0.1, 0.1, 0.1), info: dict | None = None,
                 input_mode: str = "difference", name: str = "(in memory)"):
        if input_mode not in INPUT_MODES:
            raise ValueError(f"input_mode={input_mode!r}; allowed: {list(INPUT_MODES)}")
        self.input_mode = input_mode
        self.name = name
        self.model = model
        self.classes = tuple(classes)
        self.input_size = tuple(int(v) for v in input_size)
        self.frame_shape = tuple(int(v) for v in frame_shape)
        self.mean = tuple(float(v) for v in mean)
        self.std = tuple(float(v) for v in std)
        self.info = dict(info or {})

    def header(self) -> dict:
        """The metadata saved beside the weights (JSON-able)."""
        return {"format": MODEL_FORMAT, "arch": "resnet18", "classes": list(self.classes),
                "input_size": list(self.input_size), "frame_shape": list(self.frame_shape),
                "input_mode": self.input_mode, "mean": list(self.mean), "std": list(self.std)}

    def predict_proba(self, frames: np.ndarray, batch_size: int = 64, reference: np.ndarray | None = None) -> np.ndarray:
        """Class likelihoods, (N, n_classes) float32 (rows sum to 1), eager PyTorch; ``reference``
        as :meth:`preprocess`."""
        return self.predict_input(self.preprocess(frames, reference), batch_size)

    def predict_input(self, x: np.ndarray, batch_size: int = 64) -> np.ndarray:
        """Class likelihoods of preprocessed input (N, 3, h, w) float32 -> (N, n_classes)."""
        import torch

        self.model.eval()
        dev = next(self.model.parameters()).device
        out = []
        with torch.no_grad():
            for lo in range(0, len(x), batch_size):
                logits = self.model(torch.from_numpy(x[lo:lo + batch_size]).to(dev))
                out.append(torch.softmax(logits, 1).cpu().numpy())
        return np.concatenate(out).astype(np.float32)

    def save(self, path: str | Path) -> None:
        """Write the model file (see the module docstring), under a temporary name moved into
        place when complete."""
        import torch

        state = {k: v.detach().cpu() for k, v in self.model.state_dict().items()}
        d = {**self.header(), "info": json.dumps(self.info)}
        d["sha256"] = state_sha256(d, state)
        with atomic_path(path) as tmp:
            torch.save({**d, "state_dict": state}, tmp)

    @classmethod
    def load(cls, path: str | Path, classes: Sequence[str] | None = None,
             input_size: Sequence[int] | None = None, device: str = "cpu",
             input_mode: str | None = None) -> "TextureClassifier":
        """Read a model file; optionally require its classes, input size and input mode.

        Raises
        ------
        ValueError
            Not a texture model (or a format /2 one, which reads raw frames), or classes /
            input size / input mode differ from those required.
        """
        import torch

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"model file {str(path)!r} does not exist")
        try:
            d = torch.load(path, map_location=device, weights_only=True)
        except Exception as exc:  # noqa: BLE001 - any unpickling error is a bad file
            raise ValueError(f"{str(path)!r} is not a texture model file: {exc}") from exc
        if not isinstance(d, dict):
            raise ValueError(f"{str(path)!r} is not a texture model file (it holds a {type(d).__name__})")
        check_header(d, classes, input_size, repr(str(path)), input_mode)
        state = d.get("state_dict")
        if not isinstance(state, dict) or state_sha256(d, state) != d.get("sha256"):
            raise ValueError(f"{str(path)!r} fails its checksum: the weights or the header were changed or damaged "
                             "after it was written")
        model = build_resnet18(len(d["classes"]))
        model.load_state_dict(d["state_dict"])
        model.to(device).eval()
        return cls(model, d["classes"], d["input_size"], d["frame_shape"], d["mean"], d["std"],
                   json.loads(d.get("info", "{}")), d["input_mode"], repr(str(path)))


def state_sha256(header: dict, state: dict) -> str:
    """SHA-256 of a ``.pt`` model's payload: its header fields (all but ``state_dict`` and
    ``sha256``) and every tensor of the state dict (name, dtype, shape, bytes)."""
    fields = {k: v for k, v in header.items() if k != "state_dict"}
    return payload_sha256([("header", header_text(fields)),
                           *((k, state[k].detach().cpu().numpy()) for k in sorted(state))])


def check_header(d: dict, classes: Sequence[str] | None, input_size: Sequence[int] | None, where: str,
                 input_mode: str | None = None) -> None:
    """Check a model header (``.pt`` dict or ONNX metadata): its format, and the required classes /
    input size / input mode.

    Raises
    ------
    ValueError
        Naming ``where`` (the file): another format or version (format /2: raw input, from before
        referenced input), or the model's classes, input size (H x W, px) or input mode and the
        ones required.
    """
    if d.get("format") == _RAW_ONLY_FORMAT:
        raise ValueError(f"{where} is a texture model of format {_RAW_ONLY_FORMAT!r}, trained on raw frames "
                         "without the sensor's no-contact reference; it does not transfer to other sensors and "
                         f"this aerotact reads {MODEL_FORMAT!r}: retrain with `aerotact train texture`")
    if d.get("format") != MODEL_FORMAT:
        raise ValueError(f"{where} has texture model format {d.get('format')!r}; this aerotact reads "
                         f"{MODEL_FORMAT!r} (retrain with `aerotact train texture`)")
    if classes is not None and tuple(d["classes"]) != tuple(classes):
        raise ValueError(f"model {where} is for classes {list(d['classes'])}; expected {list(classes)}")
    if input_size is not None and tuple(d["input_size"]) != tuple(input_size):
        raise ValueError(f"model {where} takes input size {d['input_size'][0]}x{d['input_size'][1]}; "
                         f"expected {input_size[0]}x{input_size[1]}")
    if d.get("input_mode") not in INPUT_MODES:
        raise ValueError(f"model {where} has input_mode {d.get('input_mode')!r}; allowed: {list(INPUT_MODES)}")
    if input_mode is not None and d["input_mode"] != input_mode:
        raise ValueError(f"model {where} reads {d['input_mode']!r} input; this use needs {input_mode!r} "
                         "(a raw model cannot take frames relative to a reference, nor the reverse)")
