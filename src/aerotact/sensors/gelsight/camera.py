"""``GelSightCamera``: the simulated GelSight as a sensor of the closed loop.

It samples at the camera rate (30 Hz), declares its latency (about one frame) and its noise,
and turns the physics' tip contact into a ``TactileFrame``:

    TipContact (force in E, point, torsion) + SurfacePoint (texture, panel coordinates)
      -> GelContact in the sensor frame S (x right, y down the image, z = z_E into the wall)
      -> GelSightModel.frame -> RGB image (+ exposure blur under sliding, dropped frames)

The image is what perception sees; ``TactileTruth`` (force, texture, true marker positions)
rides along for evaluation only. The no-contact reference frame is taken at start, as on
the real vehicle before take-off. No simulator object enters this module: the loop passes
messages (``TipContact``, ``SurfacePoint``, poses, velocities).
"""

from __future__ import annotations

import collections
import functools
import math

import cv2
import numpy as np
from pydantic import Field

from aerotact.clock import Clock
from aerotact.configbase import BlockConfig
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact
from aerotact.sensors.gelsight.sensor import GelSightModel
from aerotact.sensors.gelsight.textures import TexturePatch, make_texture
from aerotact.types import TEXTURE_CLASSES, TactileFrame, TactileTruth, TipContact
from aerotact.vehicle.params import R_E_S

__all__ = ["TactileCameraConfig", "GelSightCamera", "TILE_MM"]

# Side of the periodic texture tile generated for each panel [mm] (textures are tileable).
TILE_MM = 40.0


@functools.lru_cache(maxsize=32)
def _texture_tile(texture: str, seed: int, pitch_mm: float) -> np.ndarray:
    """The periodic texture tile of one camera seed, shared by every camera of the process
    (read-only): a tile takes ~0.1 s to make, and a batch of flights meets the same ones."""
    rng = np.random.default_rng([seed, TEXTURE_CLASSES.index(texture)])
    tile = make_texture(texture, rng, size_mm=TILE_MM, pitch_mm=pitch_mm)
    tile.setflags(write=False)
    return tile


class TactileCameraConfig(BlockConfig):
    """Camera behaviour in the loop (the optics and gel are ``GelSightConfig``)."""

    exposure_s: float = Field(
        0.008, ge=0, le=0.033, description="Exposure time: sliding blurs the image over it."
    )
    drop_probability: float = Field(
        0.005, ge=0, lt=1, description="Chance that a frame is lost (USB cameras drop a few per 1000)."
    )
    seed_offset: int = Field(17, description="Decorrelates the camera's noise from other sensors.")
    force_offset_n: float = Field(
        0.0, description="A worn or preloaded gel [N]: in contact, frames show the press of the true normal "
        "force plus this (a tactile force estimate calibrated on a fresh gel then reads about this much more "
        "push); out of contact the gel is untouched as always. 0: a sensor like the calibration rig's.")


class GelSightCamera:
    """Simulated GelSight camera.

    Parameters
    ----------
    gel : GelSightConfig
    camera : TactileCameraConfig
    clock : Clock
        The frame rate must divide the physics rate and the latency be whole ticks.
    seed : int
        Fixes the sensor's pattern (markers, background) and its noise stream.
    renderer : str
        ``"fast"`` or ``"taxim"``.
    """

    def __init__(
        self,
        gel: GelSightConfig | None = None,
        camera: TactileCameraConfig | None = None,
        clock: Clock | None = None,
        seed: int = 0,
        renderer: str = "fast",
    ):
        self.gel = gel or GelSightConfig()
        self.camera = camera or TactileCameraConfig()
        clock = clock or Clock(1200)
        rate = self.gel.frame_rate_hz
        if abs(rate - round(rate)) > 1e-9:
            raise ValueError(f"frame_rate_hz={rate} must be a whole number of Hz")
        self.divisor = clock.divisor(int(round(rate)), "tactile camera")
        self.latency_s = clock.ticks(self.gel.latency_s, "gelsight.latency_s") * clock.dt
        self.model = GelSightModel(self.gel, seed=seed, renderer=renderer)
        self._rng = np.random.default_rng([seed, self.camera.seed_offset])
        self._tiles: dict[str, np.ndarray] = {}
        self._tile_seed = seed
        self._queue: collections.deque[tuple[TactileFrame, TactileTruth]] = collections.deque()
        self._index = 0
        self.dropped = 0
        self.reference = self.model.reference_frame(self._rng)
        self.reference_marker_px = self.model.markers.reference_px.copy()

    # ------------------------------------------------------------------ contact mapping

    def _tile(self, texture: str) -> np.ndarray:
        tile = self._tiles.get(texture)
        if tile is None:
            tile = _texture_tile(texture, self._tile_seed, self.gel.pixel_pitch_mm)
            self._tiles[texture] = tile
        return tile

    def gel_contact(
        self,
        contact: TipContact,
        texture: str,
        panel_local_m: np.ndarray,
        R_W_E: np.ndarray,
        R_world_wall: np.ndarray,
        tip_W: np.ndarray,
    ) -> tuple[GelContact, bool]:
        """The contact in the sensor frame, with the texture under the view.

        Parameters
        ----------
        contact : TipContact
        texture : str
            Texture at the contact point.
        panel_local_m : (2,) ndarray
            Contact point on its panel (face axes u, v from the panel centre) [m].
        R_W_E : (3, 3) ndarray
            End-effector attitude in the world.
        R_world_wall : (3, 3) ndarray
            Wall frame (x along the face, y up, z into the wall).
        tip_W : (3,) ndarray
            Pad apex (the view centre) in the world [m].

        Returns
        -------
        GelContact
            The press the frame shows: the true normal force plus ``force_offset_n`` (a worn
            gel), within the model's range.
        saturated : bool
            Whether the true normal force was beyond the model's range (then limited).
        normal_force_n : float
            The true normal force [N], limited to the model's range like the frame's.
        """
        R_W_S = R_W_E @ R_E_S
        F_S = R_E_S @ contact.force_E  # R_S_E = R_E_S (diagonal, its own inverse)
        fn = max(0.0, -float(F_S[2]))
        saturated = fn > self.gel.max_force_n
        if saturated:
            fn = self.gel.max_force_n
        shown = fn
        if fn > 0 and self.camera.force_offset_n:
            shown = min(max(0.0, fn + self.camera.force_offset_n), self.gel.max_force_n)
        # Torque about z_S from the torsion about the contact normal (wall -> pad, ~ -z_S).
        tz = float(contact.torsion_nm) * float(contact.normal @ R_W_S[:, 2])
        off_S = R_W_S.T @ (contact.point - tip_W)
        centre_mm = (float(off_S[0] * 1e3), float(off_S[1] * 1e3))
        tex = None
        if texture != "none":
            # Panel image axes: x_p = -x_wall (right as seen facing the wall), y_p = -y_wall
            # (down), so that (x_p, y_p, z_wall) is right-handed like S.
            x_p, y_p = -R_world_wall[:, 0], -R_world_wall[:, 1]
            sx = R_W_S[:, 0]
            rot = math.atan2(float(sx @ y_p), float(sx @ x_p))
            centre_panel_mm = (-1e3 * float(panel_local_m[0]), -1e3 * float(panel_local_m[1]))
            # sampled on demand: the mechanics read the contact's box of it only
            tex = TexturePatch(
                self._tile(texture),
                self.gel.pixel_pitch_mm,
                centre_panel_mm,
                rot,
                self.gel.shape,
                self.gel.pixel_pitch_mm,
            )
        gc = GelContact(
            normal_force_n=shown,
            shear_force_n=(float(F_S[0]), float(F_S[1])),
            torque_nm=tz,
            centre_mm=centre_mm,
            texture_mm=tex,
        )
        return gc, saturated, fn

    # ------------------------------------------------------------------ sampling

    def capture(
        self,
        t: float,
        contact: TipContact | None = None,
        texture: str = "none",
        panel_local_m: np.ndarray | None = None,
        R_W_E: np.ndarray | None = None,
        R_world_wall: np.ndarray | None = None,
        tip_W: np.ndarray | None = None,
        tip_velocity_W: np.ndarray | None = None,
    ) -> None:
        """Expose one frame at time ``t``; it becomes available after the latency (``poll``).

        With ``contact`` None (or ``texture`` "none") the gel is untouched. A dropped frame
        consumes its index and never arrives.
        """
        index = self._index
        self._index += 1
        if self.camera.drop_probability > 0 and self._rng.random() < self.camera.drop_probability:
            self.dropped += 1
            return
        saturated = False
        gc = None
        fn = 0.0
        if contact is not None and texture != "none":
            gc, saturated, fn = self.gel_contact(
                contact, texture, panel_local_m, R_W_E, R_world_wall, tip_W
            )
        in_contact = fn > 0
        shown = gc if in_contact and gc.normal_force_n > 0 else None
        image, truth = self.model.frame(shown, self._rng)
        if shown is not None and tip_velocity_W is not None and self.camera.exposure_s > 0:
            image = self._motion_blur(image, R_W_E @ R_E_S, tip_velocity_W)
        if in_contact:
            F_S = np.array([gc.shear_force_n[0], gc.shear_force_n[1], -fn])
        else:
            F_S = np.zeros(3)
        tex = texture if in_contact else "none"
        tt = TactileTruth(
            in_contact=in_contact,
            force_S=F_S,
            torque_nm=gc.torque_nm if in_contact else 0.0,
            texture=tex,
            texture_id=TEXTURE_CLASSES.index(tex),
            marker_px=truth.marker_px,
            force_saturated=saturated,
        )
        self._queue.append((TactileFrame(index, t, t + self.latency_s, image), tt))

    def _motion_blur(self, image: np.ndarray, R_W_S: np.ndarray, v_W: np.ndarray) -> np.ndarray:
        """Blur along the in-plane sliding direction over the exposure (a line kernel)."""
        v_S = R_W_S.T @ v_W
        length_px = math.hypot(v_S[0], v_S[1]) * self.camera.exposure_s * 1e3 / self.gel.pixel_pitch_mm
        if length_px < 0.5:
            return image
        n = int(math.ceil(length_px)) | 1
        k = np.zeros((n, n), np.float32)
        c = n // 2
        ang = math.atan2(v_S[1], v_S[0])
        for s in np.linspace(-length_px / 2, length_px / 2, 4 * n):
            k[int(round(c + s * math.sin(ang))), int(round(c + s * math.cos(ang)))] += 1.0
        k /= k.sum()
        return cv2.filter2D(image, -1, k, borderType=cv2.BORDER_REFLECT)

    def poll(self, t: float) -> list[tuple[TactileFrame, TactileTruth]]:
        """Frames that have arrived by time ``t``, oldest first, each with its ground truth
        (which the plant keeps: the stack gets the frame alone)."""
        out = []
        q = self._queue
        while q and q[0][0].t_available <= t + 1e-9:
            out.append(q.popleft())
        return out
