"""How a texture model's contact call on a taxim sensor's real ball presses depends on their
contrast: each press's difference to the sensor's no-contact frame scaled by a gain g
(``frame' = ref + g (frame - ref)``), the fraction called contact (argmax not ``none``) per g.

    python benchmarks/texture_press_contrast.py --model M.pt [--model M2.pt ...] --sensor gelsight

Prints one JSON object: per model, per gain, the contact fraction and the median p(none), and
each sensor's mean |frame - reference| per press (grey levels).
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", action="append", required=True, help="A .pt or .onnx texture model (repeatable).")
    ap.add_argument("--sensor", default="gelsight", help="taxim sensor: gelsight or gelsight_mini.")
    ap.add_argument("--gains", default="1,1.5,2,3", help="Comma-separated contrast gains.")
    a = ap.parse_args(argv)
    from aerotact.datasets.texture import taxim_presses
    from aerotact.perception.texture import load_model

    gains = [float(g) for g in a.gains.split(",")]
    out = {"sensor": a.sensor, "gains": gains, "models": {}}
    for path in a.model:
        net = load_model(path, 1)
        r = taxim_presses(a.sensor, net.frame_shape)
        ref = r.background.astype(np.float32)
        d = r.presses.astype(np.float32) - ref
        out["press_mean_abs_diff"] = {"median": float(np.median(np.abs(d).mean((1, 2, 3)))),
                                      "min": float(np.abs(d).mean((1, 2, 3)).min())}
        nid = net.classes.index("none")
        rows = {}
        for g in gains:
            f = np.clip(np.rint(ref + g * d), 0, 255).astype(np.uint8)
            p = net.predict_proba(f, reference=r.background)
            rows[str(g)] = {"contact_fraction": float((p.argmax(1) != nid).mean()),
                            "p_none_median": float(np.median(p[:, nid]))}
        out["models"][path] = rows
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
