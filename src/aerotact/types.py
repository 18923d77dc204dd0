"""Messages passed between the blocks of the data flow.

Frozen dataclasses; every field documents its shape, unit and frame. Frames follow DESIGN.md:
world W is z-up (MuJoCo), body B is FLU with its origin at the vehicle's centre of mass,
end-effector E has z along the rod, out of the tip. ``R_A_B`` rotates vectors from B to A.
Arrays inside a message are not copied on construction; producers hand over fresh arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "TEXTURE_CLASSES",
    "VehicleState",
    "Setpoint",
    "MocapSample",
    "ImuSample",
    "AllocationResult",
    "TipContact",
    "BaseWrench",
]


# The wall textures of the paper (Fig. 4) plus "none" (no contact), in class-id order: the
# vocabulary shared by the wall panels, the GelSight simulator, the datasets and the classifier.
TEXTURE_CLASSES: tuple[str, ...] = (
    "none",
    "flat",
    "wood_grain",
    "marble_mosaic",
    "quartz_stone",
    "diamond_vinyl",
    "foam_mat",
)


@dataclass(frozen=True, slots=True)
class VehicleState:
    """Rigid-body state of the vehicle (true or estimated).

    Attributes
    ----------
    t : float
        Time [s].
    p : (3,) ndarray
        Position of the centre of mass in W [m].
    R : (3, 3) ndarray
        Attitude ``R_W_B``.
    v : (3,) ndarray
        Linear velocity of the centre of mass in W [m/s].
    omega : (3,) ndarray
        Angular velocity of B relative to W, expressed in B [rad/s].
    """

    t: float
    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    omega: np.ndarray


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Motion reference at one instant.

    Attributes
    ----------
    t : float
        Time [s].
    p, v, a : (3,) ndarray
        Desired position [m], velocity [m/s] and acceleration [m/s^2] of the CoM in W.
    R : (3, 3) ndarray
        Desired attitude ``R_W_Bd``.
    omega : (3,) ndarray
        Desired angular velocity in the desired body frame [rad/s].
    """

    t: float
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    R: np.ndarray
    omega: np.ndarray


@dataclass(frozen=True, slots=True)
class MocapSample:
    """A motion-capture pose.

    Attributes
    ----------
    t_capture : float
        When the pose was true [s].
    t_available : float
        When it reaches the controller (capture time plus latency) [s].
    p : (3,) ndarray
        Measured CoM position in W [m].
    R : (3, 3) ndarray
        Measured attitude ``R_W_B``.
    """

    t_capture: float
    t_available: float
    p: np.ndarray
    R: np.ndarray


@dataclass(frozen=True, slots=True)
class ImuSample:
    """Flight-controller IMU reading at the CoM.

    Attributes
    ----------
    t : float
        Time [s].
    gyro : (3,) ndarray
        Angular velocity in B [rad/s].
    accel : (3,) ndarray
        Specific force (acceleration minus gravity) in B [m/s^2]; reads +g up when at rest.
    """

    t: float
    gyro: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True, slots=True)
class AllocationResult:
    """Outcome of control allocation for one body wrench request.

    Attributes
    ----------
    thrusts : (n,) ndarray
        Rotor thrusts [N], always within the thrust bounds.
    wrench : (6,) ndarray
        The body wrench these thrusts produce, ``[Fx, Fy, Fz, Mx, My, Mz]`` in B about the CoM
        [N, N m].
    saturated : bool
        True when the requested wrench was outside the feasible set.
    force_scale : float
        Factor applied to the scaled part of the force (1 when exact; NaN for least squares).
    mode : str
        ``"exact"``; ``"scaled_force"`` (moments kept, force scaled along its direction);
        ``"scaled_lateral"`` (moments and body-z force kept, lateral force scaled along its
        direction); ``"least_squares"`` (weighted bounded least squares).
    """

    thrusts: np.ndarray
    wrench: np.ndarray
    saturated: bool
    force_scale: float
    mode: str = "exact"


@dataclass(frozen=True, slots=True)
class TipContact:
    """Contact between the GelSight pad and the environment (ground truth from physics).

    Attributes
    ----------
    t : float
        Time [s].
    other : str
        Name of the geom the pad touches (e.g. ``"wall"``).
    point : (3,) ndarray
        Contact point in W [m].
    normal : (3,) ndarray
        Unit contact normal in W, pointing from the surface into the pad.
    penetration_m : float
        Interpenetration depth of pad and surface [m] (>= 0 when touching).
    force_E : (3,) ndarray
        Force the surface exerts on the pad, in the end-effector frame E [N]. Pushing a wall
        straight ahead gives a negative z component.
    """

    t: float
    other: str
    point: np.ndarray
    normal: np.ndarray
    penetration_m: float
    force_E: np.ndarray


@dataclass(frozen=True, slots=True)
class BaseWrench:
    """Wrench at the rod base (F/T sensing frame), true or measured.

    Attributes
    ----------
    t : float
        Time [s].
    force : (3,) ndarray
        Force the vehicle exerts on the rod assembly (rod, GelSight) through the sensor, in the
        F/T frame [N] (F/T frame axes = E axes: z along the rod). Hovering level it reads the
        rod's weight along +y (up); pushing a wall straight ahead it reads +z.
    torque : (3,) ndarray
        Torque the vehicle exerts on the rod assembly about the sensing point, F/T frame [N m].
    """

    t: float
    force: np.ndarray
    torque: np.ndarray
