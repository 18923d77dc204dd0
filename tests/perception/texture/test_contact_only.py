"""Frames labelled CONTACT_LABEL (contact, none of the textures): their loss, their metrics and
the splits that may carry them (aerotact.perception.texture)."""

import numpy as np
import pytest
import torch

from aerotact.perception.texture import classification_metrics
from aerotact.perception.texture.train import TrainConfig, _check_splits, _loss, train_classifier
from aerotact.types import CONTACT_LABEL, TEXTURE_CLASSES
from tests.perception.texture.synthetic import SyntheticFrames


class _WithContactOnly(SyntheticFrames):
    """SyntheticFrames plus ``k`` frames of a pattern no class has (a bright disc), labelled CONTACT_LABEL."""

    def __init__(self, n_per_class, seed, k):
        super().__init__(n_per_class, seed)
        rng = np.random.default_rng(seed + 100)
        yy, xx = np.mgrid[0:240, 0:320]
        for _ in range(k):
            cx, cy = rng.uniform(100, 220), rng.uniform(80, 160)
            disc = 60.0 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / 600.0)
            self._f.append(np.clip(self._ref.astype(float) + disc[..., None], 0, 255).astype(np.uint8))
        self.labels = np.concatenate([self.labels, np.full(k, CONTACT_LABEL)])


def test_the_loss_of_a_contact_only_frame_is_minus_log_one_minus_p_none():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(5, len(TEXTURE_CLASSES), generator=g)
    y = torch.tensor([0, 3, CONTACT_LABEL, 6, CONTACT_LABEL])
    p = torch.softmax(logits, 1)
    want = (-torch.log(p[[0, 1, 3], [0, 3, 6]]).sum() - torch.log(1 - p[[2, 4], 0]).sum()) / 5
    assert torch.allclose(_loss(logits, y, 0), want, atol=1e-6)
    # without such frames: the plain cross-entropy, bit for bit
    known = torch.tensor([0, 3, 1, 6, 2])
    assert torch.equal(_loss(logits, known, 0), torch.nn.functional.cross_entropy(logits, known))
    # the split among the textures is left free: shifting probability between two textures costs nothing
    a, b = logits[2:3].clone(), logits[2:3].clone()
    b[0, 1], b[0, 2] = a[0, 2], a[0, 1]
    assert torch.allclose(_loss(a, y[2:3], 0), _loss(b, y[2:3], 0))


def test_metrics_count_contact_only_frames_apart():
    y = np.array([0, 1, 2, CONTACT_LABEL, CONTACT_LABEL, CONTACT_LABEL])
    pred = np.array([0, 1, 1, 0, 4, 2])
    m = classification_metrics(y, pred, TEXTURE_CLASSES)
    assert m["n"] == 3 and m["accuracy"] == pytest.approx(2 / 3)
    assert m["contact_only"] == {"n": 3, "as_contact": 2, "rate": pytest.approx(2 / 3)}
    assert np.asarray(m["confusion_matrix"]).sum() == 3
    assert "contact_only" not in classification_metrics(y[:3], pred[:3], TEXTURE_CLASSES)
    with pytest.raises(ValueError, match="label -2"):
        classification_metrics(np.array([0, -2]), np.array([0, 0]), TEXTURE_CLASSES)
    with pytest.raises(ValueError, match="'none'"):
        classification_metrics(np.array([0, CONTACT_LABEL]), np.array([0, 1]), ("flat", "wood_grain"))


def test_splits_with_contact_only_frames_need_a_none_class_and_labelled_frames():
    tr, va = _WithContactOnly(1, 0, 3), SyntheticFrames(1, 1)
    _check_splits(tr, va, TEXTURE_CLASSES)
    with pytest.raises(ValueError, match="no 'none'"):
        _check_splits(tr, va, ("flat",) + TEXTURE_CLASSES[1:] + ("extra",))
    tr.labels = tr.labels.copy()
    tr.labels[-1] = -2
    with pytest.raises(ValueError, match="CONTACT_LABEL"):
        _check_splits(tr, va, TEXTURE_CLASSES)


def test_a_training_with_contact_only_frames_reports_them_on_validation():
    tr, va = _WithContactOnly(3, 0, 8), _WithContactOnly(1, 1, 4)
    cfg = TrainConfig(input_size=(32, 40), epochs=2, batch_size=8, num_threads=2, patience=0)
    clf, hist = train_classifier(tr, va, cfg)
    rates = [e["val_contact_only_as_contact"] for e in hist["epochs"]]
    assert len(rates) == 2 and all(0.0 <= r <= 1.0 for r in rates)
    # val accuracy is over the 7 class-labelled frames only (a multiple of 1/7)
    assert all(abs(e["val_acc"] * 7 - round(e["val_acc"] * 7)) < 1e-9 for e in hist["epochs"])
    assert clf.predict_proba(tr.frame(len(tr) - 1)[None], reference=tr.reference(0)).shape == (1, len(TEXTURE_CLASSES))
