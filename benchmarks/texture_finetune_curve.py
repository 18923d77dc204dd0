"""Fine-tuning a simulated texture model on a few real frames: accuracy vs frames per class.

The real data are the taxim package's frames of one sensor (``--sensor``): its ball presses
and its no-contact frame. The classes one can honestly build from them are ``none`` and
``contact`` (a ball is none of the six textures). ``none`` frames are the one real no-contact
frame with fresh camera noise (std U(1, 3) grey levels) and a lighting drift U(0.97, 1.03)
each: the only real no-contact frame there is, perturbed as a camera would. The presses are
split once (seeded): ``--test`` presses held out (and as many ``none`` frames, of other noise
draws), 2 + 2 for validation, the rest for training. For each k in ``--per-class`` an
ImageFolder ``ROOT/{train,val,test}/{none,contact}`` + ``ROOT/reference.png`` is written and
``aerotact train texture --init MODEL --data ROOT --classes none,contact`` is run; k = 0 is the
simulated model itself (contact = its argmax is not ``none``). Prints one JSON object and writes
``--png``.

    PYTHONPATH=src python benchmarks/texture_finetune_curve.py --model A.pt --sensor gelsight \
        --per-class 1 2 4 8 16 --out runs/finetune --png runs/finetune/curve.png
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np


def _noisy(bg: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    f = bg.astype(np.float32) * float(rng.uniform(0.97, 1.03))
    f += rng.normal(0, float(rng.uniform(1, 3)), f.shape)
    return np.clip(np.rint(f), 0, 255).astype(np.uint8)


def _write(folder: Path, frames) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i, f in enumerate(frames):
        cv2.imwrite(str(folder / f"{i:03d}.png"), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))


def build_folder(root: Path, bg, train_p, val_p, test_p, k: int, seed: int) -> None:
    rng = np.random.default_rng([seed, 1])
    root.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(root / "reference.png"), cv2.cvtColor(bg, cv2.COLOR_RGB2BGR))
    _write(root / "train" / "contact", train_p[:k])
    _write(root / "train" / "none", [_noisy(bg, rng) for _ in range(k)])
    _write(root / "val" / "contact", val_p)
    _write(root / "val" / "none", [_noisy(bg, np.random.default_rng([seed, 2, i])) for i in range(len(val_p))])
    _write(root / "test" / "contact", test_p)
    _write(root / "test" / "none", [_noisy(bg, np.random.default_rng([seed, 3, i])) for i in range(len(test_p))])


def contact_accuracy(model_path: Path, root: Path) -> float:
    """Accuracy of none vs contact on ROOT/test (any non-none class of the model is contact)."""
    from aerotact.datasets.texture import load_image_folder
    from aerotact.perception.texture import TextureClassifier, predict_split

    clf = TextureClassifier.load(model_path)
    sp = load_image_folder(root, classes=("none", "contact"), max_imbalance=None)["test"]
    pred_contact = predict_split(clf, sp).argmax(1) != clf.classes.index("none")
    return float((pred_contact == (sp.labels == 1)).mean())


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=Path)
    ap.add_argument("--sensor", required=True, choices=("gelsight_mini", "gelsight"))
    ap.add_argument("--per-class", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--test", type=int, default=20, help="presses held out for the test")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest on a loaded machine)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--png", required=True, type=Path)
    a = ap.parse_args(argv)

    from aerotact.datasets.texture import taxim_presses

    r = taxim_presses(a.sensor)
    order = np.random.default_rng(a.seed).permutation(len(r.presses))
    test_p = r.presses[order[:a.test]]
    val_p = r.presses[order[a.test:a.test + 2]]
    train_p = r.presses[order[a.test + 2:]]
    if max(a.per_class) > len(train_p):
        sys.exit(f"error: --per-class {max(a.per_class)} is more than the {len(train_p)} presses left for training")
    curve = []
    for k in a.per_class:
        build_folder(a.out / f"k{k}", r.background, train_p, val_p, test_p, k, a.seed)
    # every folder has the same test split: k = 0 is the simulated model on it
    curve.append({"per_class": 0, "accuracy": contact_accuracy(a.model, a.out / f"k{a.per_class[0]}"),
                  "train_s": 0.0})
    print(f"k=0: {curve[-1]['accuracy']:.3f}", file=sys.stderr)
    for k in a.per_class:
        root = a.out / f"k{k}"
        pt = a.out / f"ft_k{k}.pt"
        cmd = [str(Path(sys.executable).parent / "aerotact"), "train", "texture", "--init", str(a.model), "--data", str(root),
               "--classes", "none,contact", "--epochs", str(a.epochs), "--lr", str(a.lr), "--batch-size",
               str(max(2, min(16, 2 * k))), "--patience", "0", "--threads", str(a.threads), "--out", str(pt), "--force",
               "--json"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            sys.exit(f"error: fine-tuning k={k} failed: {res.stderr.strip().splitlines()[-1]}")
        info = json.loads(res.stdout)
        curve.append({"per_class": k, "accuracy": contact_accuracy(pt, root), "train_s": info["train_s"],
                      "best_val_acc": info["best_val_acc"]})
        print(f"k={k}: {curve[-1]['accuracy']:.3f}", file=sys.stderr)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    ks = [c["per_class"] for c in curve]
    ax.plot(ks, [100 * c["accuracy"] for c in curve], "o-")
    ax.set_xscale("symlog", linthresh=1)
    ax.set_xticks(ks, [str(k) for k in ks])
    ax.set_xlabel("real frames per class (none, contact) for fine-tuning")
    ax.set_ylabel(f"test accuracy [%] ({2 * a.test} held-out frames)")
    ax.set_title(f"fine-tuning on {a.sensor} frames")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    a.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.png, dpi=120)
    print(json.dumps({"model": str(a.model), "sensor": a.sensor, "n_test": 2 * a.test, "epochs": a.epochs,
                      "lr": a.lr, "curve": curve, "png": str(a.png)}))


if __name__ == "__main__":
    main()
