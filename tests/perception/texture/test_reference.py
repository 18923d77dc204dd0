"""Referenced input (frame minus the sensor's no-contact reference): invariance, the refusals,
fine-tuning from a model, and the real frames of the taxim package."""

import numpy as np
import pytest

from aerotact.perception.texture.model import TextureClassifier, build_resnet18
from aerotact.perception.texture.train import TrainConfig, train_classifier
from aerotact.types import TEXTURE_CLASSES
from tests.perception.texture.synthetic import SyntheticFrames


def test_zero_input_where_nothing_touches_whatever_the_sensor(tiny_model):
    clf = tiny_model[0]
    rng = np.random.default_rng(3)
    # two "sensors" with very different backgrounds, each frame equal to its own reference
    bgs = [np.full((240, 320, 3), v, np.uint8) for v in (40, 200)] + [rng.integers(0, 255, (240, 320, 3), np.uint8)]
    xs = [clf.preprocess(b, reference=b) for b in bgs]
    for x in xs:
        assert x.shape == (1, 3, 32, 40) and not x.any()
    p = np.stack([clf.predict_proba(b, reference=b)[0] for b in bgs])
    np.testing.assert_array_equal(p[0], p[1])
    np.testing.assert_array_equal(p[0], p[2])
    # the same contact on two backgrounds gives the same input (difference, not the frame)
    bump = np.zeros((240, 320, 3), np.int16)
    bump[100:140, 140:180] = 30
    a, b = (clf.preprocess((bg.astype(np.int16) * 0 + 100 + bump).astype(np.uint8),
                           reference=np.full((240, 320, 3), 100, np.uint8)) for bg in bgs[:2])
    np.testing.assert_array_equal(a, b)
    assert a.max() > 0


def test_input_mode_refusals_name_the_model(tiny_model, tmp_path):
    import torch

    clf, _, _, va = tiny_model
    # the package's shared model: a test of another module (a recogniser built on it) may have
    # given it a reference on this pytest worker
    clf.set_reference(None)
    frame = va.frame(0)
    with pytest.raises(ValueError, match="no-contact reference") as e:
        clf.predict_proba(frame)
    assert "(in memory)" in str(e.value)
    with pytest.raises(ValueError, match="reference frame is 120x160.*240x320"):
        clf.predict_proba(frame, reference=np.zeros((120, 160, 3), np.uint8))
    with pytest.raises(ValueError, match="one \\(H, W, 3\\) RGB frame"):
        clf.set_reference(np.zeros((240, 320), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        clf.set_reference(np.zeros((240, 320, 3), np.float32))
    raw = TextureClassifier(build_resnet18(), input_size=(32, 40), input_mode="raw", mean=(0.5,) * 3,
                            std=(0.25,) * 3)
    assert raw.predict_proba(frame).shape == (1, len(TEXTURE_CLASSES))
    with pytest.raises(ValueError, match="reads raw frames"):
        raw.predict_proba(frame, reference=frame)
    raw.save(tmp_path / "raw.pt")
    clf.save(tmp_path / "ref.pt")
    with pytest.raises(ValueError, match="raw.pt.*reads 'raw' input.*needs 'difference'"):
        TextureClassifier.load(tmp_path / "raw.pt", input_mode="difference")
    with pytest.raises(ValueError, match="ref.pt.*reads 'difference' input.*needs 'raw'"):
        TextureClassifier.load(tmp_path / "ref.pt", input_mode="raw")
    loaded = TextureClassifier.load(tmp_path / "raw.pt")
    with pytest.raises(ValueError, match="raw.pt.*reads raw frames"):
        loaded.set_reference(frame)
    # a model file from before referenced input (format /2) is refused by name
    d = torch.load(tmp_path / "ref.pt", weights_only=True)
    d["format"] = "aerotact.texture-model/2"
    torch.save(d, tmp_path / "old.pt")
    with pytest.raises(ValueError, match="old.pt.*model/2.*raw frames.*retrain"):
        TextureClassifier.load(tmp_path / "old.pt")


def test_recognizer_takes_the_first_frame_as_reference(tiny_model):
    from aerotact.perception.texture import TextureRecognizer

    clf, _, _, va = tiny_model
    rec = TextureRecognizer(clf)
    e0 = rec.update(va.frame(5), 0.0)
    # the first frame is the reference: zero input, the model's p for an untouched gel
    np.testing.assert_allclose(e0.probs, clf.predict_proba(va.frame(5), reference=va.frame(5))[0], atol=1e-6)
    rec.reset()  # keeps the reference
    e1 = rec.update(va.frame(9), 1 / 30)
    np.testing.assert_allclose(e1.probs, clf.predict_proba(va.frame(9), reference=va.frame(5))[0], atol=1e-6)


class _Subset:
    """Two classes (none, contact) of SyntheticFrames: none = class 0, contact = the others."""

    def __init__(self, src, idx):
        self.src, self.idx = src, np.asarray(idx)
        self.labels = (np.asarray(src.labels)[self.idx] != 0).astype(np.int64)

    def __len__(self):
        return len(self.idx)

    def frame(self, i):
        return self.src.frame(int(self.idx[i]))

    def reference(self, i):
        return self.src.reference(int(self.idx[i]))


def test_fine_tuning_starts_from_the_model_with_a_new_head(tiny_model, tmp_path):
    clf, _, d, _ = tiny_model
    clf.save(tmp_path / "init.pt")
    tr, va = SyntheticFrames(2, 5), SyntheticFrames(1, 6)
    cfg = TrainConfig(init_model=str(tmp_path / "init.pt"), epochs=1, batch_size=4, num_threads=1, augment=False,
                      input_size=(64, 80), input_mode="raw")
    ft, hist = train_classifier(_Subset(tr, range(len(tr))), _Subset(va, range(len(va))), cfg,
                                classes=("none", "contact"))
    # input size, mode and normalisation come from the init model; the backbone starts from it
    assert ft.input_size == clf.input_size and ft.input_mode == "difference" and ft.std == clf.std
    assert ft.classes == ("none", "contact") and ft.model.fc.out_features == 2
    assert ft.info["init_model"]["path"] == str(tmp_path / "init.pt")
    assert len(hist["epochs"]) == 1
    # one epoch at a low learning rate moves the backbone only a little from the init weights
    w0, w1 = clf.model.conv1.weight.detach(), ft.model.conv1.weight.detach()
    assert float((w1 - w0).abs().max()) < 0.1 * float(w0.abs().max())


def test_taxim_real_frames_and_background_compositing():
    pytest.importorskip("taxim")
    from aerotact.datasets.texture.real import composite_on_background, load_backgrounds, taxim_presses

    mini = taxim_presses("gelsight_mini")
    gs = taxim_presses("gelsight")
    assert mini.background.shape == (240, 320, 3) and mini.presses.shape == (24, 240, 320, 3)
    assert gs.presses.shape == (48, 240, 320, 3) and gs.radius_px.min() > 10
    with pytest.raises(ValueError, match="unknown real sensor 'gelsight_r2'"):
        taxim_presses("gelsight_r2")
    with pytest.raises(ValueError, match="neither 'taxim:<sensor>'"):
        load_backgrounds(["/no/such/folder"])
    rng = np.random.default_rng(0)
    ref = np.full((240, 320, 3), 120, np.uint8)
    frame = ref.copy()
    frame[100:120, 100:120] = 160
    f, r = composite_on_background(frame, ref, ref, mini.background, rng)
    # where the simulated frame equals its reference, the composite does too
    same = np.ones((240, 320), bool)
    same[100:120, 100:120] = False
    np.testing.assert_array_equal(f[same], r[same])
    assert (f[~same].astype(int) - r[~same]).mean() > 10


def test_variation_fraction_selects_which_frames_get_the_sensor_variation_ranges():
    from aerotact.perception.texture.train import _augment

    # a flat grey frame + reference: what comes out is the draw's gain per channel (shift and blur
    # keep a flat image flat), so the light range U(0.9, 1.1) x U(0.97, 1.03) is visible as such
    x = np.full((200, 16, 20, 6), 100, np.uint8)
    ratio = {}
    for frac in (0.0, 0.5, 1.0):
        a = _augment(x, np.random.default_rng(0), frac).astype(np.float64)
        r = a[..., :3].mean((1, 2)) / 100.0
        np.testing.assert_allclose(a[..., 3:].mean((1, 2)) / 100.0, r, atol=0.02)  # frame and reference alike
        ratio[frac] = np.abs(r - 1).max(1)
    light = 1.1 * 1.03 - 1 + 0.01
    assert (ratio[0.0] <= light).all()
    outside = {f: float((v > light).mean()) for f, v in ratio.items()}
    # most variation draws leave the light range (0.86 here), about half of them at a fraction 0.5
    assert outside[1.0] > 0.7 and 0.25 < outside[0.5] < 0.6


def test_scale_contrast_scales_the_difference_to_the_reference():
    from aerotact.perception.texture.train import _scale_contrast

    rng = np.random.default_rng(3)
    ref = rng.integers(60, 200, (1, 12, 16, 3))
    frame = np.clip(ref + rng.integers(-40, 41, ref.shape), 0, 255)
    x = np.concatenate([frame, ref], -1).astype(np.uint8).repeat(3, 0)
    out = _scale_contrast(x, np.array([1.0, 0.5, 0.3]))
    np.testing.assert_array_equal(out[0], x[0])  # gain 1: untouched
    np.testing.assert_array_equal(out[..., 3:], x[..., 3:])  # references untouched
    d = x[0, ..., :3].astype(float) - x[0, ..., 3:]
    for i, g in ((1, 0.5), (2, 0.3)):
        np.testing.assert_allclose(out[i, ..., :3].astype(float) - x[i, ..., 3:], g * d, atol=0.5 + 1e-9)
    assert not np.shares_memory(out, x)


def test_contrast_min_scales_the_contact_frames_and_leaves_no_contact_as_it_is(monkeypatch):
    from aerotact.perception.texture import train as tr_mod
    from tests.perception.texture.synthetic import SyntheticFrames

    seen = []
    real = tr_mod._scale_contrast

    def spy(x, gains):
        seen.append((x.copy(), gains.copy()))
        return real(x, gains)

    monkeypatch.setattr(tr_mod, "_scale_contrast", spy)
    src = SyntheticFrames(3, 0)
    cfg = tr_mod.TrainConfig(input_size=(32, 40), epochs=1, batch_size=7, num_threads=1, contrast_min=0.3)
    tr_mod.train_classifier(src, SyntheticFrames(1, 1), cfg)
    x = np.concatenate([b for b, _ in seen])
    g = np.concatenate([gb for _, gb in seen])
    assert len(g) == len(src)
    # the no-contact class is the flat frame: small spread; the textures are stripes
    flat = x[..., :3].astype(float).std((1, 2, 3)) < 15
    assert flat.sum() == 3
    assert (g[flat] == 1.0).all()
    assert (g[~flat] >= 0.3).all() and (g[~flat] < 1.0).all() and g[~flat].min() < 0.6

    seen.clear()
    tr_mod.train_classifier(src, SyntheticFrames(1, 1), cfg.model_copy(update={"contrast_min": 1.0}))
    assert seen == []  # off: not drawn, the augmentation stream as without it


def test_contrast_min_needs_the_difference_input_and_a_no_contact_class():
    from aerotact.perception.texture.train import TrainConfig, train_classifier
    from tests.perception.texture.synthetic import SyntheticFrames

    tr, va = SyntheticFrames(1, 0), SyntheticFrames(1, 1)
    with pytest.raises(ValueError, match="contrast_min 0.3.*'raw' has no reference"):
        train_classifier(tr, va, TrainConfig(input_size=(32, 40), epochs=1, contrast_min=0.3, input_mode="raw"))
    names = tuple(f"t{i}" for i in range(7))
    with pytest.raises(ValueError, match="contrast_min 0.3.*no 'none'"):
        train_classifier(tr, va, TrainConfig(input_size=(32, 40), epochs=1, contrast_min=0.3), classes=names)
    with pytest.raises(ValueError):
        TrainConfig(contrast_min=0.0)
