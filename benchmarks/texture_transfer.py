"""Texture recognition on real GelSight frames: what a model trained without a sensor does on it.

Prints one JSON object (docs/texture.md, "Real sensors"):

- ``real``: per real sensor of the taxim package (``--holdout`` marks the one kept out of
  training): p(none) of its no-contact frame against itself as the reference, and of 20 copies
  with fresh camera noise (std U(1, 3) grey levels) and a lighting drift U(0.97, 1.03) against
  the clean one; the fraction of its ball presses classed as contact (argmax not ``none``) and
  their p(none); the marker cue (the gels are markerless: the tracker finds no markers);
- ``sim``: per-frame accuracy on a simulated test split without sensor variation (the
  simulated accuracy before/after, from the same frames) and on ``--data``'s test split (its
  class-labelled frames; indenter presses, if any, as ``data_test_contact_only``);
- ``agreement``: frame by frame on simulated contact sequences, the recogniser's contact state
  against the marker-motion contact event of the onboard stack, and where they disagree;
- ``ms_per_frame_median``: onnxruntime, one thread, reference kept (the in-loop path).

With ``--int8`` all of it is of the int8 model, calibrated as ``aerotact eval texture --int8``.

    PYTHONPATH=src python benchmarks/texture_transfer.py --model M.pt --holdout gelsight \
        [--data D.h5] [--sequences 2] [--int8] > out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np


def real_checks(net, sensor: str, rng: np.random.Generator) -> dict:
    """Background and ball presses of one taxim sensor against its own reference."""
    from aerotact.datasets.texture import taxim_presses
    from aerotact.perception.markers import MarkerTracker

    r = taxim_presses(sensor, net.frame_shape)
    nid = net.classes.index("none")
    p_bg_self = float(net.predict_proba(r.background, reference=r.background)[0, nid])
    noisy = []
    for _ in range(20):
        f = r.background.astype(np.float32) * float(rng.uniform(0.97, 1.03))
        f += rng.normal(0, float(rng.uniform(1, 3)), f.shape)
        noisy.append(np.clip(np.rint(f), 0, 255).astype(np.uint8))
    p_bg = net.predict_proba(np.stack(noisy), reference=r.background)[:, nid]
    p_press = net.predict_proba(r.presses, reference=r.background)
    contact = p_press.argmax(1) != nid
    try:
        MarkerTracker(r.background)
        markers = "tracked"
    except ValueError as exc:
        markers = f"unavailable: {str(exc).split(';')[0]}"
    return {"sensor": sensor, "p_none_background_self": p_bg_self,
            "p_none_background_noisy_min": float(p_bg.min()), "p_none_background_noisy_median": float(np.median(p_bg)),
            "n_presses": int(len(contact)), "presses_contact_fraction": float(contact.mean()),
            "presses_p_none_median": float(np.median(p_press[:, nid])),
            "presses_p_none_max": float(p_press[:, nid].max()),
            "presses_missed": [int(i) for i in np.flatnonzero(~contact)],
            "press_labels": {c: int((p_press.argmax(1) == k).sum()) for k, c in enumerate(net.classes)},
            "marker_cue": markers}


def sim_accuracy(net, split) -> dict:
    """Accuracy over the class-labelled frames, and the indenter (contact-only) frames called contact."""
    from aerotact.perception.texture import classification_metrics, predict_split

    m = classification_metrics(split.labels, predict_split(net, split).argmax(1), net.classes)
    return {"accuracy": m["accuracy"], "n": m["n"], **({"contact_only": m["contact_only"]} if "contact_only" in m
                                                        else {})}


def agreement(net, n_seq: int) -> dict:
    """The recogniser's contact state vs the marker contact event on simulated sequences."""
    from aerotact.datasets.texture import TextureGenConfig, generate_sequences
    from aerotact.perception.contact import ContactDetector, MarkerContactConfig, marker_signal_px
    from aerotact.perception.markers import MarkerTracker
    from aerotact.perception.texture import TextureRecognizer

    seqs = generate_sequences(n_seq, seed=0, config=TextureGenConfig(sensor_variation=False))
    rec = TextureRecognizer(net)
    n = agree = 0
    tex_only = mark_only = 0
    where = []
    for k, s in enumerate(seqs):
        tracker = MarkerTracker(s.reference)
        det = ContactDetector(MarkerContactConfig())
        rec.reset()
        rec.set_reference(s.reference)
        for i, (f, t) in enumerate(zip(s.frames, s.t_s)):
            det.update(marker_signal_px(tracker.update(f)), float(t))
            e = rec.update(f, float(t))
            n += 1
            if e.in_contact == det.in_contact:
                agree += 1
            else:
                tex_only += int(e.in_contact)
                mark_only += int(det.in_contact)
                where.append((k, i, round(float(t), 3), "texture" if e.in_contact else "markers",
                              round(float(s.normal_force_n[i]), 2)))
    return {"frames": n, "agree_fraction": agree / max(1, n), "texture_only": tex_only, "markers_only": mark_only,
            "n_sequences": len(seqs),
            "disagreements_sample": where[:12],
            "note": "disagreements are (sequence, frame, t_s, which cue says contact, F_n [N])"}


def _int8(net, fp32: Path, out: Path, a) -> Path:
    """The int8 model, calibrated as `aerotact eval texture --int8` does."""
    from aerotact.datasets.texture import TextureGenConfig, generate_split, load_dataset
    from aerotact.perception.texture import quantize_onnx

    if a.data is not None:
        ds = load_dataset(a.data, ["val"])
        src = ds["val"]
    else:
        src = generate_split(a.sim_test_per_class, 0, "test", TextureGenConfig(sensor_variation=False))
    idx = np.random.default_rng(0).choice(len(src), min(128, len(src)), replace=False)
    cal = np.stack([src.frame(int(i)) for i in idx])
    return quantize_onnx(fp32, out, cal, "static", reference=src.reference(int(idx[0])))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=Path)
    ap.add_argument("--holdout", required=True, choices=("gelsight_mini", "gelsight"))
    ap.add_argument("--data", type=Path, default=None, help="the training dataset (its test split is scored)")
    ap.add_argument("--sequences", type=int, default=2, help="contact sequences per texture for the agreement")
    ap.add_argument("--sim-test-per-class", type=int, default=40)
    ap.add_argument("--int8", action="store_true", help="score the int8 model instead, calibrated as `aerotact eval "
                    "texture --int8` does (128 frames of --data's val split, or of the plain test frames, against "
                    "the first one's reference)")
    a = ap.parse_args(argv)

    from aerotact.datasets.texture import TAXIM_SENSORS, TextureGenConfig, generate_split, load_dataset
    from aerotact.perception.texture import OnnxTextureModel, TextureClassifier, export_onnx, median_ms_per_frame

    clf = TextureClassifier.load(a.model)
    with tempfile.TemporaryDirectory() as tmp:
        onnx = Path(tmp) / "m.onnx"
        export_onnx(clf, onnx)
        net = OnnxTextureModel(onnx, num_threads=1)
        if a.int8:
            net = OnnxTextureModel(_int8(net, onnx, Path(tmp) / "m_int8.onnx", a), num_threads=1)
        rng = np.random.default_rng(0)
        out = {"model": str(a.model), "holdout": a.holdout, "input_mode": clf.input_mode, "int8": a.int8,
               "input_size": list(clf.input_size),
               "real": {s: {**real_checks(net, s, rng), "held_out": s == a.holdout} for s in TAXIM_SENSORS}}
        print("real frames done", file=sys.stderr)
        plain = generate_split(a.sim_test_per_class, 0, "test", TextureGenConfig(sensor_variation=False))
        out["sim"] = {"plain_test_accuracy": sim_accuracy(net, plain)["accuracy"], "plain_test_n": len(plain)}
        if a.data is not None:
            sp = load_dataset(a.data, ["test"])["test"]
            d = sim_accuracy(net, sp)
            out["sim"].update(data_test_accuracy=d["accuracy"], data_test_n=d["n"], data=str(a.data))
            if "contact_only" in d:
                out["sim"]["data_test_contact_only"] = d["contact_only"]
        print("simulated test done", file=sys.stderr)
        if a.sequences > 0:
            out["agreement"] = agreement(net, a.sequences)
        frames = np.stack([plain.frame(i) for i in range(0, len(plain), max(1, len(plain) // 20))])
        out["ms_per_frame_median"] = median_ms_per_frame(net, frames, repeat=100, reference=plain.reference(0))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
