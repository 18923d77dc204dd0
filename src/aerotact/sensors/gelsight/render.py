"""Gel state -> camera image (RGB, uint8, H x W x 3).

In:  a :class:`GelState` (deformation height map) and marker centres in px, plus a
     ``numpy.random.Generator`` for the camera noise (None: a noise-free image).
Out: the GelSight camera frame, RGB channel order (convert with ``img[..., ::-1]`` for
     OpenCV's BGR), H x W x 3 uint8.

The contract every renderer meets is :class:`Renderer`; ``renderers.make_renderer`` builds one
by name. This module holds the ``"fast"`` one, :class:`FastRenderer`: a photometric model of
the GelSight optics.

* The LED light is guided along the curved acrylic shell and gel, so the illumination is
  fixed relative to the local undeformed surface: the optics sees the contact
  deformation (``GelState.height_mm``) relative to the undeformed dome, whose own
  curvature is part of the (measured, here modelled) background. Normals come from
  ``np.gradient`` of the deformation height map.
* Three LED arrays (red, green, blue) at the rim, ~120 deg apart in azimuth and at a
  grazing elevation, light a Lambertian coating: channel k sees ``n . l_k`` of LED k (and
  a little of the others: camera colour-filter crosstalk), weighted by a falloff map that
  dims each LED away from its side of the view. A diffuse ambient floor, vignetting and a
  fixed low-frequency mottling of the coating and a few dust specks complete the
  no-contact background, which
  matches the colour gradients of real GelSight frames (red-pink on one side, blue-violet
  on another, a greyish centre).
* The background is precomputed; a frame adds only the *change* of shading
  ``gain_k falloff_k (n . l_k - n0 . l_k)`` inside the bounding box of the deformation,
  so the no-contact frame is exactly the background.
* Markers absorb ``marker_opacity`` of the light (per channel: a dark violet ink): each
  is a dark disc with a slightly irregular outline, a grainy ink density and a soft (erf)
  edge, splatted from precomputed kernels at 1/8 px
  sub-pixel phases (anti-aliased, sub-pixel positioned).
* Then a slight Gaussian blur (optics) and Gaussian camera noise (a random slice of a
  precomputed, seeded noise bank: cheap and statistically white within a frame), rounded
  and saturated to uint8.
* Without contact the frame before the noise depends on the markers alone; it is kept for
  the last marker set, so a no-contact frame costs the noise and the rounding only.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import cv2
import numpy as np
from scipy.special import ndtr

from aerotact.sensors.gelsight import kernels
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelState

__all__ = ["Renderer", "FastRenderer", "check_frame_inputs"]

_SUBPIXEL_PHASES = 8  # marker kernels every 1/8 px


@runtime_checkable
class Renderer(Protocol):
    """Turns a gel state and marker positions into a camera frame."""

    config: GelSightConfig

    def render(
        self, state: GelState, marker_px: np.ndarray, rng: np.random.Generator | None
    ) -> np.ndarray:
        """Render one frame.

        Parameters
        ----------
        state : GelState
            Deformed gel (height map in the view).
        marker_px : ndarray, (N, 2)
            Marker centres (u, v) in px, (0, 0) = centre of the top-left pixel.
        rng : numpy.random.Generator or None
            Camera noise source; None renders without noise (deterministic).

        Returns
        -------
        ndarray, (H, W, 3) uint8
            RGB image.
        """
        ...


def check_frame_inputs(state: GelState, marker_px: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Validate a render request; return the markers as a float64 (N, 2) array."""
    markers = np.asarray(marker_px, dtype=np.float64)
    if markers.ndim != 2 or markers.shape[1] != 2 or not np.all(np.isfinite(markers)):
        raise ValueError(f"marker_px must be a finite (N, 2) array of (u, v) px, got shape {markers.shape}")
    if state.height_mm.shape != shape:
        raise ValueError(f"state.height_mm has shape {state.height_mm.shape}; expected {shape}")
    return markers


class FastRenderer:
    """Photometric GelSight renderer (see the module docstring).

    Parameters
    ----------
    config : GelSightConfig
    seed : int
        Seeds the fixed pattern of this sensor (background mottling, marker outlines,
        the camera noise bank). The per-frame noise is drawn with the ``rng`` of
        :meth:`render`.
    marker_radius_px : ndarray (N,), optional
        Radius of each marker (e.g. ``MarkerGrid.radius_px``); default: the nominal radius
        for every marker. Renders accept any N; marker i uses outline i modulo this length.
    """

    def __init__(
        self, config: GelSightConfig, seed: int = 0, marker_radius_px: np.ndarray | None = None
    ) -> None:
        self.config = config
        rng = np.random.default_rng(seed)
        h, w = config.shape
        self._shape = (h, w)
        p = config.pixel_pitch_mm
        x = ((np.arange(w) - 0.5 * (w - 1)) * p).astype(np.float32)[None, :].repeat(h, 0)
        y = ((np.arange(h) - 0.5 * (h - 1)) * p).astype(np.float32)[:, None].repeat(w, 1)
        # LED directions l_k (unit, from the surface to the LED; third axis towards the camera).
        el = np.radians(config.led_elevation_deg)
        az = np.radians(np.asarray(config.led_azimuth_deg))
        self._led_dir = np.stack(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.full(3, np.sin(el))], axis=1
        ).astype(np.float32)  # (3 LEDs, 3)
        # Channel response to each LED: own channel 1, the others the crosstalk: (3 ch, 3 LEDs).
        ct = config.led_crosstalk
        mix = np.full((3, 3), ct, np.float32) + np.eye(3, dtype=np.float32) * (1.0 - ct)
        self._channel_gain = (mix * np.asarray(config.led_gain_dn, np.float32)[None, :]).astype(np.float32)
        # Falloff of each LED array across the view: brightest at its own rim.
        half_diag = 0.5 * float(np.hypot(*config.view_size_mm))
        self._falloff = np.empty((3, h, w), np.float32)
        for k in range(3):
            along = (x * np.cos(az[k]) + y * np.sin(az[k])) / half_diag  # +1 at the LED's side
            self._falloff[k] = 1.0 - config.led_falloff * 0.5 * (1.0 - along)
        # Per-channel, per-LED weight maps: W[c, k] = channel_gain[c, k] * falloff[k].
        self._weights = (self._channel_gain[:, :, None, None] * self._falloff[None]).astype(np.float32)

        # Undeformed surface: flat in the local frame of the shell, n0 = (0, 0, 1).
        self._shade0 = np.maximum(self._led_dir[:, 2], 0.0).astype(np.float32)  # (3 LEDs,)
        shade0 = np.broadcast_to(self._shade0[:, None, None], (3, h, w))
        rr = (x * x + y * y) / (half_diag * half_diag)
        vignette = (1.0 - config.vignetting * rr).astype(np.float32)
        background = np.empty((h, w, 3), np.float32)
        for c in range(3):
            background[..., c] = config.ambient_dn[c] + np.einsum("khw,khw->hw", self._weights[c], shade0)
        background *= vignette[..., None]
        if config.mottling_dn > 0:
            mottle = cv2.GaussianBlur(rng.standard_normal((h, w)).astype(np.float32), (0, 0), 12.0)
            mottle *= config.mottling_dn / max(float(mottle.std()), 1e-9)
            tint = 1.0 + 0.15 * rng.standard_normal(3).astype(np.float32)
            background += mottle[..., None] * tint[None, None, :]
        if config.specks > 0:
            # Dust and coating defects: a few small, slightly blurred dark or bright specks.
            specks = np.zeros((h, w), np.float32)
            for _ in range(config.specks):
                centre = (int(rng.integers(0, w)), int(rng.integers(0, h)))
                radius = int(rng.integers(1, 3))
                cv2.circle(specks, centre, radius, float(rng.choice([-1.0, 0.6]) * rng.uniform(20, 60)), -1, cv2.LINE_AA)
            background += cv2.GaussianBlur(specks, (0, 0), 0.8)[..., None]
        self._vignette = vignette
        # The same weights factored for the compiled shading: W[c, k] vig = gain[c, k] (falloff[k] vig).
        self._fv = np.ascontiguousarray(self._falloff * vignette[None], dtype=np.float32)
        self._opacity = np.asarray(config.marker_opacity, np.float32)
        self.background = background  # (H, W, 3) float32, RGB, DN

        # Camera noise bank: white Gaussian of std noise_std_dn, two frames long.
        self._noise_bank = (config.noise_std_dn * rng.standard_normal(h * w * 3 * 2 + 1)).astype(np.float32)

        # Marker kernels.
        r_nom = config.marker_radius_mm / config.pixel_pitch_mm
        radii = np.atleast_1d(np.asarray(marker_radius_px if marker_radius_px is not None else [r_nom], float))
        if radii.ndim != 1 or not np.all(np.isfinite(radii)) or np.any(radii <= 0):
            raise ValueError(f"marker_radius_px must be a 1-D array of positive radii in px, got {radii!r}")
        self._build_marker_kernels(radii, rng)
        # (markers, optical frame before noise) of the last no-contact render
        self._no_contact: tuple[np.ndarray, np.ndarray] | None = None
        # Shading by the compiled kernel (numba) when it loads; False: the NumPy passes (the
        # same frames; kept as the reference the equivalence tests compare with).
        self.fused = True

    # ---- shading ----------------------------------------------------------------------------
    def _shading(self, surface_mm: np.ndarray) -> np.ndarray:
        """Lambertian n . l_k of the three LEDs for a height map towards the camera.

        Parameters
        ----------
        surface_mm : ndarray, (h, w) float32
            Gel surface height towards the camera (deformation), mm.

        Returns
        -------
        ndarray, (3, h, w) float32
        """
        gy, gx = np.gradient(surface_mm, self.config.pixel_pitch_mm)
        inv = 1.0 / np.sqrt(1.0 + gx * gx + gy * gy)
        out = np.empty((3,) + surface_mm.shape, np.float32)
        for k in range(3):
            lx, ly, lz = self._led_dir[k]
            # n = (-s_x, -s_y, 1) / |.|
            np.maximum((lz - lx * gx - ly * gy) * inv, 0.0, out=out[k])
        return out

    # ---- markers ------------------------------------------------------------------------------
    def _build_marker_kernels(self, radii: np.ndarray, rng: np.random.Generator) -> None:
        cfg = self.config
        n = len(radii)
        edge = cfg.marker_edge_px
        half = int(np.ceil(radii.max() * 1.15 + 2.5 * edge + 1.0))
        k = 2 * half + 1
        self._kernel_half = half
        ph = _SUBPIXEL_PHASES
        # Slightly irregular outline: r(theta) = r_i (1 + sum_m a_m cos(m theta + phi_m)), m = 2..4.
        harm = np.arange(2, 5)
        amp = rng.normal(0.0, 0.015, size=(n, len(harm)))
        phase = rng.uniform(0.0, 2 * np.pi, size=(n, len(harm)))
        grid = np.arange(k, dtype=np.float64) - half
        offs = np.arange(ph) / ph
        # dx[pu, j] = column j minus centre at phase pu
        dx = grid[None, :] - offs[:, None]
        dxx = dx[None, :, None, :]  # (1, pu, 1, j)
        dyy = dx[:, None, :, None]  # (pv, 1, i, 1)
        rho = np.sqrt(dxx**2 + dyy**2)  # (pv, pu, i, j)
        theta = np.arctan2(dyy, dxx)
        kern = np.empty((n, ph, ph, k, k), np.float32)
        for i in range(n):
            if kernels.AVAILABLE:  # (the same cosines, without NumPy's per-element overhead)
                harmonics = kernels.harmonic_cos(theta, harm, phase[i]).reshape((len(harm),) + theta.shape)
            else:
                harmonics = np.cos(harm[:, None, None, None, None] * theta + phase[i][:, None, None, None, None])
            r_theta = radii[i] * (1.0 + np.tensordot(amp[i], harmonics, axes=1))
            # Grainy ink: a fixed, slightly smoothed density variation inside the dot.
            grain = cv2.GaussianBlur(rng.standard_normal((k, k)).astype(np.float32), (0, 0), 0.7)
            grain *= cfg.marker_grain / max(float(grain.std()), 1e-9)
            kern[i] = ndtr((r_theta - rho) / edge) * (1.0 + grain)[None, None]
        self._kernels = kern.reshape(n, ph, ph, k * k)

    def _marker_coverage(self, marker_px: np.ndarray) -> np.ndarray:
        """Fraction of each pixel covered by a marker, (H, W) float32 in [0, 1].

        The max over markers of their kernels, taken kernel by kernel on its (clipped)
        square of the image: max is exact in any order, so this is the same array as one
        scatter-max over all kernel pixels, without the 40k-element index arithmetic.
        """
        h, w = self._shape
        cov = np.zeros((h, w), np.float32)
        if len(marker_px) == 0:
            return cov
        ph = _SUBPIXEL_PHASES
        if kernels.AVAILABLE and self.fused:
            # the steps below in one compiled pass (the same placement, max in place)
            kernels.marker_coverage(cov, self._kernels, np.ascontiguousarray(marker_px, np.float64),
                                    self._kernel_half, ph)
            return cov
        q = np.round(marker_px * ph).astype(np.int64)  # position in 1/ph px
        base = q // ph
        frac = q - base * ph  # 0..ph-1
        half = self._kernel_half
        # Drop markers whose kernel lies entirely outside the view.
        keep = (base[:, 0] > -half - 1) & (base[:, 0] < w + half) & (base[:, 1] > -half - 1) & (base[:, 1] < h + half)
        idx = np.flatnonzero(keep)
        if idx.size == 0:
            return cov
        k = 2 * half + 1
        n_kernels = self._kernels.shape[0]
        kern = self._kernels[idx % n_kernels, frac[idx, 1], frac[idx, 0]].reshape(-1, k, k)  # (M, k, k)
        left = (base[idx, 0] - half).tolist()  # column of each kernel's first column
        top = (base[idx, 1] - half).tolist()
        for i, (c0, r0) in enumerate(zip(left, top)):
            i0, j0 = max(0, -r0), max(0, -c0)
            i1, j1 = min(k, h - r0), min(k, w - c0)
            blk = cov[r0 + i0 : r0 + i1, c0 + j0 : c0 + j1]
            np.maximum(blk, kern[i, i0:i1, j0:j1], out=blk)
        return cov

    # ---- frame ------------------------------------------------------------------------------
    def render(
        self, state: GelState, marker_px: np.ndarray, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Render one RGB frame; see :meth:`Renderer.render`."""
        markers = check_frame_inputs(state, marker_px, self._shape)
        if not state.in_contact:
            # Without contact the frame before noise depends on the markers alone: kept for
            # the last marker set (the no-contact frames of a flight all show the reference).
            cached = self._no_contact
            if cached is None or cached[0].shape != markers.shape or not np.array_equal(cached[0], markers):
                cached = (markers.copy(), self.optics(self.background.copy(), markers))
                self._no_contact = cached
            # (the compiled camera pass leaves its input as it is: no copy of the cached frame)
            return self.camera(cached[1] if self._camera_fused else cached[1].copy(), rng)
        return self.finish(self._shaded(state.height_mm), markers, rng)

    def finish(self, img: np.ndarray, markers: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Markers, optics blur and camera noise on a shaded float32 frame; returns uint8.
        Shared by every renderer so that markers and noise look the same whatever the shading."""
        return self.camera(self.optics(img, markers), rng)

    def optics(self, img: np.ndarray, markers: np.ndarray) -> np.ndarray:
        """Markers and optics blur on a shaded float32 frame (modified in place where it is
        C-contiguous, else on a contiguous copy); float32."""
        cfg = self.config
        if len(markers):
            cov = self._marker_coverage(markers)
            # Transmission 1 - opacity_c * coverage per channel: one compiled pass where numba
            # loads (the cv2 passes to the rounding level), else cv2 (~3x faster than broadcasting).
            if kernels.AVAILABLE and self.fused:
                if not img.flags.c_contiguous:  # (the compiled pass walks the frame as one run)
                    img = np.ascontiguousarray(img)
                kernels.apply_transmission(img, cov, self._opacity)
            else:
                transmission = cv2.merge([cv2.addWeighted(cov, -o, cov, 0.0, 1.0) for o in cfg.marker_opacity])
                cv2.multiply(img, transmission, dst=img)
        if cfg.blur_sigma_px > 0.05:
            img = cv2.GaussianBlur(img, (0, 0), cfg.blur_sigma_px)
        return img

    def camera(self, img: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Camera noise and rounding to uint8 of an optical float32 frame (the NumPy path adds
        the noise in place; the compiled one leaves ``img`` as it is)."""
        cfg = self.config
        if rng is not None and cfg.noise_std_dn > 0:
            size = img.size
            start = int(rng.integers(0, self._noise_bank.size - size))
            if self._camera_fused and img.flags.c_contiguous:
                return kernels.noisy_uint8(img, self._noise_bank, start)  # the same bits, one pass
            img += self._noise_bank[start : start + size].reshape(img.shape)
        return cv2.convertScaleAbs(img)  # round, saturate to [0, 255]

    @property
    def _camera_fused(self) -> bool:
        return kernels.AVAILABLE and self.fused

    def _shaded(self, height_mm: np.ndarray) -> np.ndarray:
        """The background with the deformation's shading added, a new (H, W, 3) float32 frame."""
        if kernels.AVAILABLE and self.fused:
            img = np.empty_like(self.background)
            if self._add_contact_shading(img, height_mm, background=self.background):
                return img  # the background's copy and the shading in one pass
        img = self.background.copy()
        self._add_contact_shading(img, height_mm)
        return img

    def _shading_box(self, height_mm: np.ndarray) -> tuple[int, int, int, int] | None:
        """Rows r0:r1, columns c0:c1 holding every deformation of 1 um or more (+ 2 px), or None:
        deformations below 1 um change the shading by well under 1 DN."""
        h, w = self._shape
        if kernels.AVAILABLE and self.fused and height_mm.flags.c_contiguous:
            # (the same box in one compiled scan: rows scanned from each end only)
            r_first, r_last, c_first, c_last = kernels.active_box(height_mm, np.float32(1e-3))
            if r_first < 0:
                return None
            return max(r_first - 2, 0), min(r_last + 3, h), max(c_first - 2, 0), min(c_last + 3, w)
        active = height_mm > 1e-3
        rows = np.flatnonzero(active.any(axis=1))
        if rows.size == 0:
            return None
        cols = np.flatnonzero(active.any(axis=0))
        return max(rows[0] - 2, 0), min(rows[-1] + 3, h), max(cols[0] - 2, 0), min(cols[-1] + 3, w)

    def _add_contact_shading(self, img: np.ndarray, height_mm: np.ndarray,
                             background: np.ndarray | None = None) -> bool:
        """Add the change of LED shading caused by the deformation (in place, bounding box only).

        ``background``: write ``background`` plus the change into ``img`` instead (the compiled
        pass only; then False, with ``img`` untouched, where that pass does not run)."""
        box = self._shading_box(height_mm)
        compiled = box is not None and kernels.AVAILABLE and self.fused and box[1] - box[0] >= 2 \
            and box[3] - box[2] >= 2
        if background is not None and not compiled:
            return False
        if box is None:
            return True
        r0, r1, c0, c1 = box
        if compiled:
            # One compiled pass over three factored weight maps (the NumPy passes below to the
            # rounding level: the products in another order).
            p = self.config.pixel_pitch_mm
            kernels.contact_shading_gains(np.ascontiguousarray(height_mm), r0, r1, c0, c1, np.float32(p),
                                          np.float32(2.0 * p), self._led_dir, self._shade0, self._channel_gain,
                                          self._fv, img if background is None else background, img)
            return True
        box = (slice(r0, r1), slice(c0, c1))
        d_shade = self._shading(height_mm[box]) - self._shade0[:, None, None]  # (3 LEDs, h, w)
        vig = self._vignette[box]
        for c in range(3):
            wts = self._weights[c][:, box[0], box[1]]
            img[box[0], box[1], c] += (wts[0] * d_shade[0] + wts[1] * d_shade[1] + wts[2] * d_shade[2]) * vig
        return True
