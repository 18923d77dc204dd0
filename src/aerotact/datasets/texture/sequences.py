"""Contact sequences: consecutive 30 Hz frames of one press -- approach, ramp, a hold of about
5 N with force ripple, shear and slow sliding (blur), release."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerotact.datasets.texture.config import (
    NONE_FORCE_N,
    SPLIT_CODES,
    TILE_MM,
    TextureGenConfig,
)
from aerotact.datasets.texture.frames import motion_blur, photometric
from aerotact.datasets.texture.rig import rig_for
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact
from aerotact.types import TEXTURE_CLASSES

__all__ = ["ContactSequence", "generate_sequences"]


@dataclass
class ContactSequence:
    """Consecutive camera frames of one press on one texture.

    Attributes
    ----------
    frames : (T, H, W, 3) uint8
        RGB frames at ``rate_hz``.
    t_s : (T,) float64
        Frame times [s].
    labels : (T,) int64
        Per-frame truth (``none`` below ``NONE_FORCE_N``).
    normal_force_n : (T,) float64
    texture : str
        The texture pressed.
    contact_start_s : float
        Time of the first frame at or above ``NONE_FORCE_N`` [s].
    reference : (H, W, 3) uint8
        The sensor's no-contact frame taken before the press (its own camera noise).
    """

    frames: np.ndarray
    t_s: np.ndarray
    labels: np.ndarray
    normal_force_n: np.ndarray
    texture: str
    contact_start_s: float
    reference: np.ndarray | None = None


def generate_sequences(
    per_texture: int,
    seed: int = 0,
    config: TextureGenConfig | None = None,
    gel: GelSightConfig | None = None,
    rate_hz: float = 30.0,
    hold_s: float = 1.6,
    force_n: tuple[float, float] = (3.0, 7.0),
) -> list[ContactSequence]:
    """Simulate presses as consecutive frames: approach 0.2 s, ramp 0.25 s, hold, release 0.2 s.

    During the hold the force ripples (+-15 % at 1-3 Hz plus noise), the shear wanders and
    the sensor slides slowly over the panel (up to 4 mm/s, with the matching blur). Uses the
    ``"sequence"`` stream and panels (disjoint from train/val/test).

    Parameters
    ----------
    per_texture : int
        Sequences per texture class (6 textures).
    seed : int
    rate_hz : float
        Camera rate [Hz].
    hold_s : float
        Hold duration [s].
    force_n : (float, float)
        Hold force ``U(lo, hi)`` [N].

    Returns
    -------
    list of ContactSequence
    """
    if per_texture <= 0:
        raise ValueError(f"per_texture must be positive, got {per_texture!r}")
    cfg = config or TextureGenConfig()
    gel = gel or GelSightConfig()
    code = SPLIT_CODES["sequence"]
    rig = rig_for(cfg, gel, int(seed), code)
    dt = 1.0 / rate_hz
    t_app, t_ramp, t_rel = 0.2, 0.25, 0.2
    T = int(round((t_app + t_ramp + hold_s + t_rel) / dt))
    t = np.arange(T) * dt
    out = []
    mu = gel.friction_coefficient
    for cid in range(1, len(TEXTURE_CLASSES)):
        for j in range(per_texture):
            rng = np.random.default_rng([int(seed), code, cid, j])
            s = cfg.sensor_seeds[j % len(cfg.sensor_seeds)]
            model = rig.models[s]
            F = float(rng.uniform(*force_n))
            fr, ph = float(rng.uniform(1, 3)), float(rng.uniform(0, 2 * math.pi))
            k = int(rng.integers(cfg.n_panels))
            p0 = rng.uniform(0.0, TILE_MM, 2)
            vel = rng.normal(0, 1.0, 2)
            vel *= float(rng.uniform(0, 4.0)) / max(1e-9, float(np.linalg.norm(vel)))  # mm/s
            roll = float(rng.uniform(-math.pi, math.pi))
            centre = tuple(float(c) for c in rng.uniform(-cfg.centre_range_mm, cfg.centre_range_mm, 2))
            tilt = tuple(float(x) for x in np.radians(np.clip(rng.normal(0, cfg.tilt_std_deg, 2), -6, 6)))
            gain = (float(rng.uniform(*cfg.gain_range)) * rng.uniform(0.95, 1.05, 3)).astype(np.float32)
            noise = float(rng.uniform(0.0, cfg.noise_max))
            shear_dir = float(rng.uniform(-math.pi, math.pi))
            frames = np.zeros((T, *gel.shape, 3), np.uint8)
            reference = rig.reference(s, gain, noise, rng)
            fns = np.zeros(T)
            for i, ti in enumerate(t):
                if ti < t_app:
                    fn = 0.0
                elif ti < t_app + t_ramp:
                    fn = F * (ti - t_app) / t_ramp
                elif ti < t_app + t_ramp + hold_s:
                    fn = F * (1 + 0.15 * math.sin(2 * math.pi * fr * ti + ph)) + float(rng.normal(0, 0.1))
                else:
                    fn = max(0.0, F * (1 - (ti - t_app - t_ramp - hold_s) / t_rel * 1.5))
                fn = max(0.0, fn)
                fns[i] = fn
                contact = None
                pm = p0 + vel * ti
                if fn > 0:
                    shear_dir += float(rng.normal(0, 0.2))
                    q = mu * fn * 0.3 * (0.5 + 0.5 * math.sin(ti))
                    relief = rig.patch(cid, k, (float(pm[0]), float(pm[1])), roll)
                    contact = GelContact(normal_force_n=fn, shear_force_n=(q * math.cos(shear_dir),
                                         q * math.sin(shear_dir)), centre_mm=centre, texture_mm=relief,
                                         tilt_rad=tilt)
                img, _ = model.frame(contact, rng)
                blur_px = float(np.linalg.norm(vel)) * 0.008 / gel.pixel_pitch_mm
                if contact is not None:
                    img = motion_blur(img, blur_px, math.atan2(vel[1], vel[0]) - roll)
                frames[i] = photometric(img, gain, noise, rng)
            labels = np.where(fns >= NONE_FORCE_N, cid, 0).astype(np.int64)
            start = float(t[np.argmax(labels > 0)])
            out.append(ContactSequence(frames, t.copy(), labels, fns, TEXTURE_CLASSES[cid], start, reference))
    return out
