"""The controller chain run at the controller rate.

    tau_p = motion(state, setpoint)                  geometric motion control
    tau   = (I - Lambda) tau_p + Lambda tau_f        hybrid selection, eq. (5)
    tau'  = C v + G + tau                            feedback linearization, eq. (1)
    f     = allocate(tau')                           rotor thrusts

This block is pure motion control (``Lambda = 0``); the force branch plugs in through
``force_branch``: any callable ``(state) -> (Lambda (6, 6), tau_f (6,))``, added by the
hybrid motion-force controller.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.geometric import GeometricController
from aerotact.types import AllocationResult, Setpoint, VehicleState
from aerotact.vehicle.allocation import Allocator

__all__ = ["VehicleController", "ForceBranch"]

ForceBranch = Callable[[VehicleState], "tuple[np.ndarray, np.ndarray] | None"]


class VehicleController:
    """Motion control, optional force branch, feedback linearization and allocation.

    Parameters
    ----------
    model : RigidBodyModel
    motion : GeometricController
    allocator : Allocator
    force_branch : ForceBranch, optional
    """

    def __init__(
        self,
        model: RigidBodyModel,
        motion: GeometricController,
        allocator: Allocator,
        force_branch: ForceBranch | None = None,
    ):
        self.model = model
        self.motion = motion
        self.allocator = allocator
        self.force_branch = force_branch
        self._saturated = False
        self.tau = np.zeros(6)
        self.tau_prime = np.zeros(6)

    def update(self, state: VehicleState, sp: Setpoint) -> AllocationResult:
        tau_p = self.motion.update(state, sp, integrate=not self._saturated)
        tau = tau_p
        if self.force_branch is not None:
            branch = self.force_branch(state)
            if branch is not None:
                Lam, tau_f = branch
                # eq. (5): tau = (I - Lambda) tau_p + Lambda tau_f
                tau = tau_p - Lam @ tau_p + Lam @ tau_f
        tau_prime = self.model.linearize(state, tau)
        res = self.allocator.allocate(tau_prime)
        self._saturated = res.saturated
        self.tau, self.tau_prime = tau, tau_prime
        return res
