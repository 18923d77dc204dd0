"""Perception: camera frames and readings in, estimates out (real or simulated sensors).

``markers``  GelSight marker detection on the no-contact reference (:func:`detect_markers`
             -> :class:`MarkerGrid`) and Lucas-Kanade tracking of the central markers on
             every frame (:class:`MarkerTracker` -> :class:`MarkerField`, whose
             ``feature()`` is the (2N,) displacement feature of the force estimator).
             In: (H, W, 3) uint8 frames at the camera rate (30 Hz); out: one field per frame.
"""

from aerotact.perception.markers import (
    MarkerField,
    MarkerGrid,
    MarkerSource,
    MarkerTracker,
    darkness_map,
    detect_markers,
    to_gray,
)

__all__ = [
    "MarkerField",
    "MarkerGrid",
    "MarkerSource",
    "MarkerTracker",
    "darkness_map",
    "detect_markers",
    "to_gray",
]
