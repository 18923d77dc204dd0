"""Wall texture library: seeded, tileable physical height maps in mm.

The six wall samples of the paper (Sec. IV-C, Fig. 6) plus the no-contact class. Each
texture is a height map ``t(x, y) >= 0`` in mm (raised features positive, i.e. pointing out
of the wall towards the sensor; minimum 0) on a square pixel grid of known pitch. All maps
are periodic (tileable) over the generated panel: random fields are made by filtering
white noise in the Fourier domain, regular patterns use a whole number of periods (the
period is nudged to fit), cell patterns use a periodic Voronoi diagram.

Depths and feature sizes (peak-to-valley relief over a panel, typical feature size):

==============  ========  =================================================================
name            class id  model
==============  ========  =================================================================
none            0         no contact (all-zero map; the sensor sees nothing)
flat            1         printed paper: tactilely flat, ~3 um rms roughness, 0.03 mm corr.
wood_grain      2         embossed grain: wavy ridges ~1.3 mm apart, ~0.25 mm deep, pores
marble_mosaic   3         3.2 mm square tiles, 0.4 mm wide x 0.45 mm deep grout, bevelled
quartz_stone    4         granular: ~0.6 mm grains at random heights (0-0.15 mm), cracks
diamond_vinyl   5         raised diamond plate: 4.0 x 2.8 mm diamonds, 0.35 mm x 0.5 mm
                          grooves, faceted tops (regular raised cells with grooves at the
                          scale of the mosaic: confusable with it at first touch)
foam_mat        6         EVA foam: rounded merged pebbles ~1.5 mm, ~0.3 mm relief, pores
==============  ========  =================================================================

Functions
---------
make_texture(name, rng, size_mm, pitch_mm) -> (H, W) float32 height map, mm
sample_patch(panel_mm, panel_pitch_mm, centre_mm, rotation_rad, shape_px, pitch_mm)
    -> the patch the sensor view sees (bilinear, wrapping: the panel is periodic)
TexturePatch(same arguments)
    -> that patch sampled on demand, a box at a time (what a flight's camera hands the mechanics)

Panel coordinates: mm from the panel's pixel-(0, 0) corner, x along columns, y along rows,
as seen from the sensor (so a wall seen from the front appears mirrored; irrelevant for
the mechanics and classification).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "TEXTURES",
    "TEXTURE_NAMES",
    "TexturePatch",
    "TextureSpec",
    "make_texture",
    "sample_patch",
    "texture_class_id",
]

_Generator = Callable[[np.random.Generator, tuple[int, int], float], np.ndarray]


# ---- building blocks -----------------------------------------------------------------------
def _coords_mm(shape: tuple[int, int], pitch_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates (x, y) in mm, each (H, W) float64."""
    h, w = shape
    x = (np.arange(w) + 0.5) * pitch_mm
    y = (np.arange(h) + 0.5) * pitch_mm
    return np.meshgrid(x, y)


def _fitted_period(length_mm: float, period_mm: float) -> float:
    """The period closest to ``period_mm`` that fits a whole number of times into ``length_mm``."""
    n = max(1, int(round(length_mm / period_mm)))
    return length_mm / n


def _random_field(
    rng: np.random.Generator,
    shape: tuple[int, int],
    pitch_mm: float,
    corr_mm: tuple[float, float],
) -> np.ndarray:
    """Periodic Gaussian random field with Gaussian spectrum, zero mean, unit std.

    Parameters
    ----------
    corr_mm : (float, float)
        Correlation lengths along x and y, mm (anisotropic fields give grain).

    The transforms are the real ones (``rfft2``/``irfft2``): the filter is even, so the filtered
    spectrum of the real white field is Hermitian, and the complex pair's ``ifft2(...).real``
    is this field at rounding level (1e-16) for half the work. A 40 mm panel is 727 px, a prime,
    where a transform costs the most; the float32 panels :func:`make_texture` returns come out
    bit for bit as with the complex pair (checked on all 72 panels of the quick demo's data).
    """
    h, w = shape
    white = rng.standard_normal(shape)
    kx = np.fft.rfftfreq(w, d=pitch_mm)[None, :]
    ky = np.fft.fftfreq(h, d=pitch_mm)[:, None]
    # Gaussian filter exp(-(2 pi k l)^2 / 4) on the amplitude -> Gaussian autocorrelation ~ l.
    filt = np.exp(-((2 * np.pi * kx * corr_mm[0]) ** 2 + (2 * np.pi * ky * corr_mm[1]) ** 2) / 4.0)
    field = np.fft.irfft2(np.fft.rfft2(white) * filt, s=shape)
    field -= field.mean()
    std = field.std()
    return field / std if std > 0 else field


def _periodic_voronoi(
    rng: np.random.Generator,
    shape: tuple[int, int],
    pitch_mm: float,
    cell_mm: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Periodic Voronoi diagram with cells of mean size ``cell_mm``.

    Returns
    -------
    f1, f2 : (H, W) float64
        Distance to the nearest and second-nearest seed, mm.
    cell : (H, W) int
        Index of the nearest seed.
    """
    h, w = shape
    size = np.array([w * pitch_mm, h * pitch_mm])
    n_seeds = max(4, int(round(size.prod() / cell_mm**2)))
    seeds = rng.uniform(0.0, 1.0, size=(n_seeds, 2)) * size
    tree = cKDTree(seeds, boxsize=size)
    x, y = _coords_mm(shape, pitch_mm)
    pts = np.stack([x.ravel(), y.ravel()], axis=1) % size
    dist, idx = tree.query(pts, k=2)
    return dist[:, 0].reshape(shape), dist[:, 1].reshape(shape), idx[:, 0].reshape(shape)


def _smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _groove_profile(dist_mm: np.ndarray, half_width_mm: float, bevel_mm: float) -> np.ndarray:
    """Height in [0, 1] across a groove: 0 on the groove floor, 1 on the plateau.

    ``dist_mm`` is the distance from the groove centre line; the floor is ``half_width_mm``
    wide on each side, then a rounded bevel of width ``bevel_mm`` rises to the plateau.
    """
    return _smoothstep(half_width_mm * 0.5, half_width_mm + bevel_mm, dist_mm)


# ---- the textures ----------------------------------------------------------------------------
def _none(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    return np.zeros(shape)


def _flat(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    # Office paper: Ra ~ 2-5 um, fibre-scale correlation ~ 30 um; printed ink adds nothing
    # tactile. Below the gel's resolution: it must look like no texture at all.
    corr = max(0.03, pitch_mm)
    return 0.003 * _random_field(rng, shape, pitch_mm, (corr, corr))


def _wood_grain(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    h, w = shape
    x, y = _coords_mm(shape, pitch_mm)
    # Grain ridges run along x, ~1.3 mm apart (embossed laminate / wallpaper), wandering by
    # a warp field of ~1 period over ~8 mm along the grain.
    period = _fitted_period(h * pitch_mm, 1.3)
    warp = 0.9 * _random_field(rng, shape, pitch_mm, (6.0, 2.5))
    phase = 2.0 * np.pi * y / period + 2.0 * np.pi * warp
    ridge = (0.5 + 0.5 * np.sin(phase)) ** 2.0  # sharper crests, wide valleys (early/late wood)
    strength = 0.75 + 0.25 * _random_field(rng, shape, pitch_mm, (4.0, 4.0))
    relief = 0.22 * ridge * np.clip(strength, 0.3, 1.3)
    # Pores: short pits elongated along the grain, ~0.2 mm x 0.05 mm deep.
    pores = _random_field(rng, shape, pitch_mm, (0.35, 0.08))
    relief -= 0.05 * _smoothstep(1.6, 2.6, pores)
    # Fine fibre roughness.
    relief += 0.008 * _random_field(rng, shape, pitch_mm, (0.15, 0.04))
    return relief


def _marble_mosaic(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    h, w = shape
    x, y = _coords_mm(shape, pitch_mm)
    px = _fitted_period(w * pitch_mm, 3.2)
    py = _fitted_period(h * pitch_mm, 3.2)
    # Distance to the nearest grout line (lines at multiples of the tile period).
    dx = np.abs((x + 0.5 * px) % px - 0.5 * px)
    dy = np.abs((y + 0.5 * py) % py - 0.5 * py)
    plateau = _groove_profile(np.minimum(dx, dy), half_width_mm=0.2, bevel_mm=0.3)
    # Each tile sits at its own height (+-0.03 mm) and is slightly tilted.
    ix = np.floor(x / px).astype(int) % int(round(w * pitch_mm / px))
    iy = np.floor(y / py).astype(int) % int(round(h * pitch_mm / py))
    n_tx, n_ty = int(round(w * pitch_mm / px)), int(round(h * pitch_mm / py))
    offset = rng.normal(0.0, 0.03, size=(n_ty, n_tx))
    tilt = rng.normal(0.0, 0.008, size=(n_ty, n_tx, 2))  # mm per mm
    lx = (x % px) - 0.5 * px
    ly = (y % py) - 0.5 * py
    top = 0.45 + offset[iy, ix] + tilt[iy, ix, 0] * lx + tilt[iy, ix, 1] * ly
    # Polished marble: faint veins and micro-roughness on the tile tops.
    veins = 0.006 * np.abs(_random_field(rng, shape, pitch_mm, (0.8, 0.8)))
    top = top + veins + 0.003 * _random_field(rng, shape, pitch_mm, (0.05, 0.05))
    grout = 0.02 * _random_field(rng, shape, pitch_mm, (0.1, 0.1))  # sanded grout
    return grout + plateau * (top - grout)


def _quartz_stone(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    # Engineered quartz / stone-coat: ~0.6 mm grains (0.3-1 mm), each a flat-topped chip at
    # its own height, separated by narrow cracks between grains.
    f1, f2, cell = _periodic_voronoi(rng, shape, pitch_mm, cell_mm=0.6)
    grain_height = rng.uniform(0.0, 0.15, size=cell.max() + 1)
    grain_tilt = rng.normal(0.0, 0.06, size=(cell.max() + 1,))
    crack = _smoothstep(0.0, 0.08, f2 - f1)  # 0 at a grain boundary
    chip = grain_height[cell] + grain_tilt[cell] * (f1 - 0.3) * 0.2
    relief = crack * (0.08 + chip)
    relief += 0.006 * _random_field(rng, shape, pitch_mm, (0.05, 0.05))
    return relief


def _diamond_vinyl(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    h, w = shape
    x, y = _coords_mm(shape, pitch_mm)
    # Diamond lattice: diagonals Lx (along x) and Ly (along y); periodic with Lx, Ly.
    lx = _fitted_period(w * pitch_mm, 4.0)
    ly = _fitted_period(h * pitch_mm, 2.8)
    u = x / lx + y / ly
    v = x / lx - y / ly
    # Groove lines are u = integer and v = integer; distance to them in mm.
    scale = 1.0 / np.hypot(1.0 / lx, 1.0 / ly)
    du = np.abs((u + 0.5) % 1.0 - 0.5) * scale
    dv = np.abs((v + 0.5) % 1.0 - 0.5) * scale
    d_edge = np.minimum(du, dv)
    plateau = _groove_profile(d_edge, half_width_mm=0.175, bevel_mm=0.25)
    # Faceted (pyramidal) diamond tops: +0.06 mm towards the diamond centre.
    facet = 0.06 * np.clip(d_edge / (0.5 * scale), 0.0, 1.0)
    top = 0.5 + facet + 0.004 * _random_field(rng, shape, pitch_mm, (0.06, 0.06))
    floor = 0.01 * _random_field(rng, shape, pitch_mm, (0.1, 0.1))
    return floor + plateau * (top - floor)


def _foam_mat(rng: np.random.Generator, shape: tuple[int, int], pitch_mm: float) -> np.ndarray:
    # EVA foam mat: dense rounded pebbles ~1.5 mm across, ~0.3 mm high, soft shoulders
    # (a smooth random field through a soft saturation gives rounded, merged bumps), with
    # the foam's open cells as small pits.
    bumps = _random_field(rng, shape, pitch_mm, (0.75, 0.75))
    relief = 0.3 / (1.0 + np.exp(-2.5 * bumps))
    pits = _random_field(rng, shape, pitch_mm, (0.12, 0.12))
    relief -= 0.05 * _smoothstep(1.8, 2.8, pits)
    relief += 0.008 * _random_field(rng, shape, pitch_mm, (0.3, 0.3))
    return relief


@dataclass(frozen=True)
class TextureSpec:
    """One entry of the texture library.

    Attributes
    ----------
    name : str
        Registry name.
    class_id : int
        Class index for texture recognition (``none`` is 0).
    in_contact : bool
        False only for ``none``: the sensor touches nothing.
    relief_mm : (float, float)
        Expected peak-to-valley relief (0.5th-99.5th percentile) of a generated panel, mm.
    description : str
        What physical surface it models.
    generate : callable
        ``generate(rng, shape_px, pitch_mm) -> (H, W) height map, mm`` (not normalised).
    """

    name: str
    class_id: int
    in_contact: bool
    relief_mm: tuple[float, float]
    description: str
    generate: _Generator


TEXTURES: dict[str, TextureSpec] = {
    spec.name: spec
    for spec in (
        TextureSpec("none", 0, False, (0.0, 0.0), "no contact", _none),
        TextureSpec("flat", 1, True, (0.002, 0.04), "printed paper (brick image), tactilely flat", _flat),
        TextureSpec("wood_grain", 2, True, (0.1, 0.5), "embossed wood grain", _wood_grain),
        TextureSpec("marble_mosaic", 3, True, (0.3, 0.8), "square mosaic tiles with grout lines", _marble_mosaic),
        TextureSpec("quartz_stone", 4, True, (0.1, 0.5), "granular quartz stone", _quartz_stone),
        TextureSpec("diamond_vinyl", 5, True, (0.3, 0.9), "raised diamond-plate vinyl", _diamond_vinyl),
        TextureSpec("foam_mat", 6, True, (0.15, 0.6), "pebbled EVA foam mat", _foam_mat),
    )
}
TEXTURE_NAMES: tuple[str, ...] = tuple(TEXTURES)


def _spec(name: str) -> TextureSpec:
    try:
        return TEXTURES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown texture {name!r}; allowed: {', '.join(TEXTURE_NAMES)}") from None


def texture_class_id(name: str) -> int:
    """Class id of a texture name (``none`` = 0 ... ``foam_mat`` = 6)."""
    return _spec(name).class_id


def make_texture(
    name: str,
    rng: np.random.Generator,
    size_mm: float | tuple[float, float] = 40.0,
    pitch_mm: float = 0.055,
) -> np.ndarray:
    """Generate a tileable wall height map.

    Parameters
    ----------
    name : str
        One of :data:`TEXTURE_NAMES`.
    rng : numpy.random.Generator
        Source of randomness (same seed, same panel).
    size_mm : float or (float, float)
        Panel size (width, height) in mm; a float gives a square panel. The panel is
        periodic over this size.
    pitch_mm : float
        Pixel pitch of the map, mm/px (default: the sensor's pitch, so no resampling).

    Returns
    -------
    ndarray, (H, W) float32
        Height in mm, >= 0, minimum 0 (all zeros for ``none``), H = round(height / pitch).

    Raises
    ------
    ValueError
        On an unknown name (the message lists the allowed names) or a bad size/pitch.
    """
    spec = _spec(name)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    w_mm, h_mm = (size_mm, size_mm) if np.isscalar(size_mm) else size_mm  # type: ignore[misc]
    if not (np.isfinite(pitch_mm) and 0.001 <= pitch_mm <= 1.0):
        raise ValueError(f"pitch_mm={pitch_mm!r} must lie in [0.001, 1.0] mm/px")
    shape = (int(round(h_mm / pitch_mm)), int(round(w_mm / pitch_mm)))
    if not (8 <= shape[0] <= 8192 and 8 <= shape[1] <= 8192):
        raise ValueError(
            f"size_mm={size_mm!r} at pitch_mm={pitch_mm} gives {shape[1]} x {shape[0]} px; "
            "allowed 8 to 8192 px per side"
        )
    height = spec.generate(rng, shape, float(pitch_mm))
    height = height - height.min()
    return height.astype(np.float32)


def sample_patch(
    panel_mm: np.ndarray,
    panel_pitch_mm: float,
    centre_mm: tuple[float, float],
    rotation_rad: float,
    shape_px: tuple[int, int],
    pitch_mm: float,
) -> np.ndarray:
    """Resample the part of a (periodic) panel that lies under the sensor view.

    View pixel (u, v) sees the panel point ``centre_mm + R(rotation_rad) @ s`` with
    ``s = ((u - (W - 1) / 2) pitch, (v - (H - 1) / 2) pitch)`` its sensor-frame offset (mm).

    Parameters
    ----------
    panel_mm : ndarray, (Hp, Wp) float
        Panel height map, mm (from :func:`make_texture`); treated as periodic.
    panel_pitch_mm : float
        Panel pixel pitch, mm/px.
    centre_mm : (float, float)
        Panel point (x, y) under the centre of the view, mm from the panel corner.
    rotation_rad : float
        In-plane rotation of the view relative to the panel, rad (counter-clockwise in
        panel coordinates with y down = clockwise on screen).
    shape_px : (int, int)
        View shape (H, W), px.
    pitch_mm : float
        View pixel pitch, mm/px.

    Returns
    -------
    ndarray, (H, W) float32
        Height map seen by the view, mm (bilinear interpolation, wrapping).
    """
    panel, M = _patch_map(panel_mm, panel_pitch_mm, centre_mm, rotation_rad, shape_px, pitch_mm)
    h, w = shape_px
    src = panel if panel.dtype == np.float32 else panel.astype(np.float32)
    return cv2.warpAffine(
        src, M, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_WRAP
    )


def _patch_map(panel_mm, panel_pitch_mm, centre_mm, rotation_rad, shape_px, pitch_mm):
    """The checked panel and the (2, 3) map from view pixels to panel pixels of :func:`sample_patch`."""
    panel = np.asarray(panel_mm)
    if panel.ndim != 2 or not np.issubdtype(panel.dtype, np.floating):
        raise ValueError(f"panel_mm must be a 2-D float array, got shape {panel.shape} dtype {panel.dtype}")
    if not np.all(np.isfinite(centre_mm)) or not np.isfinite(rotation_rad):
        raise ValueError(f"centre_mm={centre_mm!r} and rotation_rad={rotation_rad!r} must be finite")
    h, w = shape_px
    k = float(pitch_mm / panel_pitch_mm)
    c, s = float(np.cos(rotation_rad)), float(np.sin(rotation_rad))
    hp, wp = panel.shape
    # The view is a rotated, scaled, shifted copy of the panel: one affine warp. Wrap the
    # centre into the panel so every sample lies within one period of it, where OpenCV's
    # BORDER_WRAP is exact (the panel is larger than the view).
    cx = float(np.mod(centre_mm[0] / panel_pitch_mm - 0.5, wp))
    cy = float(np.mod(centre_mm[1] / panel_pitch_mm - 0.5, hp))
    if max(h, w) * k * 1.5 > min(hp, wp):
        raise ValueError(
            f"panel of {wp} x {hp} px is too small for a {w} x {h} view at this pitch; "
            "make the panel at least 1.5 view diagonals wide"
        )
    u0, v0 = 0.5 * (w - 1), 0.5 * (h - 1)
    # panel (x, y) = centre + k R (u - u0, v - v0): the inverse map of warpAffine
    M = np.array(
        [
            [k * c, -k * s, cx - k * (c * u0 - s * v0)],
            [k * s, k * c, cy - k * (s * u0 + c * v0)],
        ]
    )
    return panel, M


@dataclass(frozen=True, eq=False)
class TexturePatch:
    """The wall relief under the view, sampled on demand (what :func:`sample_patch` returns,
    without computing the pixels nobody reads).

    The contact mechanics read the relief only on the contact's box; a flight's camera hands
    this instead of a whole (H, W) patch, and the mechanics sample the box
    (:meth:`block`). The samples are :func:`sample_patch`'s at exact bilinear weights (OpenCV's
    warp rounds the weights to 1/32 px): equal to the rounding level.

    Attributes
    ----------
    panel_mm, panel_pitch_mm, centre_mm, rotation_rad, shape_px, pitch_mm
        As for :func:`sample_patch` (the panel is not copied: do not change it).
    """

    panel_mm: np.ndarray
    panel_pitch_mm: float
    centre_mm: tuple[float, float]
    rotation_rad: float
    shape_px: tuple[int, int]
    pitch_mm: float

    def __post_init__(self) -> None:
        panel, M = _patch_map(self.panel_mm, self.panel_pitch_mm, self.centre_mm, self.rotation_rad,
                              self.shape_px, self.pitch_mm)
        object.__setattr__(self, "_panel", panel if panel.dtype == np.float32 else panel.astype(np.float32))
        object.__setattr__(self, "_map", M)

    @property
    def shape(self) -> tuple[int, int]:
        """The view's (H, W), px."""
        return tuple(self.shape_px)

    def full(self) -> np.ndarray:
        """The whole patch: :func:`sample_patch`, (H, W) float32 mm."""
        return sample_patch(self.panel_mm, self.panel_pitch_mm, self.centre_mm, self.rotation_rad,
                            self.shape_px, self.pitch_mm)

    def block(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Rows r0:r1, columns c0:c1 of the patch, (r1 - r0, c1 - c0) float32 mm."""
        from aerotact.sensors.gelsight import kernels

        if not kernels.AVAILABLE:  # pragma: no cover - numba missing
            return self.full()[r0:r1, c0:c1]
        hp, wp = self._panel.shape
        return kernels.affine_bilinear(self._panel, 0, 0, hp, wp, True, self._map, r0, r1, c0, c1)
