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

from aerotact import jit
from aerotact.control import dynamics, geometric
from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.force import ForceLaw
from aerotact.control.geometric import GeometricController
from aerotact.types import AllocationResult, Setpoint, VehicleState
from aerotact.vehicle import allocation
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
        # the tick as one compiled call (``_tick``) where numba loads, while the motion
        # controller and the model run their compiled paths: the same operations as the blocks'
        # calls, NumPy's products by BLAS as there (bit for bit); False: the blocks' own calls
        self.compiled = _tick_c is not None
        law_c = law.config
        self._k_law = np.array([self.dt, law_c.F_ref_n, law_c.K_sp, law_c.K_sd, law_c.K_fp, law_c.K_fi,
                                law_c.int_limit_n, law_c.u_min_n, law_c.u_max_n])
        self._k_alloc = np.array([model.m, model.m * model.g, allocator.f_min, allocator.f_max,
                                  allocator.f_min - allocation._EPS, allocator.f_max + allocation._EPS])
        self._n = np.zeros(3) if self.n_W is None else np.ascontiguousarray(self.n_W)
        # The selection as the compiled tick takes it: a writeable copy of the cached one (numba
        # compiles read-only arrays as a type of their own, and a deep copy of the stack, as
        # warm_up makes, turns them writeable: one type for both); zeros until force control.
        self._Lam_w = np.zeros((6, 6))

    def _selection(self) -> np.ndarray:
        """``selection_matrix(R_B_E, lam)``, kept while both stay the same (read-only)."""
        key = (self.lam, self.R_B_E.tobytes())
        if key != self._lam_key:
            self._Lam = selection_matrix(self.R_B_E, self.lam)
            self._Lam_w = self._Lam.copy()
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
        if self.compiled and self.motion.compiled and self.model.compiled:
            return self._update_compiled(state, sp, F_meas)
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

    def _update_compiled(self, state: VehicleState, sp: Setpoint, F_meas: float) -> AllocationResult:
        """:meth:`update` by one compiled call; a wrench that is not finite, or thrusts outside
        their bounds, go on to :meth:`Allocator.allocate` (its error; its saturated modes)."""
        mo, law = self.motion, self.law
        force = self.lam != 0.0
        if force:
            self._selection()  # (unread without force control)
        tau, tau_prime, f, mo.e_p, mo.e_R, mo.a_des, u, I, law_sat, exact = _tick_c(
            state.p, state.v, state.R, state.omega, sp.p, sp.v, sp.a, sp.R, sp.omega, mo.int_p, mo.int_R, mo.model.J,
            mo._k, not self._saturated, force, self._n, self.p_op, self._Lam_w, self._k_law, law.I, float(F_meas),
            self._k_alloc, self.allocator.B_inv)
        if force:
            law.I, law.u, law.saturated = I, u, law_sat
            self.u = u
        self.tau, self.tau_prime = tau, tau_prime
        if exact:
            self._saturated = False
            return AllocationResult(f, tau_prime, False, 1.0, "exact")
        res = self.allocator.allocate(tau_prime)
        self._saturated = res.saturated
        return res


def _tick(p, v, R, Om, pd, vd, ad, Rd, Omd, int_p, int_R, J, k_motion, integrate, force, n, p_op, Lam, k_law, I,
          F_meas, k_alloc, B_inv):  # pragma: no cover - compiled
    """:meth:`HybridController.update` in one compiled call: the geometric controller's and the
    linearization's compiled steps, the force law in its Python float order, NumPy's products
    (``n . x``, ``R^T x``, ``Lambda x``, ``B^-1 w``) by BLAS as NumPy runs them, and the
    allocation's exact case. ``k_law``: dt, F_ref, K_sp, K_sd, K_fp, K_fi, the integral bound,
    u_min, u_max; ``k_alloc``: m, m g, f_min, f_max, f_min - eps, f_max + eps. The integrators
    ``int_p``, ``int_R`` advance in place.

    Returns (tau, tau', thrusts, e_p, e_R, a_des, u, I, law saturated, exact): ``exact`` False
    where tau' is not finite or the thrusts leave their bounds (the caller allocates again)."""
    tau_p, e_p, e_R, a_des = _motion_c(p, v, R, Om, pd, vd, ad, Rd, Omd, int_p, int_R, J, k_motion, integrate)
    tau = tau_p
    u = 0.0
    law_sat = False
    if force:
        d = np.empty(3)
        for i in range(3):
            d[i] = p_op[i] - p[i]
        e_s = np.dot(n, d)
        e_s_dot = -np.dot(n, v)
        # ForceLaw.update
        dt, F_ref, K_sp, K_sd, K_fp, K_fi = k_law[0], k_law[1], k_law[2], k_law[3], k_law[4], k_law[5]
        lim, u_min, u_max = k_law[6], k_law[7], k_law[8]
        e_f = F_meas - F_ref
        u_raw = F_ref + K_sp * e_s + K_sd * e_s_dot - K_fp * e_f - I
        lo = u_raw if u_raw > u_min else u_min  # max(u_min, u) as Python's
        u = lo if lo < u_max else u_max  # min(u_max, .)
        law_sat = u != u_raw
        if not law_sat:
            a = I + K_fi * e_f * dt
            a = a if a < lim else lim  # min(lim, a)
            I = a if a > -lim else -lim  # max(-lim, .)
        un = np.empty(3)
        for i in range(3):
            un[i] = u * n[i]
        b = np.dot(R.T, un)
        tau_f = np.zeros(6)
        for i in range(3):
            tau_f[i] = b[i]
        x = np.dot(Lam, tau_p)
        y = np.dot(Lam, tau_f)
        tau = np.empty(6)
        for i in range(6):
            tau[i] = tau_p[i] - x[i] + y[i]
    tau_prime = _linearize_c(R, v, Om, J, k_alloc[0], k_alloc[1], tau)
    exact = True
    for i in range(6):
        if not np.isfinite(tau_prime[i]):
            exact = False
    f = np.dot(B_inv, tau_prime) if exact else np.zeros(6)
    if exact:
        f_lo = f[0]
        f_hi = f[0]
        for i in range(1, 6):
            f_lo = min(f_lo, f[i])
            f_hi = max(f_hi, f[i])
        f_min, f_max = k_alloc[2], k_alloc[3]
        exact = f_lo >= k_alloc[4] and f_hi <= k_alloc[5]
        if exact and (f_lo < f_min or f_hi > f_max):  # rounding only: np.minimum(np.maximum(f, lo), hi)
            for i in range(6):
                g = f[i] if f[i] >= f_min else f_min
                f[i] = g if g <= f_max else f_max
    return tau, tau_prime, f, e_p, e_R, a_des, u, I, law_sat, exact


_motion_c, _linearize_c = geometric._update_c, dynamics._linearize_c
_tick_c = jit.njit(_tick) if _motion_c is not None and _linearize_c is not None else None
