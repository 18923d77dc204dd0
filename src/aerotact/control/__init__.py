"""Control block.

In: estimated vehicle state and the motion reference (``Setpoint``) at the controller rate.
Out: the body wrench ``tau'`` [N, N m] for allocation.

- ``trajectory``: smooth references (takeoff, hover, waypoints; bounded v and a), steps.
- ``geometric``: motion controller for the fully-actuated vehicle; position and attitude
  tracked independently; outputs ``tau_p`` for the linearized dynamics ``M v_dot = tau``.
- ``dynamics``: the model of eq. (1) and feedback linearization ``tau' = C v + G + tau``.
- ``pipeline``: motion control -> (selection matrix seam) -> feedback linearization.
"""

from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.geometric import GeometricController
from aerotact.control.pipeline import VehicleController
from aerotact.control.trajectory import Trajectory, Waypoint

__all__ = ["GeometricController", "RigidBodyModel", "Trajectory", "VehicleController", "Waypoint"]
