"""Contact -> gel: deformation, pressure and in-plane displacement of the gel surface.

In:  :class:`GelContact` (forces in the sensor frame S, contact centre in the view, the
     local wall texture under the view or None for a flat wall).
Out: :class:`GelState` (height map of the gel deformation, pressure map, contact mask and a
     callable in-plane displacement field, all in the sensor view).

Frames and signs (see ``config.py``): S has x right and y down the image, z out of the gel
towards the object. The forces are those the object applies to the gel surface:
``normal_force_n`` >= 0 presses the gel (along -z), ``shear_force_n`` = (fx, fy) is the
tangential traction resultant (the gel surface is dragged along it), ``torque_nm`` is
about +z (a positive torque turns the gel surface from +x towards +y, i.e. clockwise on
screen).

Models, and why
---------------
All closed-form contact mechanics of a sphere on a flat (Johnson, *Contact Mechanics*,
1985, ch. 3-7), evaluated directly at any point: cheap (markers are evaluated, not a
mesh), smooth, with the right scaling laws, and each amplitude tied to one named,
calibrated parameter in :class:`GelSightConfig`.

* Normal: the indentation is ``d = (F/k)^(2/3)`` -- the stiffness model of the config,
  the same one the world physics is calibrated to. Contact radius ``a = sqrt(R d)`` and
  pressure ``p(r) = p0 sqrt(1 - r^2/a^2)``, ``p0 = 3F / (2 pi a^2)`` (Hertz). The gel
  surface deformation (towards the camera) is the Hertz profile: ``d - r^2/(2R)`` inside,
  the Hertz exterior solution outside, damped by ``exp(-((r - a)/l)^2)`` because a thin
  layer bonded to a rigid window confines deformation to about its thickness ``l`` (the
  Gaussian form keeps the slope continuous at the contact edge: no artificial ring).
* Texture: inside the contact the gel conforms to the wall relief t. It touches the
  peaks and fills the valleys only as far as the local pressure allows: it reaches the
  level ``L = t_max - (p / p_full) span`` and bridges what lies below, so its profile is
  ``max(t, L)``, with ``p_full = E* s / 2`` (Johnson's full-contact pressure of a
  sinusoidal surface, ``pi E* Delta / lambda``, written with the slope amplitude s of
  the relief). The imprint is added about its expected value, so the mean deformation
  stays the Hertz one (no artificial step at the contact edge). Where the gel reaches
  the wall it carries the pressure.
* Press -> radial marker motion: the Boussinesq radial surface displacement of a Hertz
  pressure, ``u_r ~ (1+nu)/(3E) p0 a^2/r [1 - (1 - r^2/a^2)^(3/2)]``, whose factor
  ``(1 - 2 nu)`` (inward, and ~0 for nu = 0.49) is replaced by a calibrated *outward*
  factor: in a real GelSight the incompressible thin layer is squeezed out of the contact
  and markers spread (FOTS and Taxim calibrate this from data for the same reason).
* Shear -> translation with stick/slip: Mindlin-Cattaneo partial slip. The traction is a
  difference of two Hertz-shaped tractions (radius a and stick radius
  ``c = a (1 - Q/(mu P))^(1/3)``); inside the contact each has the closed-form Cerruti
  displacement (Johnson eq. 3.91), so the stick zone translates rigidly by
  ``delta = 3 mu P (2 - nu) / (16 G a) [1 - (1 - Q/(mu P))^(2/3)]`` and the motion
  saturates at gross slip (Q >= mu P). Outside each disc the displacement decays as the
  Cerruti far field ``~1/r`` (continuous at the edge), times the thin-layer damping.
* Twist -> rotation: Lubkin's stuck-disc torsion, ``beta = 3 T / (16 G a^3)``, smoothly
  saturating at the gross-slip torque ``T_max = 3 pi mu P a / 16`` (a Cattaneo-like
  2/3-power law standing in for Deresiewicz's partial-slip solution). Rigid rotation inside
  the contact, ``beta a^3 / r^2`` outside (half-space), times the thin-layer damping.

The stuck gel carries the contact along: the texture imprint is shifted by the stick
translation and turned by the twist, so texture and markers move together.

Shear and twist use ``G_t = tangential_stiffening * G``: the thin bonded layer is stiffer
than a half-space (calibrated so a 15 N press at the slip limit moves central markers by
~1 spacing). Shear and twist slip are treated independently (no combined slip surface).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from aerotact.sensors.gelsight import kernels
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.textures import TexturePatch

__all__ = ["GelContact", "GelDisplacement", "GelState", "GelContactModel"]


def _finite(name: str, value: object) -> None:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={value!r} must be finite (no NaN or inf)")


@dataclass(frozen=True, eq=False)
class GelContact:
    """What the object does to the gel in one frame (sensor frame S).

    Attributes
    ----------
    normal_force_n : float
        Normal (compressive) force of the object on the gel, N, >= 0.
    shear_force_n : (float, float)
        Tangential force (fx, fy) of the object on the gel surface, N, frame S (x right,
        y down the image).
    torque_nm : float
        Torque about the sensor z axis (out of the gel, into the object), N m.
    centre_mm : (float, float)
        Point of first contact on the gel, mm from the view centre, frame S.
    texture_mm : ndarray (H, W) float32 or float64, TexturePatch, or None
        Wall relief under the view (mm, raised features positive, e.g. from
        :func:`textures.sample_patch`) at the sensor's pixel pitch, or the
        :class:`textures.TexturePatch` that samples it on demand (only the contact's box is
        read); None: a flat wall.
    tilt_rad : (float, float)
        Tilt of the wall normal from the sensor z axis in the x-z and y-z planes, rad. A
        tilted flat touches the dome off-centre: the contact centre moves by R tan(tilt).
    """

    normal_force_n: float
    shear_force_n: tuple[float, float] = (0.0, 0.0)
    torque_nm: float = 0.0
    centre_mm: tuple[float, float] = (0.0, 0.0)
    texture_mm: np.ndarray | None = None
    tilt_rad: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        _finite("normal_force_n", self.normal_force_n)
        if float(self.normal_force_n) < 0.0:
            raise ValueError(f"normal_force_n={self.normal_force_n!r} must be >= 0 N (compression only)")
        for name in ("shear_force_n", "centre_mm", "tilt_rad"):
            value = getattr(self, name)
            if np.shape(value) != (2,):
                raise ValueError(f"{name}={value!r} must be a pair (x, y)")
            _finite(name, value)
        _finite("torque_nm", self.torque_nm)
        if np.any(np.abs(np.asarray(self.tilt_rad, dtype=float)) >= np.pi / 3):
            raise ValueError(f"tilt_rad={self.tilt_rad!r} must be within (-pi/3, pi/3) rad")
        if self.texture_mm is not None and not isinstance(self.texture_mm, TexturePatch):
            t = self.texture_mm
            if not isinstance(t, np.ndarray) or t.ndim != 2 or t.dtype not in (np.float32, np.float64):
                raise ValueError(
                    "texture_mm must be a 2-D float32/float64 ndarray (H, W) in mm or None, got "
                    f"{type(t).__name__} shape {np.shape(t)} dtype {getattr(t, 'dtype', None)}"
                )
            if not np.all(np.isfinite(t)):
                raise ValueError("texture_mm contains NaN or inf; heights must be finite mm")


@dataclass(frozen=True)
class GelDisplacement:
    """In-plane displacement field of the gel surface (closed form, evaluated on demand).

    Call it with points in the sensor frame (mm from the view centre) to get their
    displacement in mm. All lengths stored in m, moduli in Pa.
    """

    centre_m: tuple[float, float] = (0.0, 0.0)
    a_m: float = 0.0  # contact radius
    c_m: float = 0.0  # stick radius (0: gross slip)
    p0_pa: float = 0.0  # Hertz peak pressure
    shear_dir: tuple[float, float] = (1.0, 0.0)  # unit vector along the shear
    q0_pa: float = 0.0  # amplitude of the full-slip (Hertz-shaped) traction, mu p0
    twist_rad: float = 0.0  # rigid rotation of the contact about +z
    radial_gain: float = 0.0  # outward factor * (1 + nu) / (3 E), 1/Pa
    shear_modulus_pa: float = 1.0  # G_t (stiffened)
    poisson_ratio: float = 0.49
    decay_m: float = 3e-3

    def __call__(self, points_mm: np.ndarray) -> np.ndarray:
        """Displacement at points.

        Parameters
        ----------
        points_mm : ndarray, (N, 2)
            Reference (undeformed) points (x, y) in the sensor frame, mm from the view centre.

        Returns
        -------
        ndarray, (N, 2) float64
            Displacement (ux, uy) of the gel surface at those points, mm, frame S.

        Point by point in one compiled call where numba loads (``kernels.gel_displacement``:
        libm's exp and pow, the dot products in index order; :meth:`numpy_call`, the NumPy
        passes, to the rounding level).
        """
        if not kernels.AVAILABLE:
            return self.numpy_call(points_mm)
        pts = np.ascontiguousarray(points_mm, dtype=float).reshape(-1, 2)
        out = np.zeros_like(pts)
        a = self.a_m
        if a <= 0.0:
            return out
        nu, G, q0, c = self.poisson_ratio, self.shear_modulus_pa, self.q0_pa, self.c_m
        shear = q0 > 0.0
        # the scalar factors as numpy_call forms them (Python floats, its order)
        k_a = np.pi * q0 / (32.0 * G * a)
        q0_c = q0 * c / a if c > 0.0 else 0.0
        k_c = np.pi * q0_c / (32.0 * G * c) if c > 0.0 else 0.0
        ex0, ex1 = (float(v) for v in self.shear_dir)
        kernels.gel_displacement(pts, out, float(self.centre_m[0]), float(self.centre_m[1]), a, a * a, a**3, c,
                                 self.decay_m, self.radial_gain * self.p0_pa, ex0, ex1, shear,
                                 k_a, 4.0 * (2.0 - nu) * a**2, k_a * 2.0 * nu,
                                 k_c, 4.0 * (2.0 - nu) * c**2, k_c * 2.0 * nu, 4.0 - 3.0 * nu, 4.0 - nu,
                                 float(self.twist_rad))
        return out

    def numpy_call(self, points_mm: np.ndarray) -> np.ndarray:
        """:meth:`__call__` by NumPy passes (the reference of the compiled call)."""
        pts = np.asarray(points_mm, dtype=float).reshape(-1, 2) * 1e-3
        out = np.zeros_like(pts)
        a = self.a_m
        if a <= 0.0:
            return out
        rel = pts - np.asarray(self.centre_m)
        r = np.hypot(rel[:, 0], rel[:, 1])
        r_safe = np.maximum(r, 1e-12)
        rhat = rel / r_safe[:, None]
        outside = r > a
        damp = np.where(outside, np.exp(-(((r - a) / self.decay_m) ** 2)), 1.0)

        # (a) press: outward radial spread (Boussinesq radial form, calibrated sign/size).
        rho = np.minimum(r / a, 1.0)
        shape_in = a * (1.0 - (1.0 - rho**2) ** 1.5) / np.maximum(rho, 1e-12)
        shape = np.where(outside, a * a / r_safe, shape_in)
        u_r = self.radial_gain * self.p0_pa * shape * damp
        out += u_r[:, None] * rhat

        # (b) shear: Cattaneo = Cerruti(a, q0) - Cerruti(c, q0 c / a), in the shear frame.
        if self.q0_pa > 0.0:
            ex = np.asarray(self.shear_dir)
            ey = np.array([-ex[1], ex[0]])
            x = rel @ ex
            y = rel @ ey
            ux, uy = self._cerruti(x, y, r_safe, a, self.q0_pa)
            if self.c_m > 0.0:
                vx, vy = self._cerruti(x, y, r_safe, self.c_m, self.q0_pa * self.c_m / a)
                ux, uy = ux - vx, uy - vy
            ux, uy = ux * damp, uy * damp
            out += ux[:, None] * ex + uy[:, None] * ey

        # (c) twist: rigid rotation inside (Lubkin stick), beta a^3 / r^2 outside.
        if self.twist_rad != 0.0:
            u_t = self.twist_rad * np.where(outside, a**3 / r_safe**2, r) * damp
            out += u_t[:, None] * np.stack([-rhat[:, 1], rhat[:, 0]], axis=1)
        return out * 1e3

    def at_centre_mm(self) -> tuple[float, float]:
        """Displacement (ux, uy) of the contact centre itself, mm, frame S: ``self(centre)``
        bit for bit, in scalar arithmetic (about 1 us instead of ~100 us of NumPy calls).

        At r = 0 the radial spread and the twist vanish (their terms are 0 there, added to
        the sum as exact zeros), the damping is 1, and each Cerruti term is its centre value
        ``pi q0 / (32 G radius) 4 (2 - nu) radius^2`` (x = y = 0, scale 1): the same IEEE
        operations on the same doubles as :meth:`__call__`, so the same bits (up to the sign
        of a zero)."""
        if self.a_m <= 0.0 or not self.q0_pa > 0.0:
            return 0.0, 0.0
        ux = self._cerruti_centre(self.a_m, self.q0_pa)
        if self.c_m > 0.0:
            ux = ux - self._cerruti_centre(self.c_m, self.q0_pa * self.c_m / self.a_m)
        ex = self.shear_dir
        return float(ux * ex[0]) * 1e3, float(ux * ex[1]) * 1e3

    def _cerruti_centre(self, radius: float, q0: float) -> float:
        """``_cerruti``'s u_x at x = y = 0 (u_y is 0 there), with its operations in its order."""
        nu = self.poisson_ratio
        k = np.pi * q0 / (32.0 * self.shear_modulus_pa * radius)
        return k * (4.0 * (2.0 - nu) * radius**2)

    def _cerruti(
        self, x: np.ndarray, y: np.ndarray, r: np.ndarray, radius: float, q0: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Surface displacement of a Hertz-shaped tangential traction q0 sqrt(1 - r^2/radius^2).

        Inside (Johnson eq. 3.91): u_x = pi q0 / (32 G radius) [4 (2 - nu) radius^2
        - (4 - 3 nu) x^2 - (4 - nu) y^2], u_y = pi q0 / (32 G radius) 2 nu x y. Outside:
        the edge value along the same direction times radius / r (Cerruti far field).
        """
        nu = self.poisson_ratio
        k = np.pi * q0 / (32.0 * self.shear_modulus_pa * radius)
        scale = np.minimum(1.0, radius / r)  # project outside points onto the edge
        xs, ys = x * scale, y * scale
        ux = k * (4.0 * (2.0 - nu) * radius**2 - (4.0 - 3.0 * nu) * xs**2 - (4.0 - nu) * ys**2)
        uy = k * 2.0 * nu * xs * ys
        return ux * scale, uy * scale


@dataclass(frozen=True, eq=False)
class GelState:
    """Deformed state of the gel in the sensor view.

    Attributes
    ----------
    height_mm : ndarray, (H, W) float32
        Deformation of the gel surface towards the camera (along -z), mm, >= 0; zero
        without contact. The undeformed dome itself is not included.
    pressure_pa : ndarray, (H, W) float32
        Contact pressure, Pa (sums to the normal force times the pixel area).
    contact_mask : ndarray, (H, W) bool
        Where the gel touches the object.
    displacement : GelDisplacement
        In-plane displacement field; ``displacement(points_mm) -> (N, 2) mm``.
    indentation_m : float
        Approach d of the object into the gel, m.
    contact_radius_mm : float
        Hertz contact radius a, mm.
    centre_mm : (float, float)
        Contact centre in the sensor frame, mm from the view centre.
    in_contact : bool
        True when the normal force is positive.
    normal_force_n, torque_nm : float
        The applied normal force (N) and torque about +z (N m).
    shear_force_n : (float, float)
        The applied tangential force, N, frame S.
    gross_slip : bool
        True when |shear| >= mu * normal: the gel slides and marker motion has saturated.
    stick_radius_mm : float
        Radius of the stick zone (Mindlin-Cattaneo), mm; 0 in gross slip.
    """

    height_mm: np.ndarray
    pressure_pa: np.ndarray
    contact_mask: np.ndarray
    displacement: GelDisplacement = field(default_factory=GelDisplacement)
    indentation_m: float = 0.0
    contact_radius_mm: float = 0.0
    centre_mm: tuple[float, float] = (0.0, 0.0)
    in_contact: bool = False
    normal_force_n: float = 0.0
    shear_force_n: tuple[float, float] = (0.0, 0.0)
    torque_nm: float = 0.0
    gross_slip: bool = False
    stick_radius_mm: float = 0.0


class GelContactModel:
    """Computes :class:`GelState` from :class:`GelContact` for one sensor configuration.

    Parameters
    ----------
    config : GelSightConfig
        Sensor parameters (geometry, gel mechanics, stiffness model).
    """

    def __init__(self, config: GelSightConfig) -> None:
        self.config = config
        h, w = config.shape
        p = config.pixel_pitch_mm
        # Pixel-centre coordinates in frame S, mm from the view centre, (H, W) each.
        self.x_mm = ((np.arange(w) - 0.5 * (w - 1)) * p).astype(np.float32)[None, :].repeat(h, 0)
        self.y_mm = ((np.arange(h) - 0.5 * (h - 1)) * p).astype(np.float32)[:, None].repeat(w, 1)
        self._zeros = np.zeros(config.shape, np.float32)
        # Height map by the compiled kernels when they load; False: the NumPy passes (the same
        # arrays; kept as the reference the equivalence tests compare with).
        self.fused = True
        self._no_contact = GelState(
            height_mm=self._zeros, pressure_pa=self._zeros, contact_mask=np.zeros(config.shape, bool)
        )

    def no_contact(self) -> GelState:
        """The undeformed gel (all fields zero)."""
        return self._no_contact

    def indentation_m(self, force_n: float) -> float:
        """The stiffness model's indentation for a normal force (see ``GelSightConfig``)."""
        return float(self.config.indentation_m(force_n))

    def compute(self, contact: GelContact | None) -> GelState:
        """Deform the gel.

        Parameters
        ----------
        contact : GelContact or None
            The contact of this frame; None or a zero normal force: no contact.

        Returns
        -------
        GelState

        Raises
        ------
        ValueError
            If the texture is not of the view's shape (H, W), or the force exceeds
            ``config.max_force_n``.
        """
        cfg = self.config
        if contact is None:
            return self._no_contact
        if contact.texture_mm is not None and contact.texture_mm.shape != cfg.shape:
            raise ValueError(
                f"texture_mm has shape {contact.texture_mm.shape}; the view needs {cfg.shape} (H, W) "
                f"at {cfg.pixel_pitch_mm} mm/px"
            )
        force = float(contact.normal_force_n)
        if force > cfg.max_force_n:
            raise ValueError(f"normal_force_n={force} exceeds max_force_n={cfg.max_force_n} N")
        if force <= 0.0:
            return self._no_contact

        R_m = cfg.gel_radius_mm * 1e-3
        d_m = self.indentation_m(force)
        # Hertz contact radius and peak pressure: a = sqrt(R d), p0 = 3 F / (2 pi a^2).
        a_m = float(np.sqrt(R_m * d_m))
        p0 = 3.0 * force / (2.0 * np.pi * a_m**2)
        centre_mm = (
            float(contact.centre_mm[0] + cfg.gel_radius_mm * np.tan(contact.tilt_rad[0])),
            float(contact.centre_mm[1] + cfg.gel_radius_mm * np.tan(contact.tilt_rad[1])),
        )

        disp, gross_slip, c_m = self._displacement(contact, centre_mm, force, a_m, p0)
        texture = contact.texture_mm
        if texture is not None:
            carry = disp.q0_pa > 0.0 or disp.twist_rad != 0.0
            if kernels.AVAILABLE and self.fused:
                # only the contact's box of the relief is read: sampled (and carried) there alone
                texture = _BoxTexture(self, texture, disp if carry else None, centre_mm)
            else:
                if isinstance(texture, TexturePatch):
                    texture = texture.full()
                if carry:
                    texture = self._carry_texture(texture, disp, centre_mm)
        height, pressure, mask = self._normal_fields(texture, force, centre_mm, d_m, a_m, p0)
        return GelState(
            height_mm=height,
            pressure_pa=pressure,
            contact_mask=mask,
            displacement=disp,
            indentation_m=d_m,
            contact_radius_mm=a_m * 1e3,
            centre_mm=centre_mm,
            in_contact=True,
            normal_force_n=force,
            shear_force_n=(float(contact.shear_force_n[0]), float(contact.shear_force_n[1])),
            torque_nm=float(contact.torque_nm),
            gross_slip=gross_slip,
            stick_radius_mm=c_m * 1e3,
        )

    # ---- normal: height, pressure, contact mask ------------------------------------------------
    def _carry_map(self, disp: GelDisplacement, centre_mm: tuple[float, float]) -> np.ndarray:
        """(2, 3) map of the carry, view pixel (u, v, 1) -> where that relief point moves to."""
        cfg = self.config
        p = cfg.pixel_pitch_mm
        h, w = cfg.shape
        delta_px = np.array(disp.at_centre_mm()) / p  # disp(centre), bit for bit
        c_px = np.array([centre_mm[0] / p + 0.5 * (w - 1), centre_mm[1] / p + 0.5 * (h - 1)])
        cb, sb = np.cos(disp.twist_rad), np.sin(disp.twist_rad)
        rot = np.array([[cb, -sb], [sb, cb]])
        return np.hstack([rot, (c_px + delta_px - rot @ c_px)[:, None]])

    def _carry_texture(
        self, texture_mm: np.ndarray, disp: GelDisplacement, centre_mm: tuple[float, float]
    ) -> np.ndarray:
        """Move the wall relief with the stuck gel: shift by the stick translation, turn by the twist.

        The caller places the wall relative to the rigid sensor body; the elastic shear and
        twist of the gel carry the contact (and so the imprint) along with the markers.
        """
        h, w = self.config.shape
        forward = self._carry_map(disp, centre_mm)
        return cv2.warpAffine(
            np.asarray(texture_mm, np.float32), forward, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
        )

    def _normal_fields(
        self,
        t: np.ndarray | _BoxTexture | None,
        force: float,
        centre_mm: tuple[float, float],
        d_m: float,
        a_m: float,
        p0: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height (mm), pressure (Pa) and contact mask, (H, W) each.

        The deformation reaches every pixel (the exterior Hertz solution is damped, never
        zero), so the height is computed on the whole view; everything else -- pressure,
        texture imprint, contact mask -- is zero outside the contact disc r < a and is
        computed on the disc's bounding box only (plus the imprint blur's reach), with the
        same float32 arithmetic element by element: the result is the full-frame one bit for
        bit (checked in the tests), at about half the cost. The compiled kernels do the same
        in a few passes (:meth:`_normal_fields_compiled`).
        """
        if kernels.AVAILABLE and self.fused:
            return self._normal_fields_compiled(t, force, centre_mm, d_m, a_m, p0)
        cfg = self.config
        R = cfg.gel_radius_mm
        a = a_m * 1e3
        d = d_m * 1e3
        ell = cfg.decay_length_mm
        # Hertz surface deformation: d - r^2/(2R) inside; (1/(pi R)) [(2a^2 - r^2) asin(a/r)
        # + a sqrt(r^2 - a^2)] outside, damped by exp(-((r - a)/l)^2) (thin bonded layer).
        r = np.hypot(self.x_mm - centre_mm[0], self.y_mm - centre_mm[1])
        inside_full = r < a
        r_out = np.maximum(r, a)
        w_out = ((2 * a * a - r_out**2) * np.arcsin(np.minimum(a / r_out, 1.0)) + a * np.sqrt(np.maximum(r_out**2 - a * a, 0.0))) / (np.pi * R)
        w_out *= np.exp(-(((r_out - a) / ell) ** 2))
        height = np.where(inside_full, d - r**2 / (2 * R), w_out).astype(np.float32)
        pressure = np.zeros(cfg.shape, np.float32)
        mask_full = np.zeros(cfg.shape, bool)
        box = self._contact_box(centre_mm, a, t is not None)
        if box is None:
            return height, pressure, mask_full
        r = r[box]
        inside = inside_full[box]
        # Hertz pressure p0 sqrt(1 - r^2/a^2) (zero outside the disc).
        p_hertz = p0 * np.sqrt(np.clip(1.0 - (r / a) ** 2, 0.0, None))
        mask = inside

        if t is not None and inside.any():
            t32 = t(box) if isinstance(t, _BoxTexture) else t[box].astype(np.float32)
            t_in = t32[inside]
            t_max = float(t_in.max())
            span = float(t_max - t_in.min())
            if span > 0.0:
                # Full-contact pressure p_full = E* s / 2 (s: 90th-percentile relief slope).
                p = cfg.pixel_pitch_mm
                gy, gx = np.gradient(t32, p)
                slopes = np.hypot(gx[inside], gy[inside])
                slope = float(np.percentile(slopes, 90.0))
                p_full = 0.5 * cfg.effective_modulus_pa * max(slope, 1e-6)
                # Keep the mean deformation the Hertz one: subtract E[max(t, L)] over the contact
                # relief distribution (tabulated in L), so the texture only adds local relief.
                table_l = np.linspace(t_max - span, t_max, 33, dtype=np.float32)
                table_mean = np.maximum(t_in[None, ::7], table_l[:, None]).mean(axis=1)
                # Lowest relief level the gel reaches: L = t_max - (p / p_full) span.
                level = t_max - np.clip(p_hertz / p_full, 0.0, 1.0).astype(np.float32) * span
                touched = np.maximum(t32, level)  # gel profile: the relief above L, bridged below
                imprint = touched - np.interp(level, table_l, table_mean).astype(np.float32)
                sigma_px = cfg.imprint_blur_mm / cfg.pixel_pitch_mm
                if sigma_px > 0.05:
                    # Blurred in place in a whole-view buffer, not as a crop: OpenCV's SIMD
                    # row/column passes round a pixel the same way only at the same image
                    # position (a crop moves pixels between vector lanes and the scalar tail,
                    # 1 ulp apart). Pixels outside the box stay zero; they are beyond the
                    # kernel's reach of every pixel of the disc, whose values alone are used.
                    buf = np.zeros(cfg.shape, np.float32)
                    buf[box] = imprint
                    imprint = cv2.GaussianBlur(buf, (0, 0), sigma_px)[box]
                hb = height[box]
                height[box] = np.where(inside, np.maximum(hb + imprint, 0.0), hb)
                mask = inside & (t32 >= level - 1e-4)
        mask_full[box] = mask
        p_box = np.where(mask, p_hertz, 0.0).astype(np.float32)
        # (the NumPy path sums the whole view, zeros included: the float32 sum of before the crop)
        pressure[box] = p_box
        total = float(pressure.sum()) * (cfg.pixel_pitch_mm * 1e-3) ** 2
        if total > 0.0:
            # Load balance: the pressure carried where the gel touches sums to the force.
            pressure *= force / total
        return height, pressure, mask_full

    def _normal_fields_compiled(
        self,
        t: np.ndarray | _BoxTexture | None,
        force: float,
        centre_mm: tuple[float, float],
        d_m: float,
        a_m: float,
        p0: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_normal_fields` by the compiled kernels: the height map in one pass
        (``kernels.hertz_height``, its own arcsin and exp: to the rounding level), then on the
        contact box the disc and its pressure, the relief under it, its slope percentile and
        mean table, the imprint, and the mask, pressure and imprinted height, each pass bit for
        bit with the NumPy steps of :meth:`_normal_fields` it replaces (their casts, NumPy's
        pairwise sums, its percentile's lerp); the imprint blurred as a crop and the pressure
        summed over the box (both to the rounding level)."""
        cfg = self.config
        f = np.float32
        a = a_m * 1e3
        r, height = self._hertz_height_fused(centre_mm, a, d_m * 1e3, cfg.gel_radius_mm, cfg.decay_length_mm)
        pressure = np.zeros(cfg.shape, np.float32)
        mask_full = np.zeros(cfg.shape, bool)
        box = self._contact_box(centre_mm, a, t is not None)
        if box is None:
            return height, pressure, mask_full
        r0, c0 = box[0].start, box[1].start
        inside, p_hertz = kernels.disc_box(r, r0, box[0].stop, c0, box[1].stop, f(a), f(p0))
        textured = False
        t32 = level = imprint = p_hertz  # (placeholders of the kernel's signature where untextured)
        if t is not None:
            t32 = t(box) if isinstance(t, _BoxTexture) else np.ascontiguousarray(t[box], dtype=np.float32)
            p = cfg.pixel_pitch_mm
            if min(t32.shape) >= 2:
                t_in, slopes, t_hi, t_lo = kernels.relief_inside(t32, inside, f(p), f(2.0 * p))
            else:
                t_in, slopes = t32[inside], None
                t_hi, t_lo = (t_in.max(), t_in.min()) if t_in.size else (0.0, 0.0)
            if t_in.size:
                t_max = float(t_hi)
                span = float(f(t_hi) - f(t_lo))  # t_max - t_in.min(): float32 (a Python float meets a float32)
                if span > 0.0 and slopes is None:  # (np.gradient refuses a box one pixel thin, as before)
                    gy, gx = np.gradient(t32, p)
                    slopes = np.hypot(gx[inside], gy[inside])
                if span > 0.0:
                    # Full-contact pressure p_full = E* s / 2 (s: 90th-percentile relief slope).
                    p_full = 0.5 * cfg.effective_modulus_pa * max(_percentile(slopes, 90.0), 1e-6)
                    # the mean table E[max(t, L)] and the imprint, as in _normal_fields
                    table_l, table_mean = kernels.relief_table(t_in, t_max - span, t_max)
                    level, imprint = kernels.relief_imprint(t32, p_hertz, f(p_full), f(t_max), f(span),
                                                            table_l, table_mean)
                    sigma_px = cfg.imprint_blur_mm / cfg.pixel_pitch_mm
                    if sigma_px > 0.05:
                        # Blurred as a crop: only the disc's pixels are used, and the box holds
                        # the blur's reach around the disc, so the blur of a disc pixel reads the
                        # box's mirrored border (REFLECT_101) only where the box is the view's
                        # edge, as the whole-view blur does there. The same sums as that blur,
                        # rounded at other SIMD lanes (1 ulp apart).
                        imprint = cv2.GaussianBlur(imprint, (0, 0), sigma_px, borderType=cv2.BORDER_REFLECT_101)
                    textured = True
        mask, p_box, total32 = kernels.contact_fields(height, r0, c0, inside, p_hertz, t32, level, imprint, textured)
        mask_full[box] = mask
        # (the box alone summed, in NumPy's order: the whole view's sum to the rounding level)
        total = float(total32) * (cfg.pixel_pitch_mm * 1e-3) ** 2
        if total > 0.0:
            # Load balance: the pressure carried where the gel touches sums to the force.
            p_box *= np.float32(force / total)
        pressure[box] = p_box
        return height, pressure, mask_full

    def _hertz_height_fused(
        self, centre_mm: tuple[float, float], a: float, d: float, R: float, ell: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The radius map and the height map of :meth:`_normal_fields` in one compiled pass
        (``kernels.hertz_height``: its own arcsin and exp, so equal to the NumPy passes to the
        rounding level)."""
        return kernels.hertz_height(self.x_mm, self.y_mm, centre_mm[0], centre_mm[1], a, d, R, ell)

    def _contact_box(
        self, centre_mm: tuple[float, float], a_mm: float, textured: bool
    ) -> tuple[slice, slice] | None:
        """Pixel box (rows, cols) holding every pixel with r < a, grown by the reach of the
        imprint blur (and one pixel for the relief gradient) on a textured wall; None when
        the disc misses the view."""
        cfg = self.config
        h, w = cfg.shape
        p = cfg.pixel_pitch_mm
        margin = 2  # rounding of the disc edge
        if textured:
            sigma_px = cfg.imprint_blur_mm / p
            # OpenCV's float kernel reaches round(4 sigma) px (ksize = round(8 sigma + 1) | 1).
            margin += max(1, int(round(8.0 * sigma_px + 1.0)) // 2 + 1) if sigma_px > 0.05 else 1
        # pixel centres: x = (col - (w - 1) / 2) p
        c0 = int(np.floor((centre_mm[0] - a_mm) / p + 0.5 * (w - 1))) - margin
        c1 = int(np.ceil((centre_mm[0] + a_mm) / p + 0.5 * (w - 1))) + margin + 1
        r0 = int(np.floor((centre_mm[1] - a_mm) / p + 0.5 * (h - 1))) - margin
        r1 = int(np.ceil((centre_mm[1] + a_mm) / p + 0.5 * (h - 1))) + margin + 1
        c0, c1, r0, r1 = max(c0, 0), min(c1, w), max(r0, 0), min(r1, h)
        if c0 >= c1 or r0 >= r1:
            return None
        return slice(r0, r1), slice(c0, c1)

    # ---- in-plane displacement -----------------------------------------------------------------
    def _displacement(
        self, contact: GelContact, centre_mm: tuple[float, float], force: float, a_m: float, p0: float
    ) -> tuple[GelDisplacement, bool, float]:
        cfg = self.config
        nu = cfg.poisson_ratio
        mu = cfg.friction_coefficient
        G_t = cfg.tangential_stiffening * cfg.shear_modulus_pa
        # Shear: Mindlin-Cattaneo stick radius c = a (1 - Q/(mu P))^(1/3); gross slip at Q >= mu P.
        q = np.asarray(contact.shear_force_n, dtype=float)
        q_norm = float(np.hypot(*q))
        slip_ratio = q_norm / (mu * force)
        gross_slip = slip_ratio >= 1.0
        c_m = 0.0 if gross_slip else a_m * (1.0 - slip_ratio) ** (1.0 / 3.0)
        shear_dir = (float(q[0] / q_norm), float(q[1] / q_norm)) if q_norm > 0 else (1.0, 0.0)
        q0 = mu * p0 if q_norm > 0 else 0.0
        # Twist: Lubkin stick beta = 3 T / (16 G a^3), saturating at T_max = 3 pi mu P a / 16:
        # beta = 3 T_max / (16 G a^3 gamma) [1 - (1 - |T|/T_max)^gamma], gamma = 2/3.
        torque = float(contact.torque_nm)
        t_max = 3.0 * np.pi * mu * force * a_m / 16.0
        gamma = 2.0 / 3.0
        tau = min(abs(torque) / t_max, 1.0)
        twist = np.sign(torque) * 3.0 * t_max / (16.0 * G_t * a_m**3 * gamma) * (1.0 - (1.0 - tau) ** gamma)
        disp = GelDisplacement(
            centre_m=(centre_mm[0] * 1e-3, centre_mm[1] * 1e-3),
            a_m=a_m,
            c_m=c_m,
            p0_pa=p0,
            shear_dir=shear_dir,
            q0_pa=q0,
            twist_rad=float(twist),
            radial_gain=cfg.radial_spread_coefficient * (1.0 + nu) / (3.0 * cfg.youngs_modulus_pa),
            shear_modulus_pa=G_t,
            poisson_ratio=nu,
            decay_m=cfg.decay_length_mm * 1e-3,
        )
        return disp, gross_slip, c_m


class _BoxTexture:
    """The wall relief of a contact read on a box of the view only: sampled there (a
    :class:`TexturePatch`) or cut from the whole patch, and carried with the stuck gel by
    exact bilinear interpolation (``kernels.affine_bilinear``; ``_carry_texture``'s OpenCV warp
    rounds its weights to 1/32 px, so the two agree to the rounding level)."""

    def __init__(self, model: GelContactModel, texture, disp: GelDisplacement | None,
                 centre_mm: tuple[float, float]) -> None:
        self.model, self.texture, self.disp, self.centre_mm = model, texture, disp, centre_mm

    def _source(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        t = self.texture
        if isinstance(t, TexturePatch):
            return t.block(r0, r1, c0, c1)
        return np.ascontiguousarray(t[r0:r1, c0:c1], dtype=np.float32)

    def __call__(self, box: tuple[slice, slice]) -> np.ndarray:
        """The relief on ``box`` (rows, cols), float32 mm."""
        r0, r1, c0, c1 = box[0].start, box[0].stop, box[1].start, box[1].stop
        if self.disp is None:
            return self._source(r0, r1, c0, c1)
        h, w = self.model.config.shape
        fwd = self.model._carry_map(self.disp, self.centre_mm)
        # the relief at u came from rot^T (u - shift): the inverse map, as OpenCV inverts it
        inv = np.empty((2, 3))
        inv[:, :2] = fwd[:, :2].T
        inv[:, 2] = -inv[:, :2] @ fwd[:, 2]
        t = self.texture
        if isinstance(t, np.ndarray) and t.dtype == np.float32 and t.flags.c_contiguous:
            # the whole patch read in place (no copy of a block): the block below holds every
            # pixel the interpolation reads, so the same pixels, the same values
            return kernels.affine_bilinear(t, 0, 0, h, w, False, inv, r0, r1, c0, c1)
        corners = np.array([[c0, r0, 1.0], [c1 - 1, r0, 1.0], [c0, r1 - 1, 1.0], [c1 - 1, r1 - 1, 1.0]]) @ inv.T
        lo = np.floor(corners.min(axis=0)).astype(int) - 1
        hi = np.ceil(corners.max(axis=0)).astype(int) + 2
        sc0, sc1 = _reflected_span(lo[0], hi[0], w)
        sr0, sr1 = _reflected_span(lo[1], hi[1], h)
        src = self._source(sr0, sr1, sc0, sc1)
        return kernels.affine_bilinear(src, sr0, sc0, h, w, False, inv, r0, r1, c0, c1)


def _percentile(values: np.ndarray, q: float) -> float:
    """``float(np.percentile(values, q))`` of a 1-D float32 array of finite values, bit for bit,
    by one partition (reordering ``values`` in place) instead of NumPy's general machinery
    (~0.15 ms of calls around the same partition).

    NumPy's "linear" method: the virtual index ``(n - 1) q / 100`` in double, the two order
    statistics around it, and the float32 lerp of ``numpy.lib._function_base_impl._lerp``
    (``a + (b - a) t``, or ``b - (b - a) (1 - t)`` from t = 1/2, t cast to float32)."""
    n = values.shape[0]
    vi = (n - 1) * (q / 100.0)  # np.true_divide(q, 100) is the same double
    if vi >= n - 1:
        return float(values.max())
    k = int(np.floor(vi))
    values.partition(k)
    a = values[k]
    b = values[k + 1 :].min()  # the next order statistic
    t = vi - k
    diff = b - a
    if t >= 0.5:
        return float(b - diff * np.float32(1.0 - t))
    return float(a + diff * np.float32(t))


def _reflected_span(lo: int, hi: int, n: int) -> tuple[int, int]:
    """The indices [lo, hi) mirrored into [0, n) as OpenCV's BORDER_REFLECT does (-1 -> 0,
    n -> n - 1): a span of [0, n) holding all of them."""
    a, b = lo, hi
    if lo < 0:
        b = max(b, -lo)  # -1 .. lo land on 0 .. -lo - 1
    if hi > n:
        a = min(a, 2 * n - hi)  # n .. hi - 1 land on 2n - hi .. n - 1
    a, b = min(max(a, 0), n - 1), min(max(b, 1), n)
    return a, max(b, a + 1)
