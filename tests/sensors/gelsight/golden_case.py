"""The fixed, seeded scene of the golden-image test, and its regeneration.

Regenerate the stored golden after an intended change of the renderer or the mechanics:

    PYTHONPATH=src python tests/sensors/gelsight/golden_case.py

(or run the test with ``AEROTACT_REGEN_GOLDEN=1``), then look at the PNG written next to
the .npy before committing it.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from aerotact.sensors.gelsight.contact import GelContact
from aerotact.sensors.gelsight.sensor import GelSightModel
from aerotact.sensors.gelsight.textures import make_texture, sample_patch

GOLDEN_DIR = Path(__file__).parent / "golden"
GOLDEN_NPY = GOLDEN_DIR / "diamond_vinyl_8N_shear_twist_160x120.npy"


def golden_frame() -> np.ndarray:
    """Noise-free frame of a fixed contact, downsampled 2x: (120, 160, 3) uint8 RGB."""
    model = GelSightModel(seed=11)
    cfg = model.config
    panel = make_texture("diamond_vinyl", np.random.default_rng(5), 30.0, cfg.pixel_pitch_mm)
    patch = sample_patch(panel, cfg.pixel_pitch_mm, (12.0, 17.0), 0.4, cfg.shape, cfg.pixel_pitch_mm)
    contact = GelContact(8.0, shear_force_n=(3.0, -1.5), torque_nm=0.01, centre_mm=(0.8, -0.4), texture_mm=patch)
    image, _ = model.frame(contact, rng=None)
    return cv2.resize(image, (cfg.width_px // 2, cfg.height_px // 2), interpolation=cv2.INTER_AREA)


def regenerate() -> Path:
    """Write the golden .npy (and a PNG to look at) from the current code."""
    GOLDEN_DIR.mkdir(exist_ok=True)
    frame = golden_frame()
    np.save(GOLDEN_NPY, frame)
    cv2.imwrite(str(GOLDEN_NPY.with_suffix(".png")), frame[..., ::-1])
    return GOLDEN_NPY


if __name__ == "__main__":
    print(f"wrote {regenerate()}")
