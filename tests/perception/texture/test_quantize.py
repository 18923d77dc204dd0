"""int8 quantisation of the texture network (perception.texture.export.quantize_onnx): every
convolution int8, the stem run as a space-to-depth convolution where the runtime gives the plain
graph's likelihoods bit for bit with it, the plain graph kept (with a warning) where it does not,
the header saying which."""

import logging
import platform
import warnings

import numpy as np
import onnx
import pytest
import torch
from numpy.lib.stride_tricks import sliding_window_view
from onnx import numpy_helper

from aerotact.metadata import cpu_info, has_vnni
from aerotact.perception.texture import TextureClassifier, build_resnet18, export_onnx, load_model
from aerotact.perception.texture import export as ex
from tests.perception.texture.synthetic import SyntheticFrames


def _int8_sums_exact() -> bool:
    """Whether onnxruntime's int8 convolutions sum their products exactly in 32 bits on this CPU:
    x86 with VNNI, or ARM's dot products. x86 without VNNI (AVX2's u8s8 kernels) adds the products
    in pairs in 16 bits with saturation, where the stem's rewrite may change the result."""
    if platform.machine().lower() in ("aarch64", "arm64"):
        return True
    return has_vnni(cpu_info()["cpu_simd"])


@pytest.fixture(scope="module", params=[(32, 40), (33, 41)], ids=["even", "odd"])
def int8_pair(request, tmp_path_factory):
    """(plain int8, int8 as quantize_onnx keeps it, frames, reference, the space-to-depth warnings
    of that quantisation, input size, what it logged at WARNING) for an untrained network at an even and an odd input size (the odd
    one pads 4 px at the bottom and right)."""
    d = tmp_path_factory.mktemp("q")
    torch.manual_seed(0)
    clf = TextureClassifier(build_resnet18(), input_size=request.param)
    export_onnx(clf, d / "fp32.onnx")
    src = SyntheticFrames(3, 5)
    frames = np.stack([src.frame(i) for i in range(len(src))])
    logged: list[str] = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = lambda r: logged.append(r.getMessage())
    logging.getLogger().addHandler(handler)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ex.quantize_onnx(d / "fp32.onnx", d / "s2d.onnx", frames[::2], reference=src.reference(0))
    finally:
        logging.getLogger().removeHandler(handler)
    mp = pytest.MonkeyPatch()
    mp.setattr(ex, "stem_space_to_depth", lambda m, hw: False)  # the graph as onnxruntime quantised it
    try:
        ex.quantize_onnx(d / "fp32.onnx", d / "plain.onnx", frames[::2], reference=src.reference(0))
    finally:
        mp.undo()
    said = [str(w.message) for w in caught if "space-to-depth" in str(w.message)]
    return d / "plain.onnx", d / "s2d.onnx", frames, src.reference(0), said, request.param, logged


def test_the_header_names_the_graph_kept_and_its_likelihoods_are_the_plain_graphs(int8_pair):
    plain, kept, frames, ref, said, _, _ = int8_pair
    a, b = load_model(plain, 1), load_model(kept, 1)
    assert a.header["quantization"] == "int8-static"
    assert "SpaceToDepth" not in [n.op_type for n in onnx.load(str(plain)).graph.node]
    ops = [n.op_type for n in onnx.load(str(kept)).graph.node]
    if b.header["quantization"] == "int8-static-s2d":
        assert "SpaceToDepth" in ops and "Pad" in ops and not said
    else:
        # the runtime's sums differ with the rewrite here: the plain graph is kept, and said so
        assert b.header["quantization"] == "int8-static" and "SpaceToDepth" not in ops
        assert len(said) == 1 and "the plain graph is kept" in said[0]
    pa, pb = a.predict_proba(frames, reference=ref), b.predict_proba(frames, reference=ref)
    assert pa.shape == (len(frames), 7) and np.isfinite(pa).all()
    np.testing.assert_array_equal(pa, pb)  # the frames not used for calibration too


@pytest.mark.skipif(not _int8_sums_exact(), reason="onnxruntime's int8 sums saturate in 16-bit pairs on this CPU "
                    "(x86 without VNNI): the plain graph is kept, as the test above checks")
def test_the_rewrite_is_kept_where_int8_sums_are_exact(int8_pair):
    _, kept, _, _, said, _, _ = int8_pair
    assert load_model(kept, 1).header["quantization"] == "int8-static-s2d" and not said


def _conv_int(x: np.ndarray, w: np.ndarray, stride: int) -> np.ndarray:
    """A valid convolution in int64: x (N, C, H, W), w (O, C, k, k) -> (N, O, OH, OW)."""
    k = w.shape[-1]
    win = sliding_window_view(x, (k, k), axis=(2, 3))[:, :, ::stride, ::stride]
    return np.einsum("ncijkl,ockl->noij", win.astype(np.int64), w.astype(np.int64))


def test_the_rewritten_stem_makes_the_same_integer_sums_on_every_cpu(int8_pair):
    """The rewrite's claim checked in exact integers, apart from any runtime: the padded,
    space-to-depth input convolved with the rearranged 4 x 4 weights makes each output of the
    7 x 7 stride-2 stem (pad 3 with the zero point) as the same sum."""
    plain, _, _, _, _, (h, w), _ = int8_pair
    m = onnx.load(str(plain))
    g = m.graph
    q = next(n for n in g.node if n.op_type == "QuantizeLinear" and n.input[0] == g.input[0].name)
    inits = {i.name: numpy_helper.to_array(i) for i in g.initializer}
    zp = int(inits[q.input[2]])
    w7 = next(v for v in inits.values() if v.dtype == np.int8 and v.shape[1:] == (3, 7, 7))
    x = np.random.default_rng(0).integers(0, 256, (2, 3, h, w)).astype(np.int64)
    # the plain stem: zero-point padding contributes (zp - zp) * w = 0
    ref = _conv_int(np.pad(x - zp, ((0, 0), (0, 0), (3, 3), (3, 3))), w7, 2)

    assert ex.stem_space_to_depth(m, (h, w))
    inits = {i.name: numpy_helper.to_array(i) for i in m.graph.initializer}
    pads = inits["stem_s2d_pads"]
    w12 = next(v for v in inits.values() if v.dtype == np.int8 and v.shape[1:] == (12, 4, 4))
    xp = np.pad(x, [(int(pads[i]), int(pads[i + 4])) for i in range(4)], constant_values=zp)
    n, c, hp, wp = xp.shape
    # ONNX's SpaceToDepth, from its specification
    blocks = xp.reshape(n, c, hp // 2, 2, wp // 2, 2).transpose(0, 3, 5, 1, 2, 4).reshape(n, 4 * c, hp // 2, wp // 2)
    out = _conv_int(blocks - zp, w12, 1)
    assert out.shape == ref.shape
    np.testing.assert_array_equal(out, ref)
    # and a wrong arrangement would show: the blocks' rows in the other order
    assert not np.array_equal(_conv_int(blocks - zp, w12[:, :, ::-1], 1), ref)


def test_the_stem_rewrite_leaves_other_graphs_alone(int8_pair, tmp_path):
    plain = int8_pair[0]
    fp32 = onnx.load(str(plain.parent / "fp32.onnx"))  # its input goes into the Conv, not a QuantizeLinear
    before = fp32.SerializeToString()
    assert not ex.stem_space_to_depth(fp32, (32, 40)) and fp32.SerializeToString() == before
    m = onnx.load(str(plain))
    conv = next(n for n in m.graph.node if n.op_type == "Conv")
    for a in conv.attribute:
        if a.name == "strides":
            a.ints[:] = [1, 1]  # not ResNet's stem any more
    before = m.SerializeToString()
    assert not ex.stem_space_to_depth(m, (32, 40)) and m.SerializeToString() == before


def test_the_pre_processed_graph_keeps_the_header_and_the_pre_processing_mark(int8_pair, tmp_path):
    from onnxruntime.quantization.quant_utils import model_has_pre_process_metadata

    src = int8_pair[0].parent / "fp32.onnx"
    ex._preprocess_for_quantisation(src, tmp_path / "pre.onnx")
    before = {p.key: p.value for p in onnx.load(str(src)).metadata_props}
    m = onnx.load(str(tmp_path / "pre.onnx"))
    assert before.items() <= {p.key: p.value for p in m.metadata_props}.items()
    assert model_has_pre_process_metadata(m)  # quantize_static's check
    assert not [msg for msg in int8_pair[6] if "pre-processing" in msg]  # so it did not warn
