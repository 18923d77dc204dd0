"""Tactile rendering speed: the fast renderer and taxim on the same contacts, side by side.

Prints one JSON object: per contact, the median and p90 ms per 320 x 240 frame of each
renderer (render only: gel state and markers precomputed), the whole simulated frame
(contact mechanics + render) for the fast path, and the taxim / fast ratio.
Run: ``python benchmarks/render.py [--repeat N]`` (taxim needs ``pip install aerotact[taxim]``).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from aerotact.sensors.gelsight import GelContact, GelSightModel, make_texture, sample_patch
from aerotact.sensors.gelsight.markers import displaced_markers_px


def _stats(ts: list[float]) -> dict:
    a = np.sort(np.asarray(ts) * 1e3)
    return {"median_ms": float(np.median(a)), "p90_ms": float(a[int(0.9 * (len(a) - 1))]), "n": len(a)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    models = {"fast": GelSightModel(seed=0, renderer="fast")}
    try:
        models["taxim"] = GelSightModel(seed=0, renderer="taxim")
    except ImportError as exc:
        models_note = str(exc)
    else:
        models_note = ""
    cfg = models["fast"].config
    tile = make_texture("diamond_vinyl", np.random.default_rng(4), 40.0, cfg.pixel_pitch_mm)
    patch = sample_patch(tile, cfg.pixel_pitch_mm, (20.0, 20.0), 0.3, cfg.shape, cfg.pixel_pitch_mm)
    contacts = {
        "no_contact": None,
        "flat_10N": GelContact(10.0),
        "diamond_vinyl_10N_shear": GelContact(10.0, shear_force_n=(3.0, 0.0), texture_mm=patch),
    }
    out: dict = {"renderers": list(models), "contacts": {}}
    if models_note:
        out["taxim_unavailable"] = models_note
    for cname, contact in contacts.items():
        row = {}
        for rname, model in models.items():
            state = model.gel_state(contact)
            markers = displaced_markers_px(model.markers, state, cfg)
            rng = np.random.default_rng(0)
            for _ in range(3):
                model.renderer.render(state, markers, rng)
            ts = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                model.renderer.render(state, markers, rng)
                ts.append(time.perf_counter() - t0)
            row[rname] = _stats(ts)
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            models["fast"].frame(contact, np.random.default_rng(1))
            ts.append(time.perf_counter() - t0)
        row["fast_whole_frame"] = _stats(ts)
        if "taxim" in row:
            row["taxim_over_fast"] = row["taxim"]["median_ms"] / row["fast"]["median_ms"]
        out["contacts"][cname] = row
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
