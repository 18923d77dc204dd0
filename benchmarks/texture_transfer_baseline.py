"""The "before" of benchmarks/texture_transfer.py: a raw-input (format /2) texture model on the
same simulated test frames and real GelSight frames. It uses only the API of aerotact before
referenced input, so run it with that source (commit 036b507):

    git -C . archive 036b507 src | tar -x -C /tmp/aerotact-before
    PYTHONPATH=/tmp/aerotact-before/src python benchmarks/texture_transfer_baseline.py --model OLD.pt

The simulated split is ``generate_split(40, 0, "test")`` of the default generator, frame for frame
the ``plain`` split of texture_transfer.py (``sensor_variation=False`` draws the same frames).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True, type=Path)
    a = ap.parse_args(argv)
    import taxim

    from aerotact.datasets.texture import generate_split
    from aerotact.perception.texture import TextureClassifier

    import torch

    from aerotact.perception.texture import build_resnet18

    # read by hand: the demo cache may hold a format /1 file, which that source also refuses
    d = torch.load(a.model, map_location="cpu", weights_only=True)
    net = build_resnet18(len(d["classes"]))
    net.load_state_dict(d["state_dict"])
    clf = TextureClassifier(net.eval(), d["classes"], d["input_size"], d["frame_shape"], d["mean"], d["std"])
    nid = clf.classes.index("none")
    sp = generate_split(40, 0, "test")
    frames = np.stack([sp.frame(i) for i in range(len(sp))])
    out = {"model": str(a.model), "format": d["format"], "plain_test_accuracy": float((clf.predict_proba(frames).argmax(1) == sp.labels).mean()),
           "plain_test_n": len(sp), "frame0_mean": float(frames[0].mean()), "real": {}}
    for s in ("gelsight_mini", "gelsight"):
        with np.load(Path(taxim.__file__).parent / "calib" / s / "dataPack.npz", allow_pickle=False) as d:
            bg = cv2.resize(d["f0"], (320, 240), interpolation=cv2.INTER_AREA)
            pr = np.stack([cv2.resize(f, (320, 240), interpolation=cv2.INTER_AREA) for f in d["imgs"]])
        p_bg = clf.predict_proba(bg)[0]
        p = clf.predict_proba(pr)
        out["real"][s] = {"p_none_background": float(p_bg[nid]), "background_label": clf.classes[int(p_bg.argmax())],
                          "presses_contact_fraction": float((p.argmax(1) != nid).mean()),
                          "press_labels": {c: int((p.argmax(1) == k).sum()) for k, c in enumerate(clf.classes)}}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
