"""The trained classifier as ONNX (network + softmax), optionally quantised to int8.

In:  a :class:`~aerotact.perception.texture.model.TextureClassifier`; for static int8
     quantisation also calibration camera frames.
Out: an ONNX file with the model header in its ``metadata_props``, which
     :class:`~aerotact.perception.texture.runtime.OnnxTextureModel` reads.

PyTorch, ``onnx`` and ``onnxruntime.quantization`` are imported only by the functions.
"""

from __future__ import annotations

import copy
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np

from aerotact.files import atomic_path
from aerotact.perception.texture.model import TextureClassifier
from aerotact.perception.texture.runtime import OnnxTextureModel, onnx_sha256

__all__ = ["calibration_frames", "export_onnx", "quantize_onnx"]


def export_onnx(clf: TextureClassifier, path: str | Path, opset: int = 17) -> Path:
    """Export network + softmax to ONNX (input ``x`` (N, 3, h, w) float32 -> ``p`` (N, C)).

    The header (classes, input size, frame shape, input mode, normalisation) goes into
    ``metadata_props``; the difference to the reference is taken before the graph (the
    same numpy preprocessing as the PyTorch model), so the graph is the network alone.
    """
    import onnx
    import torch

    class _Net(torch.nn.Module):
        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, x):
            return torch.softmax(self.m(x), dim=1)

    path = Path(path)
    net = _Net(copy.deepcopy(clf.model).cpu().eval())
    x = torch.zeros(1, 3, *clf.input_size)
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw.onnx"
        with warnings.catch_warnings():
            # The TorchScript exporter (deprecated, but it needs no onnxscript) handles ResNet18 exactly.
            warnings.simplefilter("ignore", DeprecationWarning)
            torch.onnx.export(net, (x,), str(raw), input_names=["x"], output_names=["p"], opset_version=opset,
                              dynamic_axes={"x": {0: "n"}, "p": {0: "n"}}, dynamo=False)
        m = onnx.load(str(raw))
    _save_with_header(m, clf.header(), path)
    return path


def _save_with_header(m, header: dict, path: Path) -> None:
    """Write ``m`` to ``path`` (atomically) with ``header`` and the payload checksum
    (``onnx_sha256``) as its ``metadata_props``, replacing any it had."""
    import onnx

    del m.metadata_props[:]
    header = {k: v for k, v in header.items() if k != "sha256"}
    header["sha256"] = onnx_sha256(m.SerializeToString(), header)
    for k, v in header.items():
        e = m.metadata_props.add()
        e.key, e.value = k, json.dumps(v)
    with atomic_path(path) as tmp:
        onnx.save(m, str(tmp))


def quantize_onnx(fp32_path: str | Path, out_path: str | Path, calibration: np.ndarray | None = None,
                  mode: str = "static", reference: np.ndarray | None = None) -> Path:
    """int8 quantisation of an exported model (onnxruntime.quantization).

    Parameters
    ----------
    fp32_path, out_path : path
    calibration : (N, H, W, 3) uint8, optional
        Camera frames for the static activation ranges (required for ``"static"``; 64-256
        frames of all classes are plenty).
    reference : (H, W, 3) uint8, optional
        The calibration frames' no-contact reference (a referenced model needs it).
    mode : str
        ``"static"`` (QDQ, per-channel int8 weights, uint8 activations: the fast one on
        AVX512-VNNI CPUs) or ``"dynamic"`` (weights only; convolutions stay slow).
    """
    import onnx
    from onnxruntime import quantization as q

    src = OnnxTextureModel(fp32_path)
    header = src.header
    if mode not in ("static", "dynamic"):
        raise ValueError(f"quantisation mode {mode!r}; allowed: 'static', 'dynamic'")
    if mode == "static" and (calibration is None or len(calibration) == 0):
        raise ValueError("static quantisation needs calibration frames (N, H, W, 3) uint8")
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "int8.onnx"
        if mode == "dynamic":
            q.quantize_dynamic(str(fp32_path), str(raw), weight_type=q.QuantType.QInt8)
        else:
            x = src.preprocess(calibration, reference)
            # BatchNorm folded and shapes inferred first: without it onnxruntime leaves 16 of
            # ResNet18's 20 convolutions in float between Dequantize/Quantize pairs and the "int8"
            # model is 1.4x slower than fp32 (docs/performance.md); with it every conv is int8.
            pre = Path(tmp) / "pre.onnx"
            _preprocess_for_quantisation(Path(fp32_path), pre)

            class _Reader(q.CalibrationDataReader):
                def __init__(self):
                    self.it = iter([{"x": x[i:i + 1]} for i in range(len(x))])

                def get_next(self):
                    return next(self.it, None)

            q.quantize_static(str(pre), str(raw), _Reader(), quant_format=q.QuantFormat.QDQ,
                              per_channel=True, activation_type=q.QuantType.QUInt8, weight_type=q.QuantType.QInt8,
                              calibrate_method=q.CalibrationMethod.MinMax)
        m = onnx.load(str(raw))
    _save_with_header(m, {**header, "quantization": f"int8-{mode}"}, Path(out_path))
    return Path(out_path)


def calibration_frames(split, n: int = 128, seed: int = 0,
                       referenced: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Frames for :func:`quantize_onnx`'s static ranges: ``n`` frames of a split
    (``FrameSource``: ``frame(i)``, ``reference(i)``) drawn without replacement with ``seed``,
    (n, H, W, 3) uint8, and the reference of the first of them (H, W, 3) uint8 (None when
    ``referenced`` is False): the activation ranges of one sensor's stream, its frames against
    one reference."""
    if len(split) == 0:
        raise ValueError("calibration needs frames; the split is empty")
    idx = np.random.default_rng(seed).choice(len(split), min(int(n), len(split)), replace=False)
    frames = np.stack([split.frame(int(i)) for i in idx])
    return frames, (split.reference(int(idx[0])) if referenced else None)


def _preprocess_for_quantisation(src: Path, dst: Path) -> None:
    """onnxruntime's ``quant_pre_process`` (BatchNorm folding, shape inference), keeping the
    model's aerotact header (``metadata_props``) that the texture loaders check."""
    import onnx
    from onnxruntime.quantization.shape_inference import quant_pre_process

    quant_pre_process(str(src), str(dst))
    meta = {p.key: p.value for p in onnx.load(str(src)).metadata_props}
    m = onnx.load(str(dst))
    del m.metadata_props[:]
    for k, v in meta.items():
        e = m.metadata_props.add()
        e.key, e.value = k, v
    onnx.save(m, str(dst))
