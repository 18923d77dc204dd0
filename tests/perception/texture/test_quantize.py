"""int8 quantisation of the texture network (perception.texture.export.quantize_onnx): every
convolution int8, the stem run as a space-to-depth convolution with the plain graph's
likelihoods bit for bit, the header saying so."""

import numpy as np
import onnx
import pytest
import torch

from aerotact.perception.texture import TextureClassifier, build_resnet18, export_onnx, load_model
from aerotact.perception.texture import export as ex
from tests.perception.texture.synthetic import SyntheticFrames


@pytest.fixture(scope="module", params=[(32, 40), (33, 41)], ids=["even", "odd"])
def int8_pair(request, tmp_path_factory):
    """(plain int8, int8 with the rewritten stem, frames, reference) for an untrained network at
    an even and an odd input size (the odd one pads 4 px at the bottom and right)."""
    d = tmp_path_factory.mktemp("q")
    torch.manual_seed(0)
    clf = TextureClassifier(build_resnet18(), input_size=request.param)
    export_onnx(clf, d / "fp32.onnx")
    src = SyntheticFrames(3, 5)
    frames = np.stack([src.frame(i) for i in range(len(src))])
    ex.quantize_onnx(d / "fp32.onnx", d / "s2d.onnx", frames[::2], reference=src.reference(0))
    mp = pytest.MonkeyPatch()
    mp.setattr(ex, "stem_space_to_depth", lambda m, hw: False)  # the graph as onnxruntime quantised it
    try:
        ex.quantize_onnx(d / "fp32.onnx", d / "plain.onnx", frames[::2], reference=src.reference(0))
    finally:
        mp.undo()
    return d / "plain.onnx", d / "s2d.onnx", frames, src.reference(0)


def test_the_stem_rewrite_gives_the_plain_graphs_likelihoods_bit_for_bit(int8_pair):
    plain, s2d, frames, ref = int8_pair
    a, b = load_model(plain, 1), load_model(s2d, 1)
    assert a.header["quantization"] == "int8-static" and b.header["quantization"] == "int8-static-s2d"
    ops = [n.op_type for n in onnx.load(str(s2d)).graph.node]
    assert "SpaceToDepth" in ops and "Pad" in ops
    assert "SpaceToDepth" not in [n.op_type for n in onnx.load(str(plain)).graph.node]
    pa, pb = a.predict_proba(frames, reference=ref), b.predict_proba(frames, reference=ref)
    assert pa.shape == (len(frames), 7) and np.isfinite(pa).all()
    np.testing.assert_array_equal(pa, pb)  # the frames not used for calibration too


def test_the_stem_rewrite_leaves_other_graphs_alone(int8_pair, tmp_path):
    plain, _, _, _ = int8_pair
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
