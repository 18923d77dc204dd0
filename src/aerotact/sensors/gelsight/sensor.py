"""The simulated GelSight sensor: contact in, camera frame and truth out.

A pure model (no simulator objects): :class:`GelSightModel` ties the contact mechanics
(``contact.py``), the marker grid (``markers.py``) and a renderer (``render.py``).

In:  one :class:`GelContact` per camera frame (or None: no contact), forces in the sensor
     frame S; a ``numpy.random.Generator`` for the camera noise.
Out: an RGB uint8 frame (H, W, 3) and a :class:`GelTruth` (true marker positions, contact
     state, the applied force). Rate: ``config.frame_rate_hz`` (30 Hz), latency
     ``config.latency_s``; the caller (the sim loop) applies both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact, GelContactModel, GelState
from aerotact.sensors.gelsight.markers import MarkerGrid, displaced_markers_px, make_marker_grid
from aerotact.sensors.gelsight.render import Renderer
from aerotact.sensors.gelsight.renderers import make_renderer

__all__ = ["GelSightModel", "GelTruth"]


@dataclass(frozen=True, eq=False)
class GelTruth:
    """Ground truth that goes with one simulated frame.

    Attributes
    ----------
    marker_px : ndarray, (N, 2) float64
        True marker centres (u, v) in this frame, px.
    reference_marker_px : ndarray, (N, 2) float64
        Marker centres without contact, px.
    in_contact : bool
    normal_force_n : float
        Normal force, N.
    shear_force_n : ndarray, (2,) float64
        Tangential force (fx, fy), N, sensor frame S.
    torque_nm : float
        Torque about the sensor z axis, N m.
    indentation_m : float
        Gel indentation, m.
    contact_radius_mm : float
        Contact radius, mm.
    gross_slip : bool
        True when the shear reached the friction limit (the gel slides).
    """

    marker_px: np.ndarray
    reference_marker_px: np.ndarray
    in_contact: bool
    normal_force_n: float
    shear_force_n: np.ndarray
    torque_nm: float
    indentation_m: float
    contact_radius_mm: float
    gross_slip: bool

    @property
    def marker_displacement_px(self) -> np.ndarray:
        """Marker motion (du, dv) relative to the reference, px, (N, 2)."""
        return self.marker_px - self.reference_marker_px


class GelSightModel:
    """One simulated GelSight sensor (its gel, markers and camera are fixed by the seed).

    Parameters
    ----------
    config : GelSightConfig, optional
        Sensor parameters (default: the paper's sensor).
    seed : int
        Seeds this sensor's fixed pattern: marker irregularity, marker outlines, background
        mottling, noise bank. Frame noise comes from the ``rng`` passed to :meth:`frame`.
    renderer : str
        Renderer name (see ``renderers.make_renderer``).

    Examples
    --------
    >>> model = GelSightModel(seed=0)
    >>> image, truth = model.frame(GelContact(normal_force_n=5.0), np.random.default_rng(1))
    >>> image.shape, truth.in_contact
    ((240, 320, 3), True)
    """

    def __init__(self, config: GelSightConfig | None = None, seed: int = 0, renderer: str = "fast") -> None:
        self.config = config if config is not None else GelSightConfig()
        rng = np.random.default_rng(seed)
        self.markers: MarkerGrid = make_marker_grid(self.config, rng)
        self.contact_model = GelContactModel(self.config)
        self.renderer: Renderer = make_renderer(
            renderer, self.config, seed=int(rng.integers(2**31)), marker_radius_px=self.markers.radius_px
        )

    def gel_state(self, contact: GelContact | None) -> GelState:
        """Deformed gel for a contact (None: undeformed)."""
        return self.contact_model.compute(contact)

    def reference_frame(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """The no-contact frame (taken before take-off as the tracking reference).

        Parameters
        ----------
        rng : numpy.random.Generator, optional
            Camera noise; None gives the noise-free reference.

        Returns
        -------
        ndarray, (H, W, 3) uint8, RGB
        """
        return self.renderer.render(self.contact_model.no_contact(), self.markers.reference_px, rng)

    def frame(
        self, contact: GelContact | None, rng: np.random.Generator | None
    ) -> tuple[np.ndarray, GelTruth]:
        """Simulate one camera frame.

        Parameters
        ----------
        contact : GelContact or None
            The contact during this frame's exposure; None: nothing touches the gel.
        rng : numpy.random.Generator or None
            Camera noise; None gives a noise-free frame.

        Returns
        -------
        image : ndarray, (H, W, 3) uint8
            RGB frame.
        truth : GelTruth
        """
        return self.frame_of_state(self.contact_model.compute(contact), rng)

    def frame_of_state(self, state: GelState, rng: np.random.Generator | None) -> tuple[np.ndarray, GelTruth]:
        """:meth:`frame` of a gel state computed elsewhere (e.g. by a contact model of another
        indenter geometry, ``GelContactModel(config with another gel_radius_mm)``): the same
        markers, renderer and camera noise."""
        marker_px = displaced_markers_px(self.markers, state, self.config)
        image = self.renderer.render(state, marker_px, rng)
        truth = GelTruth(
            marker_px=marker_px,
            reference_marker_px=self.markers.reference_px.copy(),
            in_contact=state.in_contact,
            normal_force_n=state.normal_force_n,
            shear_force_n=np.asarray(state.shear_force_n, dtype=float),
            torque_nm=state.torque_nm,
            indentation_m=state.indentation_m,
            contact_radius_mm=state.contact_radius_mm,
            gross_slip=state.gross_slip,
        )
        return image, truth
