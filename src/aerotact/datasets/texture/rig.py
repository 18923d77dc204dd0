"""The simulated texture rig: sensor instances and panel tiles of one split, and one frame of a
class drawn from them (the draws are listed in the package docstring)."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aerotact.datasets.texture.config import (
    NONE_FORCE_N,
    TILE_MM,
    FrameKind,
    TextureGenConfig,
)
from aerotact.datasets.texture.frames import motion_blur, photometric
from aerotact.datasets.texture.real import composite_on_background, load_backgrounds
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact, GelContactModel
from aerotact.sensors.gelsight.markers import MarkerGrid
from aerotact.sensors.gelsight.sensor import GelSightModel
from aerotact.sensors.gelsight.textures import make_texture, sample_patch
from aerotact.types import CONTACT_LABEL, TEXTURE_CLASSES

__all__ = ["TextureRig", "rig_for", "shared_tiles"]

# The kinds of a ``none`` frame, in the order of ``TextureGenConfig.none_mix``.
_NONE_KINDS = (FrameKind.FREE, FrameKind.NEAR, FrameKind.RELEASED)


class TextureRig:
    """Sensors and panel tiles of one split (built once per process)."""

    def __init__(self, cfg: TextureGenConfig, gel: GelSightConfig, seed: int, split_code: int,
                 tile_dir: str | Path | None = None):
        self.cfg, self.gel = cfg, gel
        self.models = {s: _sensor(gel, int(s), cfg) for s in cfg.sensor_seeds}
        self.clean_refs = {s: m.reference_frame(None) for s, m in self.models.items()}
        self.backgrounds = [b for _, b in load_backgrounds(cfg.backgrounds, gel.shape)]
        keys = [(cid, k) for cid, name in enumerate(TEXTURE_CLASSES) if name != "none" for k in range(cfg.n_panels)]

        def build(key: tuple[int, int]) -> np.ndarray:
            cid, k = key
            return make_texture(TEXTURE_CLASSES[cid], np.random.default_rng([seed, split_code, 7777, cid, k]),
                                TILE_MM, gel.pixel_pitch_mm)

        self.tiles = shared_tiles(keys, build, tile_dir)

    def patch(self, cid: int, k: int, panel_mm, roll: float) -> np.ndarray:
        return sample_patch(self.tiles[(cid, k)], self.gel.pixel_pitch_mm, panel_mm, roll, self.gel.shape,
                            self.gel.pixel_pitch_mm)

    def reference(self, sensor_seed: int, gain: np.ndarray, noise: float,
                  rng: np.random.Generator) -> np.ndarray:
        """The sensor's no-contact frame as the camera would have taken it at start: its own
        camera noise, and the frame's lighting ``gain`` divided by a drift U(1 -+ d)."""
        drift = float(self.cfg.reference_drift)
        g = gain / np.float32(rng.uniform(1 - drift, 1 + drift))
        return photometric(self.models[sensor_seed].reference_frame(rng), g.astype(np.float32), noise, rng)

    def sample(self, label: int, rng: np.random.Generator, sensor_seed: int) -> tuple[np.ndarray, np.ndarray, dict]:
        """One frame of class ``label`` (or ``CONTACT_LABEL``: an untextured indenter press) ->
        (RGB uint8 frame, its no-contact reference, metadata)."""
        if label == CONTACT_LABEL:
            return self.sample_indenter(rng, sensor_seed)
        cfg, gel = self.cfg, self.gel
        if label == 0:
            kind = _NONE_KINDS[int(rng.choice(len(_NONE_KINDS), p=np.asarray(cfg.none_mix)))]
        else:
            kind = FrameKind.PRESS
        tex_id = label if label != 0 else int(rng.integers(1, len(TEXTURE_CLASSES)))
        if kind == FrameKind.PRESS:
            fn = float(rng.uniform(*cfg.force_range_n))
        else:
            fn = float(rng.uniform(0.0, NONE_FORCE_N))
        shear_frac = cfg.max_shear_fraction if kind == FrameKind.PRESS else 0.3
        a_mm = float(gel.contact_radius_m(gel.indentation_m(max(fn, 1e-3)))) * 1e3
        shear, tz = self._shear_twist(rng, fn, shear_frac, a_mm)
        centre = tuple(float(c) for c in rng.uniform(-cfg.centre_range_mm, cfg.centre_range_mm, 2))
        tilt = np.clip(rng.normal(0.0, cfg.tilt_std_deg, 2), -cfg.tilt_max_deg, cfg.tilt_max_deg)
        tilt = tuple(float(t) for t in np.radians(tilt))
        panel_index = int(rng.integers(cfg.n_panels))
        panel_mm = tuple(float(c) for c in rng.uniform(0.0, TILE_MM, 2))
        roll = float(rng.uniform(-math.pi, math.pi))
        blur_p = cfg.blur_probability if kind != FrameKind.RELEASED else max(0.5, cfg.blur_probability)
        blur, blur_ang, gain, noise = self._camera_draws(rng, blur_p)
        contact = None
        if kind != FrameKind.FREE:
            relief = self.patch(tex_id, panel_index, panel_mm, roll)
            if kind == FrameKind.RELEASED:
                relief = relief * float(rng.uniform(0.1, 0.5))
            contact = GelContact(normal_force_n=fn, shear_force_n=shear, torque_nm=tz, centre_mm=centre,
                                 texture_mm=relief, tilt_rad=tilt)
        else:
            fn, shear, tz = 0.0, (0.0, 0.0), 0.0
        image, _ = self.models[sensor_seed].frame(contact, rng)
        if kind == FrameKind.FREE:
            blur = 0.0
        image, reference, blur, bg = self._camera(image, sensor_seed, blur, blur_ang, gain, noise, rng)
        meta = {
            "kind": int(kind), "normal_force_n": fn, "shear_force_n": shear, "torque_nm": tz, "centre_mm": centre,
            "panel_mm": panel_mm, "panel_index": panel_index, "roll_rad": roll, "tilt_rad": tilt,
            "blur_px": blur, "gain": float(np.mean(gain)), "noise_std": noise, "sensor_seed": int(sensor_seed),
            "background": bg, "indenter_radius_mm": 0.0,
        }
        return image, reference, meta

    def _shear_twist(self, rng: np.random.Generator, fn: float, shear_frac: float,
                     a_mm: float) -> tuple[tuple[float, float], float]:
        """Shear U(0, shear_frac) mu F_n [N] in a random direction, and a twist [N m] below a
        third of the gross-slip torque (3 pi / 16) mu F_n a of a contact of radius ``a_mm``."""
        mu = self.gel.friction_coefficient
        q = mu * fn * float(rng.uniform(0.0, shear_frac))
        ang = float(rng.uniform(-math.pi, math.pi))
        tz = float(rng.uniform(-1 / 3, 1 / 3)) * (3 * math.pi / 16) * mu * fn * a_mm * 1e-3
        return (q * math.cos(ang), q * math.sin(ang)), tz

    def _camera_draws(self, rng: np.random.Generator, blur_p: float) -> tuple[float, float, np.ndarray, float]:
        """The camera effects of one frame: motion blur [px] (U(1, max) with probability
        ``blur_p``, else 0) and its direction [rad], the lighting gain (3,) and the noise std."""
        cfg = self.cfg
        blur = float(rng.uniform(1.0, cfg.blur_max_px)) if rng.random() < blur_p else 0.0
        blur_ang = float(rng.uniform(-math.pi, math.pi))
        gain = float(rng.uniform(*cfg.gain_range)) * rng.uniform(1 - cfg.channel_gain, 1 + cfg.channel_gain, 3)
        noise = float(rng.uniform(0.0, cfg.noise_max))
        return blur, blur_ang, gain, noise

    def _camera(self, image: np.ndarray, sensor_seed: int, blur: float, blur_ang: float, gain: np.ndarray,
                noise: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float, int]:
        """The camera effects on a rendered frame (motion blur when ``blur`` > 0, lighting gain
        and noise), its no-contact reference, and the real background it is laid on (a fraction
        ``background_fraction``) -> (frame, reference, blur [px], background index or -1)."""
        if blur > 0:
            image = motion_blur(image, blur, blur_ang)
        else:
            blur = 0.0
        image = photometric(image, gain.astype(np.float32), noise, rng)
        reference = self.reference(sensor_seed, gain.astype(np.float32), noise, rng)
        bg = -1
        if self.backgrounds and rng.random() < self.cfg.background_fraction:
            bg = int(rng.integers(len(self.backgrounds)))
            image, reference = composite_on_background(image, reference, self.clean_refs[sensor_seed],
                                                       self.backgrounds[bg], rng)
        return image, reference, blur, bg

    def sample_indenter(self, rng: np.random.Generator, sensor_seed: int) -> tuple[np.ndarray, np.ndarray, dict]:
        """An untextured indenter press (``FrameKind.INDENT``): a ball of radius R_b pressed
        into the gel to a depth d, both drawn from the config's ranges. Hertz between the ball
        and the gel dome (radius R): effective radius R_eff = R_b R / (R_b + R), stiffness
        k sqrt(R_eff / R) (the gel's law F = k d^1.5 is for the dome on a flat); the force
        F = k_eff d^1.5 follows. Shear, twist, placement, blur, lighting, noise and backgrounds as
        a texture press; no wall tilt (a ball has no face)."""
        cfg, gel = self.cfg, self.gel
        r_ball = float(rng.uniform(*cfg.indenter_radius_mm_range))
        depth_mm = float(rng.uniform(*cfg.indenter_depth_mm_range))
        r_eff = r_ball * gel.gel_radius_mm / (r_ball + gel.gel_radius_mm)
        k_eff = gel.normal_stiffness_n_per_m1p5 * math.sqrt(r_eff / gel.gel_radius_mm)
        fn = float(k_eff * (depth_mm * 1e-3) ** 1.5)
        shear, tz = self._shear_twist(rng, fn, cfg.max_shear_fraction, math.sqrt(r_eff * depth_mm))
        centre = tuple(float(c) for c in rng.uniform(-cfg.centre_range_mm, cfg.centre_range_mm, 2))
        blur, blur_ang, gain, noise = self._camera_draws(rng, cfg.blur_probability)
        # model_copy skips validation: a ball's R_eff may be below the dome range the config allows
        ball = GelContactModel(gel.model_copy(update={"gel_radius_mm": r_eff, "normal_stiffness_n_per_m1p5": k_eff,
                                                      "max_force_n": max(gel.max_force_n, fn)}))
        state = ball.compute(GelContact(normal_force_n=fn, shear_force_n=shear, torque_nm=tz, centre_mm=centre))
        image, _ = self.models[sensor_seed].frame_of_state(state, rng)
        image, reference, blur, bg = self._camera(image, sensor_seed, blur, blur_ang, gain, noise, rng)
        meta = {
            "kind": int(FrameKind.INDENT), "normal_force_n": fn, "shear_force_n": shear, "torque_nm": tz,
            "centre_mm": centre, "panel_mm": (0.0, 0.0), "panel_index": -1, "roll_rad": 0.0, "tilt_rad": (0.0, 0.0),
            "blur_px": blur, "gain": float(np.mean(gain)), "noise_std": noise, "sensor_seed": int(sensor_seed),
            "background": bg, "indenter_radius_mm": r_ball,
        }
        return image, reference, meta


_RIGS: dict = {}
_SENSORS: dict = {}


def _sensor(gel: GelSightConfig, seed: int, cfg: TextureGenConfig | None = None) -> GelSightModel:
    """A simulated sensor instance, shared by the rigs of all splits (it is the hardware); with
    ``cfg.sensor_variation`` its marker layout is drawn from ``seed`` (:func:`varied_gel`)."""
    vary = cfg is not None and cfg.sensor_variation
    key = (gel.model_dump_json(), seed, repr(cfg) if vary else None)
    if key not in _SENSORS:
        if len(_SENSORS) > 16:
            _SENSORS.clear()
        if vary:
            rng = np.random.default_rng([int(seed), 4242])
            model = GelSightModel(varied_gel(gel, cfg, rng), seed=seed)
            _drop_markers(model, float(rng.uniform(0.0, cfg.missing_marker_max)), rng)
        else:
            model = GelSightModel(gel, seed=seed)
        _SENSORS[key] = model
    return _SENSORS[key]


def varied_gel(gel: GelSightConfig, cfg: TextureGenConfig, rng: np.random.Generator) -> GelSightConfig:
    """``gel`` with a marker layout drawn from ``cfg``'s ranges: spacing [px], dot radius (a
    fraction of the spacing) and darkness (a factor on the opacity)."""
    spacing_mm = float(rng.uniform(*cfg.marker_spacing_px_range)) * gel.pixel_pitch_mm
    radius_mm = float(rng.uniform(*cfg.marker_radius_fraction_range)) * spacing_mm
    dark = float(rng.uniform(*cfg.marker_darkness_range))
    opacity = tuple(float(np.clip(o * dark, 0.0, 1.0)) for o in gel.marker_opacity)
    return gel.model_copy(update={"marker_spacing_mm": spacing_mm, "marker_radius_mm": radius_mm,
                                  "marker_opacity": opacity})


def _drop_markers(model: GelSightModel, fraction: float, rng: np.random.Generator) -> None:
    """Remove a random ``fraction`` of a simulated sensor's markers (they are not printed)."""
    g = model.markers
    keep = rng.random(g.n_markers) >= fraction
    if keep.all():
        return
    model.markers = MarkerGrid(g.reference_px[keep], g.radius_px[keep], g.grid_index[keep], g.grid_shape)


def rig_for(cfg: TextureGenConfig, gel: GelSightConfig, seed: int, split_code: int,
            tile_dir: str | Path | None = None) -> TextureRig:
    """The rig of one split, built on first use and kept while that split is generated (its
    sensors and tiles take seconds to build; a process keeps one rig at a time). Processes that
    render one split and are given the same ``tile_dir`` build each tile once between them
    (:func:`shared_tiles`)."""
    key = (repr(cfg), gel.model_dump_json(), seed, split_code)
    if key not in _RIGS:
        _RIGS.clear()
        _RIGS[key] = TextureRig(cfg, gel, seed, split_code, tile_dir)
    return _RIGS[key]


# How long a process waits for a tile another process claimed before it builds the tile itself
# (that process died, or its folder is not this one's) [s]; a tile takes ~0.3 s.
TILE_WAIT_S = 60.0


def shared_tiles(keys: Sequence, build: Callable[[Any], np.ndarray], folder: str | Path | None,
                 wait_s: float = TILE_WAIT_S) -> dict:
    """``{key: build(key)}``, with the building shared among the processes given the same
    ``folder``: each tile is built by the first process to claim it (a claim file created
    exclusively) and saved there as ``.npy`` (moved into place when written); a process loads the
    tiles others claimed, waiting up to ``wait_s`` for each, and builds any that does not come
    (or every tile, when ``folder`` is None or cannot be written here, e.g. a worker on another
    machine). The arrays are the ones ``build`` returns, bit for bit: the two data workers no
    longer both build the train split's 24 tiles (~7 s of each one's time)."""
    if folder is None:
        return {k: build(k) for k in keys}
    folder = Path(folder)
    out: dict = {}
    others = []
    for key in keys:
        path = folder / ("tile_" + "_".join(str(v) for v in key) + ".npy")
        try:
            os.close(os.open(path.with_suffix(".claim"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            others.append((key, path))
            continue
        except OSError:  # no such folder here, or not writable: this process builds its own
            out[key] = build(key)
            continue
        out[key] = build(key)
        part = path.with_name(f"{path.stem}.{os.getpid()}.part.npy")
        try:
            np.save(part, out[key])
            os.replace(part, path)
        except OSError:
            path.with_suffix(".failed").touch()  # the others build it themselves
    for key, path in others:
        deadline = time.monotonic() + wait_s
        while not path.exists() and not path.with_suffix(".failed").exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        try:
            out[key] = np.load(path) if path.exists() else build(key)
        except (OSError, ValueError):  # a file cut short: build it here
            out[key] = build(key)
    return {k: out[k] for k in keys}
