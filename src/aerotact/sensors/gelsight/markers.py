"""Marker grid printed on the gel (simulation side): reference and displaced positions.

In:  the config (spacing, radius, irregularity) and a seed; a :class:`GelState` per frame.
Out: marker centres in px, (N, 2) arrays of (u, v) = (column, row), with (0, 0) at the
     centre of the top-left pixel (the OpenCV convention for sub-pixel positions).

These are *true* positions for the simulator and the truth labels; perception must find
markers in the images itself (``aerotact.perception``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelState

__all__ = ["MarkerGrid", "make_marker_grid", "px_to_mm", "mm_to_px", "displaced_markers_px"]


def px_to_mm(points_px: np.ndarray, config: GelSightConfig) -> np.ndarray:
    """Image points (u, v) in px -> sensor-frame points (x, y) in mm from the view centre.

    Parameters
    ----------
    points_px : ndarray, (N, 2)
    config : GelSightConfig

    Returns
    -------
    ndarray, (N, 2) float64
    """
    h, w = config.shape
    centre = np.array([0.5 * (w - 1), 0.5 * (h - 1)])
    return (np.asarray(points_px, dtype=float) - centre) * config.pixel_pitch_mm


def mm_to_px(points_mm: np.ndarray, config: GelSightConfig) -> np.ndarray:
    """Inverse of :func:`px_to_mm`."""
    h, w = config.shape
    centre = np.array([0.5 * (w - 1), 0.5 * (h - 1)])
    return np.asarray(points_mm, dtype=float) / config.pixel_pitch_mm + centre


@dataclass(frozen=True, eq=False)
class MarkerGrid:
    """The printed marker array in the no-contact reference image.

    Attributes
    ----------
    reference_px : ndarray, (N, 2) float64
        Marker centres (u, v) without contact, px.
    radius_px : ndarray, (N,) float64
        Radius of each printed dot, px.
    grid_index : ndarray, (N, 2) int
        (row, column) of each marker in the grid, row-major order (top-left first).
    grid_shape : (int, int)
        (rows, columns).
    """

    reference_px: np.ndarray
    radius_px: np.ndarray
    grid_index: np.ndarray
    grid_shape: tuple[int, int]

    @property
    def n_markers(self) -> int:
        """Number of markers N."""
        return int(self.reference_px.shape[0])


def make_marker_grid(config: GelSightConfig, rng: np.random.Generator) -> MarkerGrid:
    """Build the marker grid of one (simulated) gel.

    A rectangular grid of ``config.marker_grid_shape`` markers at ``marker_spacing_mm``,
    centred on the view (markers at half-integer multiples of the spacing), rotated by
    ``marker_grid_rotation_deg`` and perturbed by Gaussian irregularity of std
    ``marker_jitter_mm`` per marker (printing/moulding errors; fixed for a given gel).

    Parameters
    ----------
    config : GelSightConfig
    rng : numpy.random.Generator
        Seeds the irregularity and the dot radii (same seed, same gel).

    Returns
    -------
    MarkerGrid
    """
    rows, cols = config.marker_grid_shape
    s = config.marker_spacing_mm
    ri, ci = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    index = np.stack([ri.ravel(), ci.ravel()], axis=1)
    x = (index[:, 1] - 0.5 * (cols - 1)) * s
    y = (index[:, 0] - 0.5 * (rows - 1)) * s
    th = np.radians(config.marker_grid_rotation_deg)
    pts = np.stack([np.cos(th) * x - np.sin(th) * y, np.sin(th) * x + np.cos(th) * y], axis=1)
    pts = pts + rng.normal(0.0, config.marker_jitter_mm, size=pts.shape)
    r = config.marker_radius_mm / config.pixel_pitch_mm
    radius = r * np.clip(1.0 + rng.normal(0.0, config.marker_radius_jitter, size=len(pts)), 0.5, 1.5)
    return MarkerGrid(
        reference_px=mm_to_px(pts, config),
        radius_px=radius,
        grid_index=index,
        grid_shape=(rows, cols),
    )


def displaced_markers_px(grid: MarkerGrid, state: GelState, config: GelSightConfig) -> np.ndarray:
    """True marker centres under a gel state.

    Parameters
    ----------
    grid : MarkerGrid
    state : GelState
    config : GelSightConfig

    Returns
    -------
    ndarray, (N, 2) float64
        Displaced centres (u, v), px (reference + in-plane displacement of the gel surface).
    """
    if not state.in_contact:
        return grid.reference_px.copy()
    u_mm = state.displacement(px_to_mm(grid.reference_px, config))
    return grid.reference_px + u_mm / config.pixel_pitch_mm
