"""The hybrid motion-force controller (paper eqs. 1, 5-7), run once per controller tick.

    tau_p   = motion(state, setpoint)                   geometric motion control
    u       = force_law(F_meas, e_s, de_s)              impedance + PI along the wall normal
    tau_f   = [R_B_W u n_W; 0]
    tau     = (I - Lambda) tau_p + Lambda tau_f          hybrid selection, eq. (5)
    Lambda  = blockdiag(Lambda', 0_3),   Lambda' = R_B_E diag(0, 0, lambda) R_B_E^T
    tau'    = C v + G + tau                             feedback linearization, eq. (1)
    f       = allocate(tau')                            rotor thrusts

``Lambda'`` selects the end-effector z axis (the rod, pointing into the wall) expressed in the
body frame. The paper writes ``Lambda' = R^B_E diag(0, 0, lambda)``; the projector needs the
rotation on both sides (``R diag(...) R^T``) so that a body-frame vector keeps only its
component along the rod. ``lambda`` in {0, 1}: 0 pure motion control, 1 force control along
the rod, switched by the mission (:meth:`HybridController.engage` / :meth:`release`).
"""

from __future__ import annotations

import numpy as np

from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.force import ForceLaw
from aerotact.control.geometric import GeometricController
from aerotact.types import AllocationResult, Setpoint, VehicleState
from aerotact.vehicle.allocation import Allocator

__all__ = ["selection_matrix", "HybridController"]


def selection_matrix(R_B_E: np.ndarray, lam: float) -> np.ndarray:
    """``Lambda`` (6 x 6) for a selection ``lam`` in [0, 1] along E's z axis."""
    z = np.asarray(R_B_E, dtype=float)[:, 2]
    L = np.zeros((6, 6))
    L[:3, :3] = lam * np.outer(z, z)
    return L


class HybridController:
    """Motion control, the force law along the wall normal, the selection, feedback
    linearization and allocation (see module docstring).

    Parameters
    ----------
    model : RigidBodyModel
    motion : GeometricController
    law : ForceLaw
    allocator : Allocator
    R_B_E : (3, 3) ndarray
        End-effector axes in the body frame.
    n_W : (3,) ndarray or None
        Wall normal into the wall, W (None: no wall, motion control only).
    dt : float
        Controller period [s].
    """

    def __init__(self, model: RigidBodyModel, motion: GeometricController, law: ForceLaw, allocator: Allocator,
                 R_B_E: np.ndarray, n_W: np.ndarray | None, dt: float):
        self.model = model
        self.motion = motion
        self.law = law
        self.allocator = allocator
        self.R_B_E = np.asarray(R_B_E, dtype=float)
        self.n_W = None if n_W is None else np.asarray(n_W, dtype=float)
        self.dt = float(dt)
        self.lam = 0.0
        self.p_op = np.zeros(3)
        self.u = 0.0
        self._saturated = False
        self.tau = np.zeros(6)
        self.tau_prime = np.zeros(6)
        self._lam_key: tuple | None = None
        self._Lam: np.ndarray | None = None

    def _selection(self) -> np.ndarray:
        """``selection_matrix(R_B_E, lam)``, kept while both stay the same (read-only)."""
        key = (self.lam, self.R_B_E.tobytes())
        if key != self._lam_key:
            self._Lam = selection_matrix(self.R_B_E, self.lam)
            self._Lam.flags.writeable = False
            self._lam_key = key
        return self._Lam

    @property
    def engaged(self) -> bool:
        return self.lam != 0.0

    def engage(self, state: VehicleState) -> None:
        """lambda = 1 at the present position (the operating point of the impedance), bumpless:
        the force law starts from the push the motion controller was giving (last tick's
        ``tau`` along the normal)."""
        if self.n_W is None:
            raise ValueError("force control needs a wall: the controller was built without one (n_W=None)")
        u0 = max(0.0, float(self.n_W @ (state.R @ self.tau[:3])))
        self.lam = 1.0
        self.p_op = state.p.copy()
        self.law.engage(u0)

    def release(self) -> None:
        """lambda = 0: the normal axis goes back to motion control, whose position integral
        starts again (what it held against the wall is no motion error)."""
        self.lam = 0.0
        self.motion.reset_position_integral()

    def update(self, state: VehicleState, sp: Setpoint, F_meas: float = 0.0) -> AllocationResult:
        """One tick: the rotor thrusts for the estimated ``state``, the motion reference ``sp``
        and, in force control, the measured push ``F_meas`` along the wall normal [N]."""
        tau_p = self.motion.update(state, sp, integrate=not self._saturated)
        tau = tau_p
        if self.lam != 0.0:
            n = self.n_W
            # e_s = n . (p_op - p): position error from the operating point along the normal
            e_s = float(n @ (self.p_op - state.p))
            e_s_dot = -float(n @ state.v)
            u = self.law.update(self.dt, F_meas, e_s, e_s_dot)
            self.u = u
            # tau_f = [R_B_W F_f; 0], F_f = u n (world)
            tau_f = np.concatenate([state.R.T @ (u * n), np.zeros(3)])
            Lam = self._selection()
            # eq. (5): tau = (I - Lambda) tau_p + Lambda tau_f
            tau = tau_p - Lam @ tau_p + Lam @ tau_f
        tau_prime = self.model.linearize(state, tau)
        res = self.allocator.allocate(tau_prime)
        self._saturated = res.saturated
        self.tau, self.tau_prime = tau, tau_prime
        return res
