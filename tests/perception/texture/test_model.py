"""The texture network's preprocessing checks and model file (aerotact.perception.texture.model)."""

import numpy as np
import pytest

from aerotact.perception.texture.model import TextureClassifier, check_frames, parse_input_size
from aerotact.types import TEXTURE_CLASSES

C = len(TEXTURE_CLASSES)


def test_frame_and_size_checks():
    good = np.zeros((240, 320, 3), np.uint8)
    assert check_frames(good).shape == (1, 240, 320, 3)
    with pytest.raises(ValueError, match="uint8"):
        check_frames(good.astype(np.float32))
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        check_frames(np.zeros((240, 320), np.uint8))
    with pytest.raises(ValueError, match="240x320"):
        check_frames(np.zeros((120, 160, 3), np.uint8))
    assert parse_input_size("120x160") == (120, 160)
    for bad in ("120", "7x7", "abcx160", "121x160"):
        with pytest.raises(ValueError, match="input size"):
            parse_input_size(bad)


def test_save_load_roundtrip(tiny_model):
    clf, _, d, va = tiny_model
    clf.save(d / "m.pt")
    back = TextureClassifier.load(d / "m.pt", classes=TEXTURE_CLASSES, input_size=(32, 40))
    frames = np.stack([va.frame(i) for i in range(len(va))])
    ref = va.reference(0)
    p0, p1 = clf.predict_proba(frames, reference=ref), back.predict_proba(frames, reference=ref)
    np.testing.assert_allclose(p0, p1, atol=1e-6)
    assert p0.shape == (len(va), C) and np.allclose(p0.sum(1), 1, atol=1e-5)
    assert back.input_size == (32, 40) and back.mean == clf.mean
    with pytest.raises(ValueError, match="classes"):
        TextureClassifier.load(d / "m.pt", classes=("a", "b"))
    with pytest.raises(ValueError, match="input size"):
        TextureClassifier.load(d / "m.pt", input_size=(120, 160))
    (d / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a texture model"):
        TextureClassifier.load(d / "junk.pt")


def test_model_file_checksum_format_and_planted_pickle(tiny_model, tmp_path):
    import torch

    from tests.planted import RunsOnUnpickle

    clf, _, _, _ = tiny_model
    path = tmp_path / "m.pt"
    clf.save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.pt"]  # no temporary file left
    d = torch.load(path, weights_only=True)
    assert d["format"] == "aerotact.texture-model/3" and len(d["sha256"]) == 64
    for name, edit, match in (
        ("weights", lambda d: d["state_dict"]["fc.bias"].add_(1e-3), "fails its checksum"),
        ("header", lambda d: d.update(mean=[0.4, 0.5, 0.5]), "fails its checksum"),
        ("version", lambda d: d.update(format="aerotact.texture-model/1"), "format 'aerotact.texture-model/1'"),
    ):
        bad = tmp_path / f"{name}.pt"
        c = torch.load(path, weights_only=True)
        edit(c)
        torch.save(c, bad)
        with pytest.raises(ValueError, match=match) as e:
            TextureClassifier.load(bad)
        assert str(bad) in str(e.value)

    torch.save({"format": "aerotact.texture-model/3", "state_dict": RunsOnUnpickle(tmp_path / "pwned")},
               tmp_path / "evil.pt")
    with pytest.raises(ValueError, match="not a texture model file"):
        TextureClassifier.load(tmp_path / "evil.pt")
    assert not (tmp_path / "pwned").exists()
