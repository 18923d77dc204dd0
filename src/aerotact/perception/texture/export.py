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
from aerotact.perception.texture.runtime import OnnxTextureModel, onnx_sha256, session_options

__all__ = ["calibration_frames", "export_onnx", "quantize_onnx", "stem_space_to_depth"]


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
        ``"static"`` (QDQ, per-channel int8 weights, uint8 activations: the fast one, 2.4x
        fp32 on AVX512-VNNI CPUs and about 2x on AVX2-only ones, docs/performance.md) or
        ``"dynamic"`` (weights only; convolutions stay slow).

    A static model's stem (ResNet18's 7 x 7 stride-2 convolution of the 3 colour channels) is
    then run as :func:`stem_space_to_depth` makes it, where its likelihoods are those of the
    plain graph bit for bit on the calibration input (checked here; else the plain graph is
    kept, with a warning): the header's ``quantization`` says which (``"int8-static-s2d"``).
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
    kind = f"int8-{mode}"
    if mode == "static":
        s2d = copy.deepcopy(m)
        if stem_space_to_depth(s2d, header["input_size"]):
            if _same_likelihoods(m, s2d, x):
                m, kind = s2d, "int8-static-s2d"
            else:
                warnings.warn(f"{str(fp32_path)!r}: the int8 stem as a space-to-depth convolution does not give "
                              "the plain graph's likelihoods bit for bit on this runtime; the plain graph is kept")
    _save_with_header(m, {**header, "quantization": kind}, Path(out_path))
    return Path(out_path)


def stem_space_to_depth(m, input_size) -> bool:
    """Rewrite, in place, a quantised (QDQ) ONNX graph whose input goes through a
    QuantizeLinear into a 7 x 7, stride-2, pad-3 convolution of its 3 channels (ResNet18's
    stem): pad the uint8 input with its zero point (3 px, and 3 or 4 at the bottom and right),
    ``SpaceToDepth`` by 2 (12 channels of 2 x 2 pixels) and a 4 x 4 stride-1 convolution whose
    int8 weights are the 7 x 7 ones rearranged, with zeros for the 8th row and column.

    Each output is the same sum of the same integer products (the added ones are 0), so the
    result is the same bit for bit where the runtime sums them exactly in 32 bits (VNNI x86,
    ARM's dot products; onnxruntime's u8s8 kernels on x86 without VNNI add products in pairs
    in 16 bits with saturation, so there the pairing can matter: ``quantize_onnx``'s check is
    made on the machine that quantises). onnxruntime's int8 kernels run the 192-long rows of the
    12-channel convolution about 1.8x faster than the 147-long gathers of the 3-channel one
    (0.29 against 0.51 ms a 120 x 160 frame, one AVX-512 core). Returns False, changing
    nothing, where the graph is not of that form.

    Parameters
    ----------
    m : onnx.ModelProto
    input_size : (int, int)
        The network's input (H, W) [px].
    """
    from onnx import helper, numpy_helper

    g = m.graph
    inits = {i.name: i for i in g.initializer}
    users: dict[str, list] = {}
    for n in g.node:
        for i in n.input:
            users.setdefault(i, []).append(n)

    def only_user(name: str, op: str):
        u = users.get(name, [])
        return u[0] if len(u) == 1 and u[0].op_type == op else None

    q = only_user(g.input[0].name, "QuantizeLinear")
    dq = q and only_user(q.output[0], "DequantizeLinear")
    conv = dq and only_user(dq.output[0], "Conv")
    if conv is None or conv.input[0] != dq.output[0] or len(q.input) < 3:
        return False
    at = {a.name: helper.get_attribute_value(a) for a in conv.attribute}
    auto_pad = at.get("auto_pad", b"NOTSET")
    if (list(at.get("kernel_shape", ())) != [7, 7] or list(at.get("strides", ())) != [2, 2]
            or list(at.get("pads", ())) != [3, 3, 3, 3] or at.get("group", 1) != 1
            or list(at.get("dilations", (1, 1))) != [1, 1] or auto_pad not in (b"NOTSET", "NOTSET")):
        return False
    wdq = next((n for n in g.node if n.output and n.output[0] == conv.input[1]), None)
    if wdq is None or wdq.op_type != "DequantizeLinear" or wdq.input[0] not in inits or len(users[wdq.input[0]]) != 1:
        return False
    w = numpy_helper.to_array(inits[wdq.input[0]])
    if w.ndim != 4 or w.shape[1:] != (3, 7, 7) or w.dtype != np.int8:
        return False
    h, wd = int(input_size[0]), int(input_size[1])
    oh, ow = (h - 1) // 2 + 1, (wd - 1) // 2 + 1  # the stride-2 outputs
    pad_b, pad_r = 2 * (oh - 1) + 8 - h - 3, 2 * (ow - 1) + 8 - wd - 3  # even padded sizes, every 8-row patch inside
    w8 = np.zeros((w.shape[0], 3, 8, 8), np.int8)
    w8[:, :, :7, :7] = w
    # SpaceToDepth (DCR): channel (dy * 2 + dx) * 3 + c of block (a, b) is pixel (2a + dy, 2b + dx) of channel c
    w12 = w8.reshape(-1, 3, 4, 2, 4, 2).transpose(0, 3, 5, 1, 2, 4).reshape(-1, 12, 4, 4)
    inits[wdq.input[0]].CopyFrom(numpy_helper.from_array(np.ascontiguousarray(w12), wdq.input[0]))
    pads = numpy_helper.from_array(np.array([0, 0, 3, 3, 0, 0, pad_b, pad_r], np.int64), "stem_s2d_pads")
    g.initializer.append(pads)
    pad = helper.make_node("Pad", [q.output[0], pads.name, q.input[2]], ["stem_s2d_padded"], mode="constant",
                           name="stem_s2d_pad")
    s2d = helper.make_node("SpaceToDepth", ["stem_s2d_padded"], ["stem_s2d_blocks"], blocksize=2, name="stem_s2d")
    dq.input[0] = "stem_s2d_blocks"
    del conv.attribute[:]
    conv.attribute.extend([helper.make_attribute("kernel_shape", [4, 4]), helper.make_attribute("strides", [1, 1]),
                           helper.make_attribute("pads", [0, 0, 0, 0]), helper.make_attribute("dilations", [1, 1]),
                           helper.make_attribute("group", 1)])
    i = list(g.node).index(dq)
    g.node.insert(i, s2d)
    g.node.insert(i, pad)
    return True


def _same_likelihoods(a, b, x: np.ndarray) -> bool:
    """Whether ONNX models ``a`` and ``b`` give the same likelihoods bit for bit for input ``x``
    (N, 3, h, w) float32 and for the same input scaled past its calibrated range (on one thread
    with ``session_options``: as ``OnnxTextureModel`` runs them)."""
    import onnxruntime as ort

    def run(m, xs):
        s = ort.InferenceSession(m.SerializeToString(), session_options(1), providers=["CPUExecutionProvider"])
        return [s.run(None, {"x": xi})[0] for xi in xs]

    xs = [x[i:i + 16] for i in range(0, len(x), 16)] + [3 * x[:16]]
    return all(np.array_equal(p, r) for p, r in zip(run(a, xs), run(b, xs)))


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
    model's aerotact header (``metadata_props``) that the texture loaders check, and the
    pre-processing's own mark (without it ``quantize_static`` warns that the model was not
    pre-processed)."""
    import onnx
    from onnxruntime.quantization.shape_inference import quant_pre_process

    quant_pre_process(str(src), str(dst))
    m = onnx.load(str(dst))
    meta = {p.key: p.value for p in m.metadata_props}
    meta.update({p.key: p.value for p in onnx.load(str(src)).metadata_props})
    del m.metadata_props[:]
    for k, v in meta.items():
        e = m.metadata_props.add()
        e.key, e.value = k, v
    onnx.save(m, str(dst))
