"""Vehicle block: tilted-rotor geometry, the effectiveness matrix ``B``, control allocation
(body wrench -> rotor thrusts -> rotor speeds, with saturation), and the motor model.

In: desired body wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` in B about the CoM, at the controller rate.
Out: rotor thrusts [N] and speeds [rad/s]; the motor model turns speed commands into thrusts at
the physics rate.
"""

from aerotact.vehicle.allocation import Allocator
from aerotact.vehicle.motor import MotorModel
from aerotact.vehicle.params import VehicleModel, effectiveness_matrix

__all__ = ["Allocator", "MotorModel", "VehicleModel", "effectiveness_matrix"]
