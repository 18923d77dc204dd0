"""Real GelSight frames and backgrounds: the two sensors whose calibration data the ``taxim``
package ships, and a folder of a user's own no-contact frames.

``taxim`` (MIT licence) ships, per sensor, ``calib/<sensor>/dataPack.npz``: ``f0`` (the
sensor's no-contact frame, 480 x 640 RGB) and ``imgs`` (ball presses, 24 for the GelSight Mini,
48 for the GelSight), with ``touch_center`` (u, v) and ``touch_radius`` [px]. Both are
markerless calibration gels. They are read with ``numpy.load(allow_pickle=False)`` and resized
(``INTER_AREA``) to the frame shape the texture model takes (240 x 320): the two real sensors
this project validates against (docs/texture.md, "Real sensors").

Background sources (``TextureGenConfig.backgrounds``): ``"taxim:gelsight_mini"``,
``"taxim:gelsight"``, or the path of a folder of PNG/JPEG no-contact frames of any sensor
(resized to the frame shape).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ["TAXIM_SENSORS", "RealPresses", "composite_on_background", "load_backgrounds", "taxim_presses"]

TAXIM_SENSORS = ("gelsight_mini", "gelsight")
_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp")


@dataclass(frozen=True)
class RealPresses:
    """One real sensor's no-contact frame and ball presses, at ``frame_shape``.

    Attributes
    ----------
    sensor : str
    background : (H, W, 3) uint8 RGB
        The no-contact frame (the reference).
    presses : (N, H, W, 3) uint8 RGB
    centre_px : (N, 2) float64
        Press centres (u, v) at ``frame_shape``, px.
    radius_px : (N,) float64
        Press radii at ``frame_shape``, px.
    """

    sensor: str
    background: np.ndarray
    presses: np.ndarray
    centre_px: np.ndarray
    radius_px: np.ndarray


def _taxim_root() -> Path:
    try:
        import taxim
    except ImportError:
        raise ValueError("the real GelSight frames come with the optional package taxim (`pip install "
                         "aerotact[taxim]`), which is not installed") from None
    return Path(taxim.__file__).parent / "calib"


def _resize(img: np.ndarray, frame_shape) -> np.ndarray:
    h, w = int(frame_shape[0]), int(frame_shape[1])
    if img.shape[:2] == (h, w):
        return img
    return cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)


def taxim_presses(sensor: str, frame_shape=(240, 320)) -> RealPresses:
    """The real frames of one of :data:`TAXIM_SENSORS` (see the module docstring).

    Raises
    ------
    ValueError
        An unknown sensor name, or taxim is not installed.
    """
    if sensor not in TAXIM_SENSORS:
        raise ValueError(f"unknown real sensor {sensor!r}; allowed: {list(TAXIM_SENSORS)}")
    with np.load(_taxim_root() / sensor / "dataPack.npz", allow_pickle=False) as d:
        f0, imgs = d["f0"], d["imgs"]
        centre, radius = d["touch_center"].astype(np.float64), d["touch_radius"].astype(np.float64)
    scale = frame_shape[1] / f0.shape[1]
    presses = np.stack([_resize(f, frame_shape) for f in imgs])
    return RealPresses(sensor, _resize(f0, frame_shape), presses, centre * scale, radius * scale)


def load_backgrounds(sources, frame_shape=(240, 320)) -> list[tuple[str, np.ndarray]]:
    """Background sources -> ``[(name, (H, W, 3) uint8 RGB), ...]``.

    Raises
    ------
    ValueError
        An unknown ``taxim:`` sensor, a path that is not a folder, a folder without images,
        an unreadable or grey image.
    """
    out = []
    for src in sources:
        src = str(src)
        if src.startswith("taxim:"):
            out.append((src, taxim_presses(src[len("taxim:"):], frame_shape).background))
            continue
        root = Path(src)
        if not root.is_dir():
            raise ValueError(f"background source {src!r} is neither 'taxim:<sensor>' ({list(TAXIM_SENSORS)}) nor a "
                             "folder of no-contact frames")
        files = sorted(p for p in root.iterdir() if p.suffix.lower() in _IMAGE_EXT)
        if not files:
            raise ValueError(f"background folder {src!r} holds no images ({', '.join(_IMAGE_EXT)})")
        for p in files:
            img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
            if img is None:
                raise ValueError(f"could not read background image {str(p)!r}")
            if img.ndim != 3 or img.shape[2] != 3:
                raise ValueError(f"background image {str(p)!r} is not RGB (shape {img.shape}); GelSight frames are "
                                 "colour")
            out.append((str(p), _resize(cv2.cvtColor(img, cv2.COLOR_BGR2RGB), frame_shape)))
    return out


def composite_on_background(frame: np.ndarray, reference: np.ndarray, clean_reference: np.ndarray,
                            background: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Carry a simulated frame and its reference onto another sensor's background.

    The contact's relative change ``frame / clean_reference`` is laid on ``background`` (flipped
    and its colour channels permuted at random, so one real background stands for several
    lightings): ``frame' = B frame / R0``, ``reference' = B reference / R0``. Markers that do
    not move cancel; markers the contact moves leave their motion, as on a real marked gel.

    Parameters
    ----------
    frame, reference : (H, W, 3) uint8
        The simulated frame and its (noisy) no-contact reference.
    clean_reference : (H, W, 3) uint8
        The sensor's noise-free no-contact frame ``R0``.
    background : (H, W, 3) uint8
    rng : numpy.random.Generator

    Returns
    -------
    frame, reference : (H, W, 3) uint8
    """
    b = background
    if rng.random() < 0.5:
        b = b[:, ::-1]
    if rng.random() < 0.5:
        b = b[::-1]
    b = b[..., rng.permutation(3)].astype(np.float32)
    r0 = clean_reference.astype(np.float32) + 1.0

    def carry(x: np.ndarray) -> np.ndarray:
        return np.clip(np.rint(b * (x.astype(np.float32) + 1.0) / r0), 0, 255).astype(np.uint8)

    return carry(frame), carry(reference)
