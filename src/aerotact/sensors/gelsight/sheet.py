"""Contact sheet: a labelled grid of simulated frames for looking at the renderer.

Rows: the reference frame, then every texture; columns: normal forces with and without
shear. Used during development and in docs; not in the simulation loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from aerotact.sensors.gelsight.contact import GelContact
from aerotact.sensors.gelsight.sensor import GelSightModel
from aerotact.sensors.gelsight.textures import TEXTURE_NAMES, make_texture, sample_patch

__all__ = ["contact_sheet"]


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def contact_sheet(
    model: GelSightModel | None = None,
    textures: Sequence[str] | None = None,
    forces_n: Sequence[float] = (2.0, 5.0, 10.0),
    shear_fraction: float = 0.5,
    seed: int = 0,
    path: str | Path | None = None,
) -> np.ndarray:
    """Render a labelled grid of frames.

    Parameters
    ----------
    model : GelSightModel, optional
        The sensor (default: ``GelSightModel(seed=seed)``).
    textures : sequence of str, optional
        Texture names (default: all but ``none``, which is the reference frame row).
    forces_n : sequence of float
        Normal forces of the columns, N; each is rendered without shear and with a shear of
        ``shear_fraction * force`` along +x (plus a small twist).
    shear_fraction : float
        Shear as a fraction of the normal force (friction coefficient 1: < 1 is stick).
    seed : int
        Seed for the wall panels and the camera noise.
    path : str or Path, optional
        If given, the sheet is written there (PNG).

    Returns
    -------
    ndarray, (rows * H, cols * W, 3) uint8, RGB
    """
    model = model if model is not None else GelSightModel(seed=seed)
    cfg = model.config
    names = [n for n in TEXTURE_NAMES if n != "none"] if textures is None else list(textures)
    rng = np.random.default_rng(seed)
    h, w = cfg.shape
    n_cols = 2 * len(forces_n)
    rows = []
    ref = _label(model.reference_frame(rng), "reference (no contact)")
    blank = np.full_like(ref, 255)
    rows.append(np.concatenate([ref] + [blank] * (n_cols - 1), axis=1))
    for name in names:
        panel = make_texture(name, rng, 40.0, cfg.pixel_pitch_mm)
        patch = sample_patch(panel, cfg.pixel_pitch_mm, (20.0, 20.0), 0.3, cfg.shape, cfg.pixel_pitch_mm)
        tiles = []
        for force in forces_n:
            for sheared in (False, True):
                q = shear_fraction * force if sheared else 0.0
                contact = GelContact(
                    normal_force_n=force,
                    shear_force_n=(q, 0.0),
                    torque_nm=0.002 * force if sheared else 0.0,
                    texture_mm=patch,
                )
                img, _ = model.frame(contact, rng)
                tiles.append(_label(img, f"{name} {force:g} N" + (f" +{q:g} N shear" if sheared else "")))
        rows.append(np.concatenate(tiles, axis=1))
    sheet = np.concatenate(rows, axis=0)
    if path is not None:
        cv2.imwrite(str(path), sheet[..., ::-1])
    return sheet
