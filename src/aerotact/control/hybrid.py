"""Hybrid motion-force selection (paper eqs. 5-7) and the force branch for the controller.

    tau     = (I - Lambda) tau_p + Lambda tau_f
    Lambda  = blockdiag(Lambda', 0_3),   Lambda' = R_B_E diag(0, 0, lambda) R_B_E^T
    tau_f   = [R_B_W F_f; 0]

``Lambda'`` selects the end-effector z axis (the rod, pointing into the wall) expressed in the
body frame. The paper writes ``Lambda' = R^B_E diag(0, 0, lambda)``; the projector needs the
rotation on both sides (``R diag(...) R^T``) so that a body-frame vector keeps only its
component along the rod. ``lambda`` in {0, 1}: 0 pure motion control, 1 force control along
the rod. ``F_f`` is the force law's push along the wall normal, ``u z_W``.
"""

from __future__ import annotations

import numpy as np

from aerotact.control.force import ForceLaw
from aerotact.types import VehicleState

__all__ = ["selection_matrix", "HybridForceBranch"]


def selection_matrix(R_B_E: np.ndarray, lam: float) -> np.ndarray:
    """``Lambda`` (6 x 6) for a selection ``lam`` in [0, 1] along E's z axis."""
    z = np.asarray(R_B_E, dtype=float)[:, 2]
    L = np.zeros((6, 6))
    L[:3, :3] = lam * np.outer(z, z)
    return L


class HybridForceBranch:
    """Force branch plugged into ``VehicleController``: returns ``(Lambda, tau_f)`` while
    force control is engaged, None otherwise.

    Parameters
    ----------
    law : ForceLaw
    R_B_E : (3, 3) ndarray
    R_world_wall : (3, 3) ndarray
        Wall frame (z into the wall).
    """

    def __init__(self, law: ForceLaw, R_B_E: np.ndarray, R_world_wall: np.ndarray):
        self.law = law
        self.R_B_E = np.asarray(R_B_E, dtype=float)
        self.n_W = np.asarray(R_world_wall, dtype=float)[:, 2]
        self.lam = 0.0
        self.F_meas = 0.0
        self.p_op = np.zeros(3)
        self.dt = 0.0
        self.u = 0.0

    def engage(self, state: VehicleState, u0: float, dt: float) -> None:
        """Switch to force control (lambda = 1) at the present position, bumpless from ``u0``."""
        self.lam = 1.0
        self.p_op = state.p.copy()
        self.dt = dt
        self.law.engage(u0)

    def release(self) -> None:
        self.lam = 0.0

    def __call__(self, state: VehicleState):
        if self.lam == 0.0:
            return None
        n = self.n_W
        e_s = float(n @ (self.p_op - state.p))
        e_s_dot = -float(n @ state.v)
        u = self.law.update(self.dt, self.F_meas, e_s, e_s_dot)
        self.u = u
        # tau_f = [R_B_W F_f; 0], F_f = u n (world)
        tau_f = np.concatenate([state.R.T @ (u * n), np.zeros(3)])
        return selection_matrix(self.R_B_E, self.lam), tau_f
