"""Fast vs taxim frames for the same contacts -> docs/fast_vs_taxim.jpg (or the path given).

Run: .venv/bin/python docs/scripts/fast_vs_taxim.py [OUT.jpg] [--shadow]
"""
import sys
import time

import cv2
import numpy as np

from aerotact.sensors.gelsight.contact import GelContact
from aerotact.sensors.gelsight.markers import displaced_markers_px
from aerotact.sensors.gelsight.sensor import GelSightModel
from aerotact.sensors.gelsight.sheet import _label
from aerotact.sensors.gelsight.textures import make_texture, sample_patch

shadow = "--shadow" in sys.argv
fast = GelSightModel(seed=0, renderer="fast")
t0 = time.perf_counter()
tax = GelSightModel(seed=0, renderer="taxim")
if shadow:
    from aerotact.sensors.gelsight.taxim_renderer import TaximRenderer
    tax.renderer = TaximRenderer(tax.config, seed=0, marker_radius_px=tax.markers.radius_px, shadow=True)
print(f"taxim model build {time.perf_counter() - t0:.2f} s")
cfg = fast.config


def patch(name, seed):
    panel = make_texture(name, np.random.default_rng(seed), 40.0, cfg.pixel_pitch_mm)
    return sample_patch(panel, cfg.pixel_pitch_mm, (20.0, 20.0), 0.3, cfg.shape, cfg.pixel_pitch_mm)


cases = [
    ("reference", None),
    ("flat 5 N", GelContact(5.0, texture_mm=patch("flat", 1))),
    ("wood_grain 5 N", GelContact(5.0, texture_mm=patch("wood_grain", 2))),
    ("marble_mosaic 10 N", GelContact(10.0, texture_mm=patch("marble_mosaic", 3))),
    ("diamond_vinyl 10 N", GelContact(10.0, texture_mm=patch("diamond_vinyl", 4))),
]
rows = []
for name, contact in cases:
    a, _ = fast.frame(contact, np.random.default_rng(7))
    b, _ = tax.frame(contact, np.random.default_rng(7))
    rows.append(np.concatenate([_label(a, f"fast: {name}"), _label(b, f"taxim: {name}")], axis=1))
sheet = np.concatenate(rows, axis=0)
args = [a for a in sys.argv[1:] if not a.startswith("--")]
out = args[0] if args else "docs/fast_vs_taxim" + ("_shadow" if shadow else "") + ".jpg"
cv2.imwrite(out, sheet[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 88])
print("wrote", out)
