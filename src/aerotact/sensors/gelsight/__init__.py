"""Simulated GelSight tactile sensor: contact -> gel -> marker motion -> camera image.

A pure NumPy/OpenCV library (no simulator objects). Blocks, in data-flow order:

``config``    :class:`GelSightConfig`, validated parameters and the normal stiffness model
              ``force_n(indentation_m)`` / ``indentation_m(force_n)`` shared with the physics.
``textures``  wall height maps (mm) of the paper's six samples + ``none``; patch sampling.
``contact``   :class:`GelContact` (forces, centre, texture) -> :class:`GelState` (deformation,
              pressure, contact mask, in-plane displacement field); closed-form contact
              mechanics (Hertz, Boussinesq-form spread, Mindlin-Cattaneo shear, Lubkin twist).
``markers``   the printed marker grid and its displaced (true) positions, px.
``render``    :class:`GelState` + marker px -> RGB uint8 frame: the :class:`Renderer` contract
              and the ``"fast"`` :class:`FastRenderer`.
``taxim_renderer``  the ``"taxim"`` renderer (Taxim's calibrated optics; optional packages).
``renderers`` ``make_renderer(name, config, seed)``: a renderer by name.
``sensor``    :class:`GelSightModel`: ``reference_frame()``, ``frame(contact, rng)``.
``sheet``     ``contact_sheet(...)``: a labelled grid of frames to look at.

In: one :class:`GelContact` per camera frame (30 Hz), sensor frame S (x right, y down the
image, z out of the gel into the object). Out: an RGB frame (240 x 320 x 3 uint8) and
:class:`GelTruth`. Latency (one frame) is declared in the config and applied by the loop.
"""

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact, GelContactModel, GelDisplacement, GelState
from aerotact.sensors.gelsight.markers import MarkerGrid, displaced_markers_px, make_marker_grid
from aerotact.sensors.gelsight.render import FastRenderer, Renderer
from aerotact.sensors.gelsight.renderers import make_renderer
from aerotact.sensors.gelsight.sensor import GelSightModel, GelTruth
from aerotact.sensors.gelsight.textures import (
    TEXTURE_NAMES,
    TEXTURES,
    TexturePatch,
    make_texture,
    sample_patch,
    texture_class_id,
)

__all__ = [
    "GelSightConfig",
    "GelContact",
    "GelContactModel",
    "GelDisplacement",
    "GelState",
    "MarkerGrid",
    "make_marker_grid",
    "displaced_markers_px",
    "Renderer",
    "FastRenderer",
    "make_renderer",
    "GelSightModel",
    "GelTruth",
    "TEXTURES",
    "TEXTURE_NAMES",
    "TexturePatch",
    "make_texture",
    "sample_patch",
    "texture_class_id",
]
