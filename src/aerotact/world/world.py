"""``World``: MuJoCo model and data behind named accessors.

No other package indexes ``mjModel``/``mjData``. Rotor thrusts are MuJoCo actuator controls
(site transmissions along each tilted axis, with the drag torque in the gear), so one
``step`` applies them in C at the physics rate.
"""

from __future__ import annotations

import os

# Headless machines have no display for MuJoCo's default GLFW context; offscreen rendering
# then needs EGL. MuJoCo reads this when it is first imported, so it is set here, once.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from aerotact.so3 import R_to_quat, quat_to_R  # noqa: E402
from aerotact.types import BaseWrench, ImuSample, TipContact, VehicleState  # noqa: E402
from aerotact.vehicle.config import VehicleConfig  # noqa: E402
from aerotact.vehicle.params import VehicleModel  # noqa: E402
from aerotact.world.config import WorldConfig, wall_frame  # noqa: E402
from aerotact.world.mjcf import build_mjcf  # noqa: E402
from aerotact.world.panels import SurfacePoint, WallSurface  # noqa: E402

__all__ = ["World"]


class World:
    """The simulated scene.

    Parameters
    ----------
    world : WorldConfig, optional
    vehicle : VehicleConfig, optional
    spawn_pos : (3,) tuple
        Initial CoM position [m].
    spawn_R : (3, 3) ndarray, optional
        Initial attitude ``R_W_B`` (identity when None).
    rod_bending : (stiffness [N m/rad], damping [N m s/rad]), optional
        The rod on two spring hinges at the F/T point (``sim.realism.rod_bending``); welded when None.
    """

    def __init__(
        self,
        world: WorldConfig | None = None,
        vehicle: VehicleConfig | None = None,
        spawn_pos: tuple[float, float, float] = (0.0, 0.0, 1.5),
        spawn_R: np.ndarray | None = None,
        rod_bending: tuple[float, float] | None = None,
    ):
        self.config = world or WorldConfig()
        self.vehicle = VehicleModel.from_config(vehicle)
        sp = np.asarray(spawn_pos, dtype=float)
        if sp.shape != (3,) or not np.all(np.isfinite(sp)):
            raise ValueError(f"spawn_pos must be a finite 3-vector, got {spawn_pos!r}")
        self.xml = build_mjcf(self.config, self.vehicle.config, tuple(sp), rod_bending)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt = float(m.opt.timestep)
        self._body = m.body("vehicle").id
        self._pad = m.geom("pad").id
        self._geom_names = [m.geom(i).name for i in range(m.ngeom)]
        self._ft_force_adr = m.sensor("ft_force").adr[0]
        self._ft_torque_adr = m.sensor("ft_torque").adr[0]
        self._gyro_adr = m.sensor("gyro").adr[0]
        self._accel_adr = m.sensor("accel").adr[0]
        self._ft_site = m.site("ft").id
        self._tip_site = m.site("tip").id
        self._R_B_E = self.vehicle.R_B_E
        self._cf = np.zeros(6)
        # Views of MjData's buffers (allocated once with the data) written or read every tick:
        # each attribute access builds a new array object
        self._ctrl = self.data.ctrl
        self._sensordata = self.data.sensordata
        f, t = self._ft_force_adr, self._ft_torque_adr
        self._ft_force_view = self._sensordata[f : f + 3]
        self._ft_torque_view = self._sensordata[t : t + 3]
        self._pos_view, self._quat_view = self.data.qpos[0:3], self.data.qpos[3:7]
        self._vel6 = np.zeros(6)
        self._surface: WallSurface | None = None
        if spawn_R is not None:
            self.set_state(sp, np.asarray(spawn_R, dtype=float))
        mujoco.mj_forward(m, self.data)

    # ------------------------------------------------------------------ stepping

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    def set_thrusts(self, thrusts: np.ndarray) -> None:
        """Rotor thrusts [N] applied from the next step on (drag torque follows from the gear)."""
        self._ctrl[:] = thrusts

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` ticks."""
        mujoco.mj_step(self.model, self.data, n)

    # ------------------------------------------------------------------ the wall's properties

    def _wall_geom(self) -> int:
        try:
            return self.model.geom("wall").id
        except KeyError:
            raise ValueError("the world has no wall (world.wall.enabled is false)") from None

    def set_wall_collision(self, enabled: bool) -> None:
        """Let the wall collide with the pad (True) or not (False: the wall gives way)."""
        g = self._wall_geom()
        self.model.geom_contype[g] = 1 if enabled else 0
        self.model.geom_conaffinity[g] = 1 if enabled else 0

    def set_wall_timeconst(self, timeconst_s: float) -> None:
        """The wall's contact time constant [s] (MuJoCo solref[0], mixed with the pad's): smaller
        is stiffer. Must be at least two physics steps."""
        if not (timeconst_s >= 2 * self.dt and np.isfinite(timeconst_s)):
            raise ValueError(f"wall timeconst {timeconst_s} s must be finite and >= 2 physics steps ({2 * self.dt} s)")
        self.model.geom_solref[self._wall_geom(), 0] = timeconst_s

    def set_contact_friction(self, mu: float) -> None:
        """Sliding friction of the pad on the wall (both geoms: MuJoCo takes the larger)."""
        if not (mu >= 0 and np.isfinite(mu)):
            raise ValueError(f"friction {mu} must be finite and >= 0")
        self.model.geom_friction[self._wall_geom(), 0] = mu
        self.model.geom_friction[self._pad, 0] = mu

    def wall_properties(self) -> tuple[bool, float, float]:
        """(collides, contact time constant [s], sliding friction of the pad on it)."""
        g = self._wall_geom()
        m = self.model
        return (bool(m.geom_contype[g]), float(m.geom_solref[g, 0]),
                float(max(m.geom_friction[g, 0], m.geom_friction[self._pad, 0])))

    def set_disturbance(self, force_W: np.ndarray, torque_W: np.ndarray | None = None) -> None:
        """External force [N] (and torque [N m]) on the vehicle CoM, world frame, held until
        changed (e.g. wind)."""
        self.data.xfrc_applied[self._body, :3] = force_W
        self.data.xfrc_applied[self._body, 3:] = 0.0 if torque_W is None else torque_W

    def set_state(
        self,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray | None = None,
        omega: np.ndarray | None = None,
    ) -> None:
        """Place the vehicle: CoM position [m], ``R_W_B``, world velocity [m/s], body rates."""
        d = self.data
        d.qpos[0:3] = p
        d.qpos[3:7] = R_to_quat(np.asarray(R))
        d.qvel[0:3] = 0.0 if v is None else v
        d.qvel[3:6] = 0.0 if omega is None else omega
        mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ accessors

    def vehicle_state(self) -> VehicleState:
        """True state: CoM position and velocity in W, ``R_W_B``, body rates in B."""
        d = self.data
        # Free joint: qvel[0:3] is the world-frame linear velocity of the body origin (the CoM),
        # qvel[3:6] the angular velocity in the body frame.
        return VehicleState(
            t=float(d.time),
            p=d.qpos[0:3].copy(),
            R=quat_to_R(d.qpos[3:7]),
            v=d.qvel[0:3].copy(),
            omega=d.qvel[3:6].copy(),
        )

    def pose_views(self) -> tuple[float, np.ndarray, np.ndarray]:
        """The true pose as (time [s], CoM position in W (3,) [m], the body's unit quaternion
        (w, x, y, z) (4,)): views of MuJoCo's state, not copied, valid until the next step, for a
        reader that only reads them (the motion capture, at its rate)."""
        return float(self.data.time), self._pos_view, self._quat_view

    def position_and_tilt_cos(self) -> tuple[np.ndarray, float]:
        """CoM position [m] and cos of the tilt (body z against world z), cheaply."""
        q = self.data.qpos
        x, y = q[4], q[5]
        return q[0:3].copy(), float(1.0 - 2.0 * (x * x + y * y))

    def imu(self) -> ImuSample:
        """Ideal gyro [rad/s] and accelerometer (specific force) [m/s^2] at the CoM, in B."""
        s = self.data.sensordata
        g, a = self._gyro_adr, self._accel_adr
        return ImuSample(float(self.data.time), s[g : g + 3].copy(), s[a : a + 3].copy())

    def base_wrench(self) -> BaseWrench:
        """True wrench at the F/T point, in the F/T frame (= E axes): what the vehicle exerts on
        the rod assembly (MuJoCo's force/torque sensor convention, checked in the tests). It
        includes the rod and GelSight weight and inertia as well as any tip contact.
        """
        s = self.data.sensordata
        f, t = self._ft_force_adr, self._ft_torque_adr
        return BaseWrench(float(self.data.time), s[f : f + 3].copy(), s[t : t + 3].copy())

    def base_wrench_views(self) -> tuple[float, np.ndarray, np.ndarray]:
        """:meth:`base_wrench` as (time [s], force (3,), torque (3,)) views of MuJoCo's sensor
        buffer, not copied: valid until the next step, for a reader that only reads them (the
        F/T sensor, every physics tick)."""
        return float(self.data.time), self._ft_force_view, self._ft_torque_view

    def tip_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Pad apex position in W [m] and ``R_W_E``."""
        d = self.data
        return d.site_xpos[self._tip_site].copy(), d.site_xmat[self._tip_site].reshape(3, 3).copy()

    def tip_contact(self) -> TipContact | None:
        """The pad's contact with the environment, or None when it touches nothing.

        With several contact points (e.g. the wall and the floor) the one with the largest
        normal force is returned.
        """
        d, m = self.data, self.model
        best = None
        best_fn = -1.0
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self._pad not in (g1, g2):
                continue
            mujoco.mj_contactForce(m, d, i, self._cf)
            fn = float(self._cf[0])
            torsion = float(self._cf[3]) if c.dim >= 4 else 0.0
            if fn <= best_fn:
                continue
            frame = c.frame.reshape(3, 3)
            # Contact force acts on geom2 along +normal (frame row 0 points from geom1 to geom2).
            f_on_g2 = frame.T @ self._cf[:3]
            pad_is_g2 = g2 == self._pad
            f_pad = f_on_g2 if pad_is_g2 else -f_on_g2
            normal = frame[0] if pad_is_g2 else -frame[0]
            other = self._geom_names[g1 if pad_is_g2 else g2]
            best_fn = fn
            # The torsional torque acts on geom2 about +frame[0]; on the pad about ``normal``
            # in both cases (the two sign flips cancel when the pad is geom1).
            best = (other, c.pos.copy(), normal.copy(), -float(c.dist), f_pad, torsion)
        if best is None:
            return None
        other, pos, normal, pen, f_pad, tors = best
        R_W_E = d.site_xmat[self._tip_site].reshape(3, 3)
        return TipContact(float(d.time), other, pos, normal, pen, R_W_E.T @ f_pad, tors)

    def tip_velocity(self) -> np.ndarray:
        """Linear velocity of the pad apex in W [m/s]."""
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tip_site, self._vel6, 0
        )
        return self._vel6[3:].copy()

    def wall_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """A point on the wall face at the pivot height and ``R_world_W`` (z into the wall)."""
        return wall_frame(self.config.wall)

    @property
    def wall_surface(self) -> WallSurface:
        """Panel lookup of the wall face."""
        if self._surface is None:
            self._surface = WallSurface(self.config.wall, *self.wall_frame())
        return self._surface

    def surface_at(self, point_world: np.ndarray) -> SurfacePoint:
        """Texture, panel and panel coordinates of a point on the wall face (e.g. a contact)."""
        return self.wall_surface.locate(point_world)

    def render(
        self,
        width: int = 960,
        height: int = 640,
        distance_m: float = 2.6,
        azimuth_deg: float = 60.0,
        elevation_deg: float = -14.0,
    ) -> np.ndarray:
        """Offscreen picture of the scene, looking at the vehicle, uint8 (height, width, 3) RGB.

        Needs an OpenGL context: set ``MUJOCO_GL=egl`` (or ``osmesa``) on a machine without a
        display. Raises RuntimeError naming that setting when no context can be made.
        """
        try:
            _load_llvm_users_first()
            renderer = mujoco.Renderer(self.model, height, width)
        except Exception as exc:  # the GL back-ends raise a variety of types
            raise RuntimeError(
                f"cannot create an OpenGL context for offscreen rendering ({exc}); on a machine "
                "without a display set MUJOCO_GL=egl or MUJOCO_GL=osmesa"
            ) from None
        cam = mujoco.MjvCamera()
        cam.lookat[:] = self.data.xpos[self._body] + np.array([0.3, 0.0, 0.0])
        cam.distance = distance_m
        cam.azimuth = azimuth_deg
        cam.elevation = elevation_deg
        try:
            renderer.update_scene(self.data, camera=cam)
            return renderer.render().copy()
        finally:
            renderer.close()

    def subtree_com(self) -> np.ndarray:
        """MuJoCo's centre of mass of the whole vehicle in W [m] (a consistency check)."""
        return self.data.subtree_com[self._body].copy()

    def subtree_mass(self) -> float:
        return float(self.model.body_subtreemass[self._body])


def _load_llvm_users_first() -> None:
    """Load triton (PyTorch's compiler, when installed) before the first GL context.

    Mesa's software GL (llvmpipe, what EGL gives on a machine without a GPU) and triton each
    bring their own LLVM; loading triton *after* Mesa segfaults the process (seen with torch
    2.14 + Mesa llvmpipe), loading it before is fine. The texture classifier imports torch,
    which imports triton, so any process that renders a scene and then classifies would crash.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        try:
            import triton  # noqa: F401
        except Exception:  # a broken triton is torch's problem, not the renderer's
            pass

