"""Texture-recognition data: simulated presses on the wall panels, real ImageFolder trees, HDF5.

**Simulated frames** (paper Sec. IV-D: the GelSight pressed by hand against each texture,
3,000 frames per class). Every frame is what :class:`~aerotact.sensors.gelsight.GelSightModel`
renders (uint8 RGB, 240 x 320), then passed through the camera effects the closed loop and a
real camera add: sliding (motion) blur, a lighting change (global and per-channel gain) and
extra sensor noise. Per texture frame (label = the texture):

- normal force ``U(1, 10)`` N, shear ``U(0, 0.6) mu F_n`` in a random direction, a twist
  below a third of the gross-slip torque;
- contact location on the gel ``U(-2.5, 2.5)`` mm per axis, a place on the panel ``U(0, 40)``
  mm per axis of one of ``n_panels`` panel instances (40 mm periodic tiles, as the closed loop's
  ``GelSightCamera``), a sensor roll ``U(-pi, pi)`` and a tilt ``N(0, 2 deg)`` per axis;
- motion blur with probability 0.3 (line kernel 1 to 8 px long, random direction), gain
  ``U(0.85, 1.15)`` times a per-channel ``U(0.95, 1.05)``, extra Gaussian noise ``U(0, 3)``
  grey levels.

``none`` (class 0) frames are of three kinds (:class:`FrameKind`, the ``kind`` column):
``FREE`` (nothing touches the gel, 40 %), ``NEAR`` (the sensor grazes a panel:
``F_n < NONE_FORCE_N``, 30 %) and ``RELEASED`` (just pulled off: ``F_n < NONE_FORCE_N`` with a
residual imprint of 10-50 % of the relief and more blur, 30 %); texture frames are ``PRESS``. **Labelling rule:** a frame whose normal force is below ``NONE_FORCE_N`` = 0.3 N is
``none``; texture frames are drawn from 1 N up, so the 0.3-1 N transition band (which the
contact detector's hysteresis covers) is in no split.

**Untextured contact** (``TextureGenConfig.indenters``, 0 by default): after the classes, a
split can hold indenter presses (``INDENT``, label ``CONTACT_LABEL`` = -1): a ball of radius
``U(1.5, 8)`` mm pressed ``U(0.2, 1.0)`` mm into the gel (Hertz against the dome), with the
texture frames' shear, placement, blur, lighting, noise and backgrounds. They show contact that
is none of the textures, as a real sensor's calibration presses do; training asks of them only
"not none".

**Splits and seeds**: ``train``, ``val``, ``test`` are drawn from disjoint random streams
``(seed, split_code, class_id, index)``; each split has its own panel instances (seeded
``(seed, split_code, 7777, class_id, k)``), so forces, placements, panels and noise of the test
split were never seen in training. The simulated sensor instances (``sensor_seeds``: marker
pattern, background) are the hardware and are shared by all splits.

**Contact sequences** (:func:`generate_sequences`): consecutive 30 Hz frames of one press --
approach, ramp, a hold of about 5 N with force ripple, shear and slow sliding (blur), release.

**Sensor variation and references**: each simulated sensor instance draws its marker layout
(spacing 25-35 px, dot size, darkness, missing markers; ``TextureGenConfig``); a fraction of the
frames is carried onto real no-contact backgrounds (``backgrounds``: the taxim package's
GelSight and GelSight Mini, or a folder; ``real``). Every frame is stored with its sensor's
no-contact reference (own camera noise, a small lighting drift), which the referenced model
reads it relative to.

**Storage**: HDF5, ``format`` attribute ``aerotact.texture-dataset/3``; per split a group with
``image`` (variable-length uint8: the encoded JPEG or PNG of the RGB frame), ``reference``
(the same for its no-contact reference), ``label`` (int8,
index in ``classes``, or -1 for an indenter press) and the per-frame metadata listed in :data:`META_FIELDS`; file attributes
``classes`` (JSON), ``frame_shape`` and ``meta`` (JSON: generator config, seeds, package
version). The root and each split carry a ``sha256`` attribute (``datasets.storage``) over
their attributes and arrays (every encoded frame, the labels, the metadata), verified when the
split is loaded.

**Real data** (:func:`load_image_folder`): ``root/<class>/*.png|jpg`` (one folder per class
name of ``TEXTURE_CLASSES``), or ``root/{train,val,test}/<class>/...``.

Modules: ``config`` (the rig's settings, frame kinds, metadata columns), ``rig`` (sensors,
panel tiles and one simulated frame), ``generate`` (splits and datasets), ``sequences``,
``dataset`` (the split and dataset classes and their HDF5 file), ``folder`` (real frames),
``frames`` (codec and camera effects).
"""

from aerotact.datasets.texture.config import (
    META_FIELDS,
    NONE_FORCE_N,
    FrameKind,
    TextureGenConfig,
)
from aerotact.datasets.texture.dataset import (
    DATASET_FORMAT,
    SPLITS,
    TextureDataset,
    TextureSplit,
    load_dataset,
    save_dataset,
)
from aerotact.datasets.texture.folder import load_image_folder, load_texture_data
from aerotact.datasets.texture.frames import decode_frame, encode_frame, motion_blur
from aerotact.datasets.texture.generate import generate_dataset, generate_split
from aerotact.datasets.texture.real import TAXIM_SENSORS, RealPresses, load_backgrounds, taxim_presses
from aerotact.datasets.texture.sequences import ContactSequence, generate_sequences

__all__ = [
    "DATASET_FORMAT",
    "TAXIM_SENSORS",
    "RealPresses",
    "load_backgrounds",
    "taxim_presses",
    "META_FIELDS",
    "NONE_FORCE_N",
    "SPLITS",
    "ContactSequence",
    "FrameKind",
    "TextureDataset",
    "TextureGenConfig",
    "TextureSplit",
    "decode_frame",
    "encode_frame",
    "generate_dataset",
    "generate_sequences",
    "generate_split",
    "load_dataset",
    "load_image_folder",
    "load_texture_data",
    "motion_blur",
    "save_dataset",
]
