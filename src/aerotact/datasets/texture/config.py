"""The simulated texture rig's settings, the kinds of frame it makes and their metadata columns
(the draws behind each are listed in the package docstring)."""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from aerotact.configbase import BlockConfig

__all__ = ["META_FIELDS", "NONE_FORCE_N", "SPLIT_CODES", "TILE_MM", "FrameKind", "TextureGenConfig"]

# A frame whose normal force is below this is labelled "none" [N].
NONE_FORCE_N = 0.3
# Random stream of each split (and of the contact sequences): ``(seed, code, ...)``.
SPLIT_CODES = {"train": 0, "val": 1, "test": 2, "sequence": 3}
# Side of a periodic panel tile [mm], as the closed loop's ``GelSightCamera``.
TILE_MM = 40.0


class FrameKind(IntEnum):
    """What a simulated frame shows; stored as int8 in the ``kind`` column (see the package docstring)."""

    FREE = 0
    """``none``: nothing touches the gel."""
    NEAR = 1
    """``none``: the sensor grazes a panel, ``F_n < NONE_FORCE_N``, full relief."""
    RELEASED = 2
    """``none``: just pulled off, ``F_n < NONE_FORCE_N``, a residual imprint and more blur."""
    PRESS = 3
    """A texture press (label = the texture)."""
    INDENT = 4
    """An untextured indenter press (a ball), label ``CONTACT_LABEL``: contact, none of the textures."""


# Per-frame metadata of a simulated split: name -> (dtype, shape of one frame's value).
META_FIELDS = {
    "kind": (np.int8, ()),
    "normal_force_n": (np.float32, ()),
    "shear_force_n": (np.float32, (2,)),
    "torque_nm": (np.float32, ()),
    "centre_mm": (np.float32, (2,)),
    "panel_mm": (np.float32, (2,)),
    "panel_index": (np.int16, ()),
    "roll_rad": (np.float32, ()),
    "tilt_rad": (np.float32, (2,)),
    "blur_px": (np.float32, ()),
    "gain": (np.float32, ()),
    "noise_std": (np.float32, ()),
    "sensor_seed": (np.int32, ()),
    "background": (np.int16, ()),
    "indenter_radius_mm": (np.float32, ()),
}


class TextureGenConfig(BlockConfig):
    """Parameters of the simulated texture rig (paper Sec. IV-D; see the package docstring)."""

    force_range_n: tuple[float, float] = Field(
        (1.0, 10.0), description="[N] Normal force of texture frames U(lo, hi); lo must exceed NONE_FORCE_N so "
        "the 0.3-1 N transition band, which the contact detector's hysteresis covers, is in no split.")
    max_shear_fraction: float = Field(0.6, ge=0, le=1, description="[1] Shear U(0, f) mu F_n in a random direction.")
    centre_range_mm: float = Field(2.5, ge=0, description="[mm] Contact location on the gel U(-r, r) per axis.")
    tilt_std_deg: float = Field(2.0, ge=0, description="[deg] Wall tilt per axis N(0, std), clipped to "
                                "+-tilt_max_deg.")
    tilt_max_deg: float = Field(6.0, ge=0, description="[deg] Largest wall tilt per axis.")
    blur_probability: float = Field(0.3, ge=0, le=1, description="[1] Chance of sliding (motion) blur on a texture "
                                    "frame; just-released frames get at least 0.5.")
    blur_max_px: float = Field(8.0, ge=1, description="[px] Longest blur line; a blurred frame draws U(1, max).")
    gain_range: tuple[float, float] = Field(
        (0.85, 1.15), description="[1] Global lighting gain U(lo, hi) (a lighting change of the camera).")
    channel_gain: float = Field(0.05, ge=0, lt=1, description="[1] Per-channel gain U(1 - g, 1 + g) on top of the "
                                "global one.")
    noise_max: float = Field(3.0, ge=0, description="[grey levels] Extra Gaussian camera noise, std U(0, max).")
    n_panels: int = Field(4, ge=1, description="Panel instances (40 mm periodic tiles, as the closed loop's "
                          "GelSightCamera) per texture and split.")
    sensor_seeds: tuple[int, ...] = Field(
        (0, 1, 2, 3), min_length=1, description="Simulated sensor instances (marker pattern, background: the "
        "hardware), shared by all splits; frame i uses sensor_seeds[i % len].")
    none_mix: tuple[float, float, float] = Field(
        (0.4, 0.3, 0.3), description="[1] Fractions of FREE / NEAR / RELEASED (FrameKind) among the none frames "
        "(>= 0, sum 1).")
    encoding: Literal["jpeg", "png"] = Field(
        "jpeg", description="Frame storage: 'jpeg' (quality jpeg_quality, ~26 kB a frame at 95, docs/texture.md) "
        "or 'png' (lossless, ~5x larger).")
    jpeg_quality: int = Field(95, ge=50, le=100, description="[1] JPEG quality of the stored frames.")
    sensor_variation: bool = Field(
        True, description="Vary the marker layout per simulated sensor instance (spacing, dot size, darkness, "
        "missing markers; the ranges below), as sensors differ from each other; False: every instance is the "
        "default GelSightConfig.")
    marker_spacing_px_range: tuple[float, float] = Field(
        (25.0, 35.0), description="[px] Marker grid spacing U(lo, hi) of a varied sensor instance (the default "
        "sensor: 31 px).")
    marker_radius_fraction_range: tuple[float, float] = Field(
        (0.12, 0.24), description="[1] Marker dot radius U(lo, hi) as a fraction of the spacing (default sensor: "
        "0.19).")
    marker_darkness_range: tuple[float, float] = Field(
        (0.4, 1.0), description="[1] Marker opacity U(lo, hi) times the default sensor's (0.72, 0.74, 0.67).")
    missing_marker_max: float = Field(0.15, ge=0, lt=1, description="[1] A varied sensor instance lacks a "
                                      "fraction U(0, max) of its markers (worn or unprinted dots).")
    backgrounds: tuple[str, ...] = Field(
        (), description="Real no-contact frames the simulated contacts are also laid on: 'taxim:gelsight_mini', "
        "'taxim:gelsight' (the taxim package's real sensors) or folders of PNG/JPEG frames "
        "(datasets.texture.real). Empty: the simulated sensors' own backgrounds only.")
    background_fraction: float = Field(0.25, ge=0, le=1, description="[1] Fraction of frames laid on one of "
                                       "`backgrounds` (when given). 0.25: the one share at which both taxim sensors, "
                                       "each held out in turn, pass their checks (docs/texture.md; 0.5 failed one).")
    indenters: float = Field(
        0.0, ge=0, le=10, description="[1] Untextured indenter presses (FrameKind.INDENT, label CONTACT_LABEL) per "
        "split, as a multiple of the frames per class (1: as many as one class). Contact that is none of the "
        "textures, so that the classifier learns 'the gel is pressed' rather than 'one of six textures' "
        "(docs/texture.md, 'Untextured contact'). 0: none (the paper's data).")
    indenter_radius_mm_range: tuple[float, float] = Field(
        (1.5, 8.0), description="[mm] Ball radius U(lo, hi) of an indenter press; the contact is Hertz between the "
        "ball and the gel dome (effective radius R_b R / (R_b + R)).")
    indenter_depth_mm_range: tuple[float, float] = Field(
        (0.2, 1.0), description="[mm] Indentation U(lo, hi) of an indenter press; its normal force follows from the "
        "gel's stiffness law at the effective radius (k scaled by sqrt(R_eff / R)).")
    reference_drift: float = Field(0.03, ge=0, lt=1, description="[1] Lighting drift between a frame and its "
                                   "no-contact reference: the frame's gain U(1 - d, 1 + d) times the reference's.")

    @field_validator("force_range_n")
    @classmethod
    def _above_none(cls, value: tuple[float, float]) -> tuple[float, float]:
        lo, hi = value
        if not (NONE_FORCE_N < lo < hi):
            raise ValueError(f"force_range_n={value} must satisfy {NONE_FORCE_N} < lo < hi [N]")
        return value

    @field_validator("gain_range")
    @classmethod
    def _positive_gain(cls, value: tuple[float, float]) -> tuple[float, float]:
        lo, hi = value
        if not (0 < lo <= hi):
            raise ValueError(f"gain_range={value} must satisfy 0 < lo <= hi")
        return value

    @field_validator("marker_spacing_px_range", "marker_radius_fraction_range", "marker_darkness_range",
                     "indenter_radius_mm_range", "indenter_depth_mm_range")
    @classmethod
    def _ordered_positive(cls, value: tuple[float, float], info: ValidationInfo) -> tuple[float, float]:
        lo, hi = value
        if not (0 < lo <= hi):
            raise ValueError(f"{info.field_name}={value} must satisfy 0 < lo <= hi")
        return value

    @field_validator("none_mix")
    @classmethod
    def _fractions(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if min(value) < 0 or not math.isclose(sum(value), 1.0):
            raise ValueError(f"none_mix={value} must be three fractions >= 0 summing to 1")
        return value
