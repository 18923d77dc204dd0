"""The ``"taxim"`` renderer: Taxim's calibrated optics for the gel, aerotact's markers.

In:  a :class:`GelState` (deformation height map, mm, at ``config.pixel_pitch_mm``) and
     marker centres in px, plus a ``numpy.random.Generator`` for the camera noise (None: a
     noise-free image).
Out: the camera frame, RGB, (H, W, 3) uint8 -- the same contract as
     :class:`~aerotact.sensors.gelsight.render.FastRenderer`.

Needs the optional packages ``taxim`` (>= 1.4.1, its JAX backend) and ``jax``
(``pip install aerotact[taxim]``); build it with ``make_renderer("taxim", config, seed)``.

What Taxim does here, and what it does not
------------------------------------------
Taxim (Si and Yuan, RA-L 2022; the PyPI ``taxim`` package is Tim Schneider's JAX/PyTorch
port that ships two real calibrations, ``gelsight`` and ``gelsight_mini``) maps a gel
surface to an image with a per-pixel polynomial lookup table indexed by the surface normal
(magnitude and direction, 125 x 125 bins) and the pixel position, calibrated by pressing
balls into a real sensor, on top of that sensor's real no-contact frame; optionally it
casts calibrated shadows at the contact boundary.

* Optics: Taxim's, unchanged: ``Taxim.render`` with its calibration files.
* Gel deformation: aerotact's. ``GelState.height_mm`` already *is* the deformed gel
  (Hertz, the thin-layer exterior, the texture imprint; ``contact.py``), so Taxim's own
  soft-body approximation (a pyramid of Gaussian blurs of the object height map outside a
  pinned core) is switched off (``deform_pyramid_sigma_rel`` empty): Taxim then renders
  exactly the surface it is given, after its final 2 px smoothing.
* Markers, optical blur and camera noise: aerotact's, identical to the fast renderer's
  (a :class:`FastRenderer` of the same config and seed supplies the marker coverage and
  the noise bank, so marker outlines match the fast renderer's frame for frame).

Height map conversion
---------------------
Taxim's height map is the *object* surface in mm, measured from the gel point furthest
from the camera (0) towards the camera (negative), on its native camera grid
(``gelsight``: 640 x 480 px at 0.0295 mm/px, an 18.9 x 14.2 mm view). Its gel pad has a
measured dome shape ``g <= 0`` (max 0 at the view centre, -1.39 mm in the corners for
``gelsight``; flat for ``gelsight_mini``); where the object lies below the pad
(``object < g``) the gel follows the object. Ours is the deformation ``d >= 0`` of the gel
towards the camera relative to the undeformed dome, on the sensor grid (320 x 240 at
0.055 mm/px, a 17.6 x 13.2 mm view). So:

1. Our view covers the central ``cw x ch = round(W p / 0.0295) x round(H p / 0.0295)``
   native px (597 x 447 for the defaults); ``d`` is resampled onto it (bicubic, pixel
   centres aligned as ``cv2.resize`` does, so the way back is the exact inverse) and
   edge-extended to the full native canvas (no artificial step at the crop border).
2. Object height ``h = g - d`` where ``d > 1e-5 mm``, else +1 mm (nothing touches): Taxim's
   deformed gel ``min(h, g) = g - d``, i.e. its dome pushed in by exactly our deformation.
3. Taxim renders the full native frame (RGB in [0, 1], scaled to DN), the central crop is
   resized to W x H with ``cv2.INTER_AREA``. The effective pixel pitch differs from
   Taxim's calibration by at most 0.1 % (rounding of the crop size).

The no-contact frame is rendered once at construction (it also compiles the JAX function)
and cached. Taxim looks its shading up in discrete normal bins, so float-level differences
(FFT blurs) flip single pixels by a few DN anywhere in the frame; a contact frame
therefore takes Taxim's output only in the bounding box of the deformation above 1 um (as
the fast renderer does), grown by the reach of Taxim's smoothing and shadows, and the
cached reference elsewhere: no contact, no change, exactly.

Cost (2-core CPU, JAX CPU backend): ~90 ms a frame without shadows, several hundred ms
with (``shadow=True``: ~600 ms), against ~2 ms for the fast renderer; JAX compiles on the
first frame of a process (~0.8 s; 3-5 s more for the shadow path), after ~2.5 s to load a
calibration. One Taxim instance per (calibration, device) is shared by all renderers of a
process.
"""

from __future__ import annotations

import functools
import math
import warnings
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelState
from aerotact.sensors.gelsight.render import FastRenderer, check_frame_inputs

__all__ = ["TaximRenderer", "TAXIM_CALIBRATIONS"]

#: Taxim's bundled calibrations: name -> attribute of the ``taxim`` package holding its folder.
TAXIM_CALIBRATIONS = {"gelsight": "CALIB_GELSIGHT", "gelsight_mini": "CALIB_GELSIGHT_MINI"}

_INSTALL_HINT = "pip install aerotact[taxim]"
# Deformations below this are "no contact" for Taxim (a 1e-5 mm step tilts the normal by
# ~2e-4 rad, 1/70 of one of Taxim's normal bins: invisible).
_CONTACT_EPS_MM = 1e-5
# Deformations below this leave the image unchanged, as in FastRenderer (a 1 um deformation
# would shade < 1 DN, but can flip Taxim's discrete normal bins by a few DN).
_ACTIVE_EPS_MM = 1e-3
_FAR_MM = 1.0  # object height where nothing touches (any value > 0 would do)
# Taxim's soft-body approximation, switched off (see the module docstring).
_PARAMS = {"simulator": {"deform_pyramid_sigma_rel": [[], []]}}


def _import_taxim() -> Any:
    """Import ``taxim`` and ``jax`` or raise ImportError with the install hint."""
    try:
        import jax  # noqa: F401
        import taxim
        import taxim.taxim_jax  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            f"the 'taxim' GelSight renderer needs the optional packages 'taxim' and 'jax': {_INSTALL_HINT}"
        ) from exc
    return taxim


@functools.lru_cache(maxsize=4)
def _taxim_backend(calib_folder: str, device: str | None) -> Any:
    """One Taxim (JAX) instance per calibration and device (loading + compiling takes seconds)."""
    taxim = _import_taxim()
    with warnings.catch_warnings():
        # taxim 1.4.1 passes device= to jax.jit, deprecated since jax 0.4.3x: not ours to fix.
        warnings.filterwarnings("ignore", message=".*device argument on jit is deprecated", category=DeprecationWarning)
        return taxim.Taxim(calib_folder=Path(calib_folder), params=_PARAMS, backend="jax", device=device)


def _gaussian_reach_px(sigma: float) -> int:
    """Half-width of Taxim's Gaussian kernel (weights >= 1e-5) for a std in px."""
    if sigma <= 0:
        return 0
    size = int(np.round(np.sqrt(-2 * np.log(1e-5 * np.sqrt(2 * np.pi) * sigma)) * sigma)) // 2 * 2 + 1
    return size // 2


class TaximRenderer:
    """GelSight frames from Taxim's calibrated optics (see the module docstring).

    Parameters
    ----------
    config : GelSightConfig
    seed : int
        Seeds the marker outlines and the camera noise bank (as for :class:`FastRenderer`:
        the same seed gives the same marker outlines). Taxim's background is the real
        sensor's no-contact frame, so there is no random background pattern.
    marker_radius_px : ndarray (N,), optional
        Radius of each marker (e.g. ``MarkerGrid.radius_px``); see :class:`FastRenderer`.
    calibration : {"gelsight", "gelsight_mini"} or path
        Which of Taxim's bundled calibrations to use (default ``"gelsight"``: the GelSight
        of the Taxim authors, a dome gel like the paper's sensor; ``"gelsight_mini"`` has a
        flat gel), or a folder with Taxim calibration files.
    shadow : bool
        Also render Taxim's calibrated contact shadows (several times slower).
    device : str, optional
        JAX platform ("cpu", "gpu"); None: JAX's default.

    Raises
    ------
    ImportError
        Without ``taxim`` or ``jax`` (the message says ``pip install aerotact[taxim]``).
    ValueError
        Unknown calibration name, or a sensor view larger than the calibration's view.
    """

    def __init__(
        self,
        config: GelSightConfig,
        seed: int = 0,
        marker_radius_px: np.ndarray | None = None,
        calibration: str | Path = "gelsight",
        shadow: bool = False,
        device: str | None = None,
    ) -> None:
        taxim = _import_taxim()
        self.config = config
        if isinstance(calibration, Path):
            folder = calibration
        elif calibration in TAXIM_CALIBRATIONS:
            folder = Path(getattr(taxim, TAXIM_CALIBRATIONS[calibration]))
        else:
            raise ValueError(
                f"unknown taxim calibration {calibration!r}; allowed: {', '.join(TAXIM_CALIBRATIONS)} "
                "or a pathlib.Path to a calibration folder"
            )
        self.calibration = calibration
        self.shadow = bool(shadow)
        self._taxim = _taxim_backend(str(folder), device)
        tx = self._taxim
        self.native_shape = (int(tx.height), int(tx.width))  # (rows, cols) of Taxim's frame
        self.native_pitch_mm = float(tx.sensor_params.pixmm)

        # Our view on Taxim's native grid: a centred crop of cw x ch native px.
        h, w = config.shape
        nh, nw = self.native_shape
        cw = int(round(w * config.pixel_pitch_mm / self.native_pitch_mm))
        ch = int(round(h * config.pixel_pitch_mm / self.native_pitch_mm))
        if cw > nw or ch > nh or cw < w // 2 or ch < h // 2:
            vw, vh = config.view_size_mm
            raise ValueError(
                f"the sensor view {vw:.2f} x {vh:.2f} mm ({w} x {h} px at pixel_pitch_mm="
                f"{config.pixel_pitch_mm}) needs {cw} x {ch} px of the taxim calibration "
                f"{calibration!r}, whose frame is {nw} x {nh} px at {self.native_pitch_mm} mm/px: "
                f"allowed 1/2 to 1 native px per sensor px and a view of at most "
                f"{nw * self.native_pitch_mm:.2f} x {nh * self.native_pitch_mm:.2f} mm"
            )
        self.crop_shape = (ch, cw)
        r0, c0 = (nh - ch) // 2, (nw - cw) // 2
        self._crop = (slice(r0, r0 + ch), slice(c0, c0 + cw))
        self._pad = (r0, nh - ch - r0, c0, nw - cw - c0)  # top, bottom, left, right
        self._gel_map = self._pad_map(tx)

        # How far Taxim's output can change around the deformation, native px -> sensor px.
        sim = tx.sim_params
        reach = _gaussian_reach_px(max(sim.deform_final_sigma(self.native_shape))) + 2
        if self.shadow:
            reach += int(np.ceil(max(sim.shadow_attachment_kernel_size(self.native_shape)))) + 1
            reach += int(np.ceil(max(sim.shadow_step(self.native_shape)) * (self._shadow_steps(folder) + 1)))
            reach += _gaussian_reach_px(max(sim.shadow_blur_sigma(self.native_shape)))
            reach += _gaussian_reach_px(max(sim.deform_final_sigma(self.native_shape)))
        self._margin_px = int(math.ceil(reach * w / cw)) + 2

        # Markers and noise: a fast renderer of the same config and seed (composition).
        self._overlay = FastRenderer(config, seed=seed, marker_radius_px=marker_radius_px)

        # The no-contact frame (also compiles Taxim's JAX function for this shape).
        self.reference = self._taxim_frame(np.full(self.native_shape, _FAR_MM, np.float32))

    # ---- Taxim ---------------------------------------------------------------------------
    @staticmethod
    def _pad_map(tx: Any) -> np.ndarray:
        """Taxim's gel pad height map (mm, max 0, native grid), as Taxim itself uses it."""
        gel = getattr(tx, "_TaximJax__gel_map_full_res", None)  # exact (taxim 1.4.x internals)
        if gel is not None:
            return np.asarray(gel, dtype=np.float32)
        raise RuntimeError(  # pragma: no cover - only with an incompatible taxim version
            "this taxim version does not expose its gel map (_TaximJax__gel_map_full_res); "
            "aerotact's taxim renderer is written against taxim 1.4.x"
        )

    @staticmethod
    def _shadow_steps(folder: Path) -> int:
        table = np.load(str(folder / "shadowTable.npz"), allow_pickle=True)["shadowTable"]
        return max(len(e) for e in table.reshape(-1))

    def _taxim_frame(self, object_mm: np.ndarray) -> np.ndarray:
        """Taxim image of an object height map (native grid), cropped and resized: (H, W, 3) float32 DN."""
        img = self._taxim.render(object_mm, with_shadow=self.shadow)
        crop = np.ascontiguousarray(np.asarray(img, dtype=np.float32)[self._crop]) * np.float32(255.0)
        h, w = self.config.shape
        return cv2.resize(crop, (w, h), interpolation=cv2.INTER_AREA)

    def object_height_map(self, height_mm: np.ndarray) -> np.ndarray:
        """Taxim's object height map (native grid, mm) that deforms its gel by ``height_mm``.

        Parameters
        ----------
        height_mm : ndarray, (H, W)
            Gel deformation towards the camera, mm (``GelState.height_mm``).

        Returns
        -------
        ndarray, native (rows, cols) float32
            ``g - d`` where the gel is deformed, +1 mm elsewhere (see the module docstring).
        """
        ch, cw = self.crop_shape
        d = cv2.resize(np.asarray(height_mm, np.float32), (cw, ch), interpolation=cv2.INTER_CUBIC)
        top, bottom, left, right = self._pad
        d = cv2.copyMakeBorder(d, top, bottom, left, right, cv2.BORDER_REPLICATE)
        return np.where(d > _CONTACT_EPS_MM, self._gel_map - d, np.float32(_FAR_MM)).astype(np.float32)

    # ---- frame ---------------------------------------------------------------------------
    def render(
        self, state: GelState, marker_px: np.ndarray, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Render one RGB frame; see :meth:`Renderer.render`."""
        markers = check_frame_inputs(state, marker_px, self.config.shape)
        img = self.reference.copy()
        if state.in_contact:
            self._add_contact(img, state.height_mm)
        # Markers, blur and noise exactly as the fast renderer draws them.
        return self._overlay.finish(img, markers, rng)

    def _add_contact(self, img: np.ndarray, height_mm: np.ndarray) -> None:
        """Replace the reference by Taxim's frame around the deformation (in place)."""
        active = height_mm > _ACTIVE_EPS_MM
        rows = np.flatnonzero(active.any(axis=1))
        if rows.size == 0:
            return
        cols = np.flatnonzero(active.any(axis=0))
        h, w = self.config.shape
        m = self._margin_px
        r0, r1 = max(rows[0] - m, 0), min(rows[-1] + m + 1, h)
        c0, c1 = max(cols[0] - m, 0), min(cols[-1] + m + 1, w)
        frame = self._taxim_frame(self.object_height_map(height_mm))
        img[r0:r1, c0:c1] = frame[r0:r1, c0:c1]
