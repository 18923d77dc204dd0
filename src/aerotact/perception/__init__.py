"""Perception: camera frames and readings in, estimates out (real or simulated sensors).

``markers``  GelSight marker detection on the no-contact reference (:func:`detect_markers`
             -> :class:`MarkerGrid`) and Lucas-Kanade tracking of the central markers on
             every frame (:class:`MarkerTracker` -> :class:`MarkerField`, whose
             ``feature()`` is the (2N,) displacement feature of the force estimator).
             In: (H, W, 3) uint8 frames at the camera rate (30 Hz); out: one field per frame.
``force``    marker feature -> contact force: the paper's kNN (K = 50) and stronger
             estimators behind one ``fit``/``predict`` interface, versioned model files.
``contact``  contact detection from marker motion with hysteresis (the controller's switch).
``texture``  full frame -> ResNet18 -> 7-class likelihood -> temporal belief; ONNX
             inference (``TextureRecognizer``) and contact detection from ``p(none)``.
``evaluate`` force-estimator metrics.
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
