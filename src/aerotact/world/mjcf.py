"""MJCF builder: vehicle, manipulator, floor and wall from the typed configs.

The vehicle's MuJoCo body frame is the body frame B of ``VehicleModel``: its origin is the
combined centre of mass, so MuJoCo's free-joint position is the CoM position. Each part carries
an explicit ``<inertial>``; geoms are for collision and looks only (``inertiafromgeom=false``).
The rod and GelSight are a child body welded at the F/T sensing point, so MuJoCo's force and
torque sensors at the ``ft`` site read the wrench the vehicle exerts on the rod assembly.
"""

from __future__ import annotations

import math

import numpy as np

from aerotact.so3 import R_to_quat
from aerotact.vehicle.config import VehicleConfig
from aerotact.vehicle.params import Part, VehicleModel
from aerotact.world.config import (
    WALL_PIVOT_HEIGHT_M,
    WallConfig,
    WorldConfig,
    wall_rotation,
)

__all__ = ["build_mjcf"]

_PANEL_RGBA = {
    "flat": "0.85 0.45 0.35 1",
    "wood_grain": "0.62 0.42 0.24 1",
    "marble_mosaic": "0.88 0.88 0.86 1",
    "quartz_stone": "0.55 0.55 0.58 1",
    "diamond_vinyl": "0.25 0.25 0.28 1",
    "foam_mat": "0.25 0.45 0.7 1",
}



def _v(x: np.ndarray | tuple) -> str:
    return " ".join(f"{float(c):.9g}" for c in x)


def _q(R: np.ndarray) -> str:
    return _v(R_to_quat(R))


def _zaxis_quat(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose z column is ``axis``."""
    z = axis / np.linalg.norm(axis)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def build_mjcf(
    world: WorldConfig | None = None,
    vehicle: VehicleConfig | None = None,
    spawn_pos: tuple[float, float, float] = (0.0, 0.0, 1.5),
    rod_bending: tuple[float, float] | None = None,
) -> str:
    """Return the MJCF XML of the scene.

    Parameters
    ----------
    world, vehicle : configs (defaults when None)
    spawn_pos : (3,) tuple
        Initial CoM position in the world [m] (the free joint's reference position).
    rod_bending : (stiffness [N m/rad], damping [N m s/rad]), optional
        Two hinges at the F/T point about the rod's transverse axes (``sim.realism.rod_bending``);
        None welds the rod.
    """
    world = world or WorldConfig()
    vm = VehicleModel.from_config(vehicle)
    lines = [
        '<mujoco model="aerotact">',
        *_options(world),
        "  <worldbody>",
        *_floor(),
        *_wall(world.wall),
        *_vehicle(vm, spawn_pos, rod_bending),
        "  </worldbody>",
        *_actuators(vm),
        *_sensors(),
        "</mujoco>",
    ]
    return "\n".join(lines)


def _options(world: WorldConfig) -> list[str]:
    """Compiler and physics options, the offscreen buffer and lights, and the geom classes.

    ``visual`` geoms collide with nothing; ``vehicle`` geoms (contype 2) touch the world
    (conaffinity 1) but not each other, so the airframe's parts never push on the rod.
    """
    dt = 1.0 / world.physics_hz
    return [
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        (
            f'  <option timestep="{dt:.9g}" gravity="0 0 {-world.gravity_m_s2:.9g}" '
            f'integrator="{world.integrator}"/>'
        ),
        '  <visual><global offwidth="1280" offheight="960"/><headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6"/></visual>',
        "  <default>",
        '    <default class="visual"><geom contype="0" conaffinity="0" group="1"/></default>',
        '    <default class="vehicle"><geom contype="2" conaffinity="1" group="2"/></default>',
        "  </default>",
    ]


def _floor() -> list[str]:
    """The sun and the floor plane at z = 0."""
    return [
        '    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true"/>',
        (
            '    <geom name="floor" type="plane" size="20 20 0.1" rgba="0.55 0.57 0.6 1" '
            'contype="1" conaffinity="1"/>'
        ),
    ]


def _wall(wall: WallConfig) -> list[str]:
    """The wall body: a box whose face (site ``wall_face``) passes through the pivot, with its
    panels; nothing when the wall is disabled."""
    if not wall.enabled:
        return []
    R_w = wall_rotation(wall)
    pivot = np.array([wall.distance_m, 0.0, WALL_PIVOT_HEIGHT_M])
    # The box centre lies half a thickness behind the face, along the wall's z (into the wall).
    center = pivot + R_w[:, 2] * (wall.thickness_m / 2)
    return [
        (
            f'    <body name="wall" pos="{_v(center)}" quat="{_q(R_w)}">'
            f'<geom name="wall" type="box" size="{wall.width_m / 2:.9g} {wall.height_m / 2:.9g} '
            f'{wall.thickness_m / 2:.9g}" friction="{wall.friction:.6g} 0.005 0.0001" '
            'rgba="0.75 0.72 0.66 1" contype="1" conaffinity="1"/>'
            f'<site name="wall_face" pos="0 0 {-wall.thickness_m / 2:.9g}"/>'
        ),
        *_panels(wall),
        "    </body>",
    ]


def _panels(wall: WallConfig) -> list[str]:
    """Thin visual plates on the wall face, in the wall body's frame: the texture itself lives
    in the GelSight model, so they only colour the scene."""
    lines = []
    for i, panel in enumerate(wall.panels):
        (u, v), (pw, ph) = panel.center_m, panel.size_m
        rgba = _PANEL_RGBA.get(panel.texture, "0.8 0.8 0.8 1")
        lines.append(
            f'      <geom name="panel{i}_{panel.texture}" class="visual" type="box" '
            f'pos="{u:.9g} {v:.9g} '
            f'{-wall.thickness_m / 2 - 0.0005:.9g}" size="{pw / 2:.9g} {ph / 2:.9g} 0.0005" '
            f'rgba="{rgba}"/>'
        )
    return lines


def _vehicle(vm: VehicleModel, spawn_pos: tuple[float, float, float],
             rod_bending: tuple[float, float] | None = None) -> list[str]:
    """The vehicle body on its free joint: airframe, landing gear, rotors, the F/T housing and
    the rod assembly."""
    parts = {p.name: p for p in vm.parts}
    return [
        f'    <body name="vehicle" pos="{_v(spawn_pos)}">',
        '      <freejoint name="root"/>',
        *_airframe(vm, parts["airframe"]),
        *_landing_gear(vm, parts["airframe"]),
        *_rotors(vm, parts["airframe"]),
        *_ft_housing(parts["ft_sensor"]),
        *_rod_assembly(vm, parts["rod"], parts["gelsight"], rod_bending),
        "    </body>",
    ]


def _airframe(vm: VehicleModel, air: Part) -> list[str]:
    """The airframe's inertia, the IMU site at the body origin (the combined CoM) and the hub."""
    hub = air.center_m + np.array([0.0, 0.0, vm.config.rotors.rotor_height_m / 2])
    return [
        (
            f'      <inertial pos="{_v(air.center_m)}" mass="{air.mass_kg:.9g}" '
            f'diaginertia="{_v(air.inertia_kgm2)}"/>'
        ),
        '      <site name="imu" pos="0 0 0" size="0.01"/>',
        (
            f'      <geom name="hub" class="vehicle" type="box" pos="{_v(hub)}" '
            'size="0.15 0.15 0.04" rgba="0.15 0.15 0.17 1"/>'
        ),
    ]


def _landing_gear(vm: VehicleModel, air: Part) -> list[str]:
    """Four legs ending in feet at ``leg_length_m`` below the airframe CoM."""
    lines = []
    for k, ang in enumerate((45.0, 135.0, 225.0, 315.0)):
        a = math.radians(ang)
        top = air.center_m + np.array([0.12 * math.cos(a), 0.12 * math.sin(a), 0.0])
        foot = air.center_m + np.array(
            [0.22 * math.cos(a), 0.22 * math.sin(a), -vm.config.leg_length_m]
        )
        lines.append(
            f'      <geom name="leg{k}" class="vehicle" type="capsule" size="0.008" '
            f'fromto="{_v(top)} {_v(foot)}" rgba="0.2 0.2 0.2 1"/>'
        )
    return lines


def _rotors(vm: VehicleModel, air: Part) -> list[str]:
    """Per rotor a visual arm from the hub and a site whose z is the tilted thrust axis (the
    actuators push along it), coloured by spin direction."""
    rc = vm.config.rotors
    lines = []
    for i in range(vm.n_rotors):
        p = vm.rotor_pos_m[i]
        R_i = _zaxis_quat(vm.rotor_axes[i])
        arm_root = air.center_m + 0.1 * (p - air.center_m) / np.linalg.norm(p[:2] - air.center_m[:2])
        arm_root[2] = air.center_m[2] + rc.rotor_height_m / 2
        color = "0.85 0.25 0.2 0.35" if vm.spins[i] > 0 else "0.2 0.4 0.85 0.35"
        lines += [
            (
                f'      <geom name="arm{i}" class="visual" type="capsule" size="0.012" '
                f'fromto="{_v(arm_root)} {_v(p)}" rgba="0.1 0.1 0.1 1"/>'
            ),
            (
                f'      <site name="rotor{i}" pos="{_v(p)}" quat="{_q(R_i)}" type="cylinder" '
                f'size="{rc.rotor_radius_m:.9g} 0.004" rgba="{color}"/>'
            ),
        ]
    return lines


def _ft_housing(ft: Part) -> list[str]:
    """The F/T sensor's housing: a body of its own, fixed to the vehicle, carrying its mass."""
    return [
        f'      <body name="ft_sensor" pos="{_v(ft.center_m)}">',
        f'        <inertial pos="0 0 0" mass="{ft.mass_kg:.9g}" diaginertia="{_v(ft.inertia_kgm2)}"/>',
        (
            f'        <geom name="ft_housing" class="vehicle" type="box" size="{_v(ft.box_m / 2)}" '
            'rgba="0.6 0.6 0.62 1"/>'
        ),
        "      </body>",
    ]


def _rod_assembly(vm: VehicleModel, rod: Part, gs: Part, bending: tuple[float, float] | None = None) -> list[str]:
    """The rod body at the F/T sensing point, welded or on two spring hinges (``bending``): the
    ``ft`` site (frame E) at its origin, the rod, and the GelSight body at its tip. Positions
    are relative to the F/T point. The F/T site sits on the rod's side of the hinges, so it
    reads the whole wrench the vehicle passes to the rod, springs included."""
    mc = vm.config.manipulator
    rod_c = rod.center_m - vm.ft_pos_m
    hinges = [] if bending is None else [
        f'        <joint name="rod_bend_{a}" type="hinge" pos="0 0 0" axis="{ax}" stiffness="{bending[0]:.9g}" '
        f'damping="{bending[1]:.9g}"/>' for a, ax in (("y", "0 1 0"), ("z", "0 0 1"))]
    return [
        f'      <body name="rod" pos="{_v(vm.ft_pos_m)}">',
        *hinges,
        f'        <site name="ft" pos="0 0 0" quat="{_q(vm.R_B_E)}" size="0.012"/>',
        (
            f'        <inertial pos="{_v(rod_c)}" mass="{rod.mass_kg:.9g}" '
            f'diaginertia="{_v(rod.inertia_kgm2)}"/>'
        ),
        (
            f'        <geom name="rod" class="vehicle" type="capsule" size="{mc.rod_diameter_m / 2:.9g}" '
            f'fromto="0 0 0 {mc.rod_length_m:.9g} 0 0" rgba="0.1 0.1 0.1 1"/>'
        ),
        *_gelsight(vm, gs),
        "      </body>",
    ]


def _gelsight(vm: VehicleModel, gs: Part) -> list[str]:
    """The GelSight body: its housing, the dome gel pad (a sphere with the gel's fitted contact
    softness and torsional friction, condim 4) and the ``tip`` site (frame E) at the dome apex.
    Positions are relative to the GelSight's centre."""
    mc = vm.config.manipulator
    pad_c = vm.pad_center_m - gs.center_m
    tip = vm.tip_pos_m - gs.center_m
    sr = mc.pad_solref
    return [
        f'        <body name="gelsight" pos="{_v(gs.center_m - vm.ft_pos_m)}">',
        (
            f'          <inertial pos="0 0 0" mass="{gs.mass_kg:.9g}" '
            f'diaginertia="{_v(gs.inertia_kgm2)}"/>'
        ),
        (
            f'          <geom name="gelsight_housing" class="vehicle" type="box" '
            f'size="{_v(gs.box_m / 2)}" rgba="0.25 0.25 0.3 1"/>'
        ),
        (
            f'          <geom name="pad" type="sphere" size="{mc.pad_radius_m:.9g}" pos="{_v(pad_c)}" '
            f'contype="2" conaffinity="1" condim="4" friction="{mc.pad_friction:.6g} 0.005 0.0001" '
            f'solref="{sr[0]:.9g} {sr[1]:.9g}" solimp="{_v(mc.pad_solimp)}" rgba="0.85 0.85 0.9 0.9"/>'
        ),
        f'          <site name="tip" pos="{_v(tip)}" quat="{_q(vm.R_B_E)}" size="0.004"/>',
        "        </body>",
    ]


def _actuators(vm: VehicleModel) -> list[str]:
    """One actuator per rotor at its site: thrust along the site's z (the tilted axis) and drag
    torque -k_m s_i T about it, so ctrl is the rotor thrust [N]."""
    k_m = vm.config.rotors.k_m
    return [
        "  <actuator>",
        *(
            f'    <general name="rotor{i}" site="rotor{i}" '
            f'gear="0 0 1 0 0 {-k_m * vm.spins[i]:.9g}" ctrllimited="false"/>'
            for i in range(vm.n_rotors)
        ),
        "  </actuator>",
    ]


def _sensors() -> list[str]:
    """Force and torque at the ``ft`` site (the wrench on the rod assembly, in frame E), and
    the gyro and accelerometer at the ``imu`` site."""
    return [
        "  <sensor>",
        '    <force name="ft_force" site="ft"/>',
        '    <torque name="ft_torque" site="ft"/>',
        '    <gyro name="gyro" site="imu"/>',
        '    <accelerometer name="accel" site="imu"/>',
        "  </sensor>",
    ]
