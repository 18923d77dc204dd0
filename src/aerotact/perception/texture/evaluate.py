"""Texture-recognition metrics: per-frame accuracy and confusion, latency, contact sequences.

In:  true and predicted labels, or a model (anything with ``predict_proba`` and ``classes``)
     with frames or contact sequences.
Out: metric dicts (JSON-able) and a confusion-matrix PNG. Matplotlib is imported only to plot.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from aerotact.perception.texture.model import check_frames
from aerotact.perception.texture.runtime import TextureRecognizer
from aerotact.types import CONTACT_LABEL

__all__ = ["classification_metrics", "plot_confusion", "median_ms_per_frame", "predict_split", "sequence_accuracy"]


def predict_split(model, split, batch_size: int = 64, progress=None) -> np.ndarray:
    """Class likelihoods of every frame of a split (``frame(i)``, and ``reference(i)`` for a
    referenced model: each frame against its own sensor's reference) -> (N, C) float32."""
    referenced = bool(getattr(model, "referenced", False))
    out = []
    for lo in range(0, len(split), batch_size):
        idx = range(lo, min(len(split), lo + batch_size))
        x = np.concatenate([model.preprocess(split.frame(i), split.reference(i) if referenced else None)
                            for i in idx])
        out.append(model.predict_input(x))
        if progress is not None:
            progress(len(idx))
    return np.concatenate(out)


def classification_metrics(y_true: np.ndarray, y_pred: np.ndarray, classes: Sequence[str]) -> dict:
    """Accuracy, per-class accuracy (recall) and the confusion matrix (rows: truth, cols: prediction)
    over the class-labelled frames; frames labelled ``CONTACT_LABEL`` (contact, none of the
    textures) are counted apart, under ``contact_only``: how many, and how many the model called
    something other than ``none``.

    Raises
    ------
    ValueError
        A label or prediction outside the classes (or a contact-only frame without a ``none`` class).
    """
    y_true, y_pred = np.asarray(y_true, np.int64), np.asarray(y_pred, np.int64)
    n = len(classes)
    unknown = y_true == CONTACT_LABEL
    bad = ((y_true < 0) & ~unknown) | (y_true >= n) | (y_pred < 0) | (y_pred >= n)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"frame {i}: label {y_true[i]} / prediction {y_pred[i]} outside the {n} classes "
                         f"{list(classes)} (labels may also be CONTACT_LABEL {CONTACT_LABEL})")
    cm = np.zeros((n, n), np.int64)
    np.add.at(cm, (y_true[~unknown], y_pred[~unknown]), 1)
    rows = cm.sum(1)
    per = {c: (float(cm[i, i] / rows[i]) if rows[i] else None) for i, c in enumerate(classes)}
    out = {"accuracy": float(np.trace(cm) / max(1, cm.sum())), "per_class_accuracy": per,
           "classes": list(classes), "confusion_matrix": cm.tolist(), "n": int(cm.sum())}
    if unknown.any():
        if "none" not in classes:
            raise ValueError(f"contact-only frames (label {CONTACT_LABEL}) need a 'none' class; the classes are "
                             f"{list(classes)}")
        as_contact = int((y_pred[unknown] != list(classes).index("none")).sum())
        out["contact_only"] = {"n": int(unknown.sum()), "as_contact": as_contact,
                               "rate": as_contact / int(unknown.sum())}
    return out


def plot_confusion(cm: np.ndarray, classes: Sequence[str], path: str | Path, title: str = "") -> Path:
    """Write a row-normalised confusion matrix (counts in the cells) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cm = np.asarray(cm, float)
    norm = cm / np.maximum(cm.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    for i in range(len(classes)):
        for j in range(len(classes)):
            if cm[i, j]:
                ax.text(j, i, f"{norm[i, j]:.2f}\n({int(cm[i, j])})", ha="center", va="center", fontsize=7,
                        color="white" if norm[i, j] > 0.5 else "black")
    ax.set_xticks(range(len(classes)), classes, rotation=45, ha="right")
    ax.set_yticks(range(len(classes)), classes)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title or "texture confusion matrix (per frame)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def median_ms_per_frame(model, frames: np.ndarray, repeat: int = 50, warmup: int = 5,
                        reference: np.ndarray | None = None) -> float:
    """Median wall time of ``model.predict_proba`` on single frames (incl. preprocessing: the
    difference to ``reference`` for a referenced model, whose resized reference is kept as the
    in-loop recogniser keeps it) [ms]."""
    frames = check_frames(frames, None)
    if reference is not None:
        model.set_reference(reference)
    for i in range(warmup):
        model.predict_proba(frames[i % len(frames)])
    ts = []
    for i in range(repeat):
        t = time.perf_counter()
        model.predict_proba(frames[i % len(frames)])
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1e3)


def sequence_accuracy(model, sequences: Sequence, after_s: float = 1.0, **recognizer_kwargs) -> dict:
    """Temporal-belief accuracy on contact sequences.

    For each sequence (``frames``, ``t_s``, ``texture``, ``contact_start_s``, and ``reference``
    for a referenced model), run a fresh
    :class:`TextureRecognizer` and check its texture at the first frame ``after_s`` after the
    true contact start, and on every in-contact frame from then on.

    Returns
    -------
    dict
        ``sequence_accuracy`` (fraction right at ``after_s``), ``sequence_accuracy_all_after``
        (fraction right on every in-contact frame after ``after_s``), ``per_frame_accuracy``
        (network alone, all frames), ``contact_start_delay_s`` (median detection delay),
        ``n_sequences``, ``failures`` (texture, prediction).
    """
    rec = TextureRecognizer(model, **recognizer_kwargs)
    ok_at, ok_all, delays, frame_ok, frame_n, failures = 0, 0, [], 0, 0, []
    referenced = bool(getattr(model, "referenced", False))
    for seq in sequences:
        rec.reset()
        probs = model.predict_proba(seq.frames, reference=seq.reference if referenced else None)
        frame_ok += int((probs.argmax(1) == seq.labels).sum())
        frame_n += len(seq.labels)
        est = [rec.update_probs(p, t) for p, t in zip(probs, seq.t_s)]
        starts = [e.t_s for e in est if e.event is not None and e.event.kind == "contact_start"]
        if starts:
            delays.append(starts[0] - seq.contact_start_s)
        t_check = seq.contact_start_s + after_s
        k = int(np.searchsorted(seq.t_s, t_check - 1e-9))
        right = k < len(est) and est[k].texture == seq.texture
        ok_at += int(right)
        later = [e.texture == seq.texture for e, lab in zip(est[k:], seq.labels[k:]) if lab != 0]
        ok_all += int(right and all(later))
        if not right:
            failures.append((seq.texture, est[k].texture if k < len(est) else None))
    n = max(1, len(sequences))
    return {"sequence_accuracy": ok_at / n, "sequence_accuracy_all_after": ok_all / n,
            "per_frame_accuracy": frame_ok / max(1, frame_n),
            "contact_start_delay_s": float(np.median(delays)) if delays else None,
            "n_sequences": len(sequences), "failures": failures}
