"""Messages passed between the blocks of the data flow.

Frozen dataclasses; every field documents its shape, unit and frame. Frames follow DESIGN.md:
world W is z-up (MuJoCo), body B is FLU with its origin at the vehicle's centre of mass,
end-effector E has z along the rod, out of the tip. ``R_A_B`` rotates vectors from B to A.
Arrays inside a message are not copied on construction; producers hand over fresh arrays.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CONTACT_LABEL",
    "TEXTURE_CLASSES",
    "VehicleState",
    "Setpoint",
    "MocapSample",
    "ImuSample",
    "AllocationResult",
    "TipContact",
    "BaseWrench",
    "TactileTruth",
    "TactileFrame",
    "StateEstimate",
    "PlantStart",
    "RotorThrustCommand",
    "WrenchCommand",
    "AttitudeThrustCommand",
    "Command",
    "fast_init",
]


def fast_init(cls):
    """Give a frozen, slotted dataclass an ``__init__`` that sets each slot through the slot's
    own descriptor (``member.__set__``) where the dataclass's goes through
    ``object.__setattr__``: the same instance (still frozen: assignment later raises
    ``FrozenInstanceError``), built about twice as fast, for the messages and the telemetry that
    a flight makes at 300-1200 Hz. The signature is the dataclass's: the same names, order and
    defaults (a ``default_factory`` called when the argument is left out). A class with a
    ``__post_init__``, an ``init=False`` or keyword-only field, or without frozen slots keeps
    the dataclass's ``__init__``. Apply it on top of ``@dataclass(frozen=True, slots=True)``."""
    fields = dataclasses.fields(cls)
    if not (cls.__dataclass_params__.frozen and "__slots__" in cls.__dict__) or hasattr(cls, "__post_init__") \
            or any(not f.init or f.kw_only for f in fields):
        return cls
    ns: dict = {"_MISSING": dataclasses.MISSING}
    params, body = [], []
    for i, f in enumerate(fields):
        ns[f"_set{i}"] = cls.__dict__[f.name].__set__
        if f.default is not dataclasses.MISSING:
            ns[f"_default{i}"] = f.default
            params.append(f"{f.name}=_default{i}")
        elif f.default_factory is not dataclasses.MISSING:
            ns[f"_factory{i}"] = f.default_factory
            params.append(f"{f.name}=_MISSING")
            body.append(f"    if {f.name} is _MISSING:\n        {f.name} = _factory{i}()")
        else:
            params.append(f.name)
        body.append(f"    _set{i}(self, {f.name})")
    exec(f"def __init__(self, {', '.join(params)}):\n" + "\n".join(body or ["    pass"]), ns)
    init = ns["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    init.__signature__ = inspect.signature(cls.__init__)  # (shows a factory as the dataclass does)
    init.dataclass_init = cls.__init__  # the dataclass's own, for the tests
    cls.__init__ = init
    return cls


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

# Label of a frame that shows contact but none of the classes' textures (an untextured indenter
# press of the simulated rig): in training it asks only for "not none", p(none) -> 0
# (perception.texture.train); metrics count it apart from the class-labelled frames.
CONTACT_LABEL: int = -1


@fast_init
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


@fast_init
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


@fast_init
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


@fast_init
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


@fast_init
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


@fast_init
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
    torsion_nm : float
        Torsional friction torque the surface exerts on the pad about ``normal`` [N m].
    """

    t: float
    other: str
    point: np.ndarray
    normal: np.ndarray
    penetration_m: float
    force_E: np.ndarray
    torsion_nm: float = 0.0


@fast_init
@dataclass(frozen=True, slots=True)
class BaseWrench:
    """Wrench at the rod base (F/T sensing frame), true or measured: the F/T sample message.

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


@fast_init
@dataclass(frozen=True, slots=True)
class TactileTruth:
    """Ground truth of a simulated tactile frame, for evaluation only (never for control).

    The GelSight sensor frame S has x to the right and y down the image and z out of the gel
    towards the touched surface (``z_S = z_E``; ``R_E_S = diag(-1, -1, 1)``).

    Attributes
    ----------
    in_contact : bool
    force_S : (3,) ndarray
        Force the surface exerts on the gel, frame S [N] (pressing: negative z).
    torque_nm : float
        Torque the surface exerts on the gel about z_S [N m].
    texture : str
        Texture under the sensor (``"none"`` without contact).
    texture_id : int
        Its index in ``TEXTURE_CLASSES``.
    marker_px : (N, 2) ndarray
        True marker centres (x, y) in the image [px].
    force_saturated : bool
        The normal force exceeded the sensor model's range and was rendered at its limit.
    """

    in_contact: bool
    force_S: np.ndarray
    torque_nm: float
    texture: str
    texture_id: int
    marker_px: np.ndarray
    force_saturated: bool = False


@fast_init
@dataclass(frozen=True, slots=True)
class TactileFrame:
    """One GelSight camera frame, as the onboard stack receives it (no ground truth: a
    simulated camera keeps its ``TactileTruth`` on the plant side, by ``index``).

    Attributes
    ----------
    index : int
        Frame counter since the camera started (gaps mark dropped frames).
    t_capture : float
        Middle of the exposure [s].
    t_available : float
        When the frame reaches the perception code (capture plus latency) [s].
    image : (H, W, 3) ndarray, uint8
        RGB image.
    """

    index: int
    t_capture: float
    t_available: float
    image: np.ndarray


@fast_init
@dataclass(frozen=True, slots=True)
class StateEstimate:
    """A vehicle state estimate made outside the stack (an autopilot's EKF, e.g. PX4 over
    MAVLink), used instead of the stack's own mocap + IMU estimator when
    ``onboard.state_source`` is ``autopilot``.

    Attributes
    ----------
    t_available : float
        When it reached the stack [s].
    state : VehicleState
        The estimate, valid at ``state.t``.
    """

    t_available: float
    state: VehicleState


@fast_init
@dataclass(frozen=True, slots=True)
class PlantStart:
    """What the stack is told before the flight: where the vehicle stands and, with a tactile
    sensor, its no-contact reference frame (on a real vehicle: the first motion-capture fix or
    autopilot estimate on the ground, and a frame taken before take-off).

    Attributes
    ----------
    state : VehicleState
        Pose at rest on the ground (or in the air for scenarios that start hovering) at t = 0.
    tactile_reference : (H, W, 3) ndarray, uint8, or None
        RGB frame of the untouched gel; None without a tactile sensor.
    """

    state: VehicleState
    tactile_reference: np.ndarray | None = None


# ------------------------------------------------------------------ commands (stack -> plant)


@fast_init
@dataclass(frozen=True, slots=True)
class RotorThrustCommand:
    """Rotor thrusts, when the stack runs its own allocation.

    Attributes
    ----------
    t : float
        Time of the controller tick [s].
    thrusts : (n,) ndarray
        Thrust of each rotor [N], within the rotors' bounds; held until the next command.
    """

    t: float
    thrusts: np.ndarray


@fast_init
@dataclass(frozen=True, slots=True)
class WrenchCommand:
    """A body wrench for an autopilot that allocates it to its rotors.

    Attributes
    ----------
    t : float
        Time of the controller tick [s].
    wrench_B : (6,) ndarray
        ``tau'`` = ``[F; M]`` in B about the CoM [N, N m], gravity and Coriolis terms included
        (what the rotors must produce).
    """

    t: float
    wrench_B: np.ndarray


@fast_init
@dataclass(frozen=True, slots=True)
class AttitudeThrustCommand:
    """An attitude and a 3-D thrust for an autopilot that runs the attitude loop and the
    allocation (PX4's fully-actuated offboard setpoint: attitude quaternion + body thrust).

    Attributes
    ----------
    t : float
        Time of the controller tick [s].
    R_W_Bd : (3, 3) ndarray
        Desired attitude.
    omega_d : (3,) ndarray
        Desired body rates in the desired body frame [rad/s].
    thrust_B : (3,) ndarray
        Force the rotors must produce, body frame [N] (the force part of ``tau'``).
    """

    t: float
    R_W_Bd: np.ndarray
    omega_d: np.ndarray
    thrust_B: np.ndarray


Command = RotorThrustCommand | WrenchCommand | AttitudeThrustCommand
