"""ONNX export: same probabilities as eager PyTorch, header checks, the runtime path without PyTorch."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import aerotact
from aerotact.perception.texture.export import export_onnx
from aerotact.perception.texture.runtime import OnnxTextureModel, TextureRecognizer
from aerotact.types import TEXTURE_CLASSES

C = len(TEXTURE_CLASSES)


@pytest.fixture(scope="module")
def onnx_path(tiny_model):
    clf, _, d, _ = tiny_model
    return export_onnx(clf, d / "m.onnx")


def test_onnx_matches_eager_and_checks(tiny_model, onnx_path):
    clf, _, _, va = tiny_model
    om = OnnxTextureModel(onnx_path, num_threads=1, classes=TEXTURE_CLASSES)
    frames = np.stack([va.frame(i) for i in range(len(va))])
    ref = va.reference(0)
    assert np.abs(om.predict_proba(frames, reference=ref) - clf.predict_proba(frames, reference=ref)).max() < 1e-4
    assert om.input_mode == "difference" and om.referenced
    om.set_reference(ref)
    assert om.input_size == (32, 40) and om.classes == TEXTURE_CLASSES
    with pytest.raises(ValueError, match="classes"):
        OnnxTextureModel(onnx_path, classes=("none", "x"))
    with pytest.raises(ValueError, match="input size"):
        OnnxTextureModel(onnx_path, input_size=(96, 128))
    with pytest.raises(ValueError, match="uint8"):
        om.predict_proba(frames.astype(np.float64))
    with pytest.raises(ValueError, match="does not match"):
        om.predict_proba(np.zeros((100, 100, 3), np.uint8))
    rec = TextureRecognizer(onnx_path, reference=ref)
    est = rec.update(ref, 0.0)
    assert est.probs.shape == (C,) and est.texture == "none" and est.lambda_ == 0
    with pytest.raises(ValueError, match="one frame"):
        rec.update(frames)


def test_onnx_recognition_does_not_import_torch(onnx_path):
    code = (
        "import sys, numpy as np\n"
        "from aerotact.perception.texture import TextureRecognizer\n"
        f"rec = TextureRecognizer({str(onnx_path)!r})\n"
        "rec.update(np.zeros((240, 320, 3), np.uint8), 0.0)\n"
        "print(sorted(m for m in ('torch', 'torchvision', 'onnx', 'matplotlib') if m in sys.modules))\n"
    )
    # a fresh interpreter importing this same aerotact (the test process has imported torch)
    env = {**os.environ, "PYTHONPATH": str(Path(aerotact.__file__).resolve().parents[1])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "[]"


def test_onnx_checksum_covers_network_and_header(onnx_path, tmp_path):
    import onnx

    m = onnx.load(str(onnx_path))
    meta = {p.key: p.value for p in m.metadata_props}
    assert meta["format"] == '"aerotact.texture-model/3"' and len(meta["sha256"]) == 66  # JSON text
    assert meta["input_mode"] == '"difference"'
    init = m.graph.initializer[0]
    raw = bytearray(onnx.numpy_helper.to_array(init).astype(np.float32).tobytes())
    raw[:4] = np.float32(1.2345).tobytes()
    changed = onnx.load(str(onnx_path))
    changed.graph.initializer[0].CopyFrom(onnx.numpy_helper.from_array(
        np.frombuffer(bytes(raw), np.float32).reshape(tuple(init.dims)), init.name))
    onnx.save(changed, str(tmp_path / "w.onnx"))
    relabel = onnx.load(str(onnx_path))
    for p in relabel.metadata_props:
        if p.key == "classes":
            p.value = p.value.replace("wood_grain", "wood")
    onnx.save(relabel, str(tmp_path / "h.onnx"))
    for bad in (tmp_path / "w.onnx", tmp_path / "h.onnx"):
        with pytest.raises(ValueError, match="fails its checksum") as e:
            OnnxTextureModel(bad)
        assert str(bad) in str(e.value)
