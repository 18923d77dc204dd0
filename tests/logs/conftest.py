"""A synthetic flight log with every topic, written once per test that asks for it."""

from __future__ import annotations

import numpy as np
import pytest

from aerotact.logs import FlightLog, StaticFrames
from aerotact.so3 import rpy_to_R
from aerotact.vehicle.params import R_B_E

FRAMES = StaticFrames(np.array([0.135, 0.0, -0.01]), np.array([0.735, 0.0, -0.01]), R_B_E)
CLASSES = ("none", "flat", "wood_grain", "marble_mosaic", "quartz_stone", "diamond_vinyl", "foam_mat")
DT = 0.01  # record rate 100 Hz
N = 300    # 3 s: APPROACH [0, 1), FORCE [1, 2.5), RETREAT [2.5, 3)


def phase_at(t: float) -> str:
    return "APPROACH" if t < 1.0 else ("FORCE" if t < 2.5 else "RETREAT")


def smooth_image(k: int) -> np.ndarray:
    """A 240 x 320 RGB frame with smooth gradients (JPEG keeps it close)."""
    yy, xx = np.mgrid[0:240, 0:320]
    img = np.stack([xx * 255 / 319, yy * 255 / 239, np.full_like(xx, (40 + k) % 256)], axis=-1)
    return img.astype(np.uint8)


def expected(k: int) -> dict:
    t = k * DT
    ph = phase_at(t)
    true = 5.0 if ph == "FORCE" else 0.0
    return {
        "t": t, "phase": ph, "p": np.array([0.1 * t, -0.2, 1.5 + 0.001 * k]),
        "R": rpy_to_R(0.01 * k, -0.02, 0.3), "p_ref": np.array([0.1 * t, -0.2, 1.5]),
        "true": true, "ft": true + 0.25, "tac": true - 0.1, "fused": true + 0.05,
        "F_ft": np.array([0.1, -0.2, -(true + 0.25)]),
    }


def write_synthetic(path, **kw) -> None:
    with FlightLog(path, frames=FRAMES, **kw) as log:
        log.metadata("config", {"seed": "7", "force_source": "fused", "n": 3})
        for k in range(N):
            e = expected(k)
            t = e["t"]
            log.vehicle(t, e["p"], e["R"], e["p_ref"], np.eye(3))
            log.forces(t, ft=(e["F_ft"], e["ft"]), tactile=e["tac"],
                       fused=(np.array([np.nan, 0.0, -e["fused"]]), e["fused"]), truth=e["true"], used=e["fused"])
            log.mode(t, e["phase"], 1.0 if e["phase"] == "FORCE" else 0.0, e["phase"] == "FORCE")
            if k % 3 == 0:  # the camera's 30 Hz
                log.tactile_image(t, smooth_image(k))
                b = np.full(7, 0.02)
                b[2 if t < 1.5 else 3] = 0.88
                log.texture(t, dict(zip(CLASSES, b)), b, CLASSES[int(np.argmax(b))], classes=CLASSES)
            if k == 100:
                log.event(t, "contact detected")
            if k == 250:
                log.event(t, "retreat", level="warning")


@pytest.fixture(scope="session")
def synthetic_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "flight.mcap"
    write_synthetic(path)
    return path
