"""Geometric motion controller for a fully-actuated multirotor.

Position and attitude are tracked independently (the vehicle need not tilt to translate).
For the linearized dynamics ``M v_dot = tau`` the controller returns ``tau_p = M v_dot_des``:

    e_p = p - p_d,  e_v = v - v_d
    a_des = a_d - K_p e_p - K_v e_v - K_i int(e_p)            (world, bounded)
    V_dot_des = R^T a_des - Omega x V                          (body; R^T p_ddot = V_dot + Omega x V)
    e_R = 1/2 vee(R_d^T R - R^T R_d),  e_W = Omega - R^T R_d Omega_d
    Omega_dot_des = -K_R e_R - K_W e_W - K_RI int(e_R)        (Lee, Leok, McClamroch 2010)
    tau_p = [m V_dot_des;  J Omega_dot_des]

Gains follow from a natural frequency and damping ratio per loop (``K_p = w^2``,
``K_v = 2 zeta w``), so they are independent of mass and inertia. The integrators are bounded
and frozen while allocation saturates (anti-windup).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from aerotact import jit
from aerotact.configbase import BlockConfig
from aerotact.control.dynamics import RigidBodyModel
from aerotact.so3 import cross
from aerotact.types import Setpoint, VehicleState

__all__ = ["MotionControlConfig", "GeometricController"]


class MotionControlConfig(BlockConfig):
    """Geometric motion controller (position and attitude independently) after feedback
    linearization; gains are set by natural frequency and damping of the closed loop."""

    pos_omega_rad_s: float = Field(3.0, gt=0, description="Position loop natural frequency.")
    pos_zeta: float = Field(0.95, gt=0, description="Position loop damping ratio.")
    pos_ki_s: float = Field(
        0.3, ge=0, description="Integral rate relative to the P term (K_i = ki_s * K_p) [1/s]."
    )
    pos_int_limit_m_s2: float = Field(
        1.0, ge=0, description="Bound on the integral term's acceleration (anti-windup)."
    )
    acc_limit_xy_m_s2: float = Field(
        2.5,
        gt=0,
        description="Bound on the horizontal feedback acceleration: the vehicle level at hover "
        "can make about 12.4 N (2.8 m/s^2) sideways within its thrust bounds.",
    )
    acc_limit_z_m_s2: float = Field(
        5.0, gt=0, description="Bound on the vertical feedback acceleration."
    )
    int_zone_m: float = Field(
        0.1,
        gt=0,
        description="The position integrator runs only while |e_p| is below this (integrator "
        "separation: large steps are handled by P-D, the integral trims small offsets).",
    )
    att_omega_rad_s: float = Field(18.0, gt=0, description="Attitude loop natural frequency.")
    att_zeta: float = Field(0.9, gt=0, description="Attitude loop damping ratio.")
    att_ki_s: float = Field(0.5, ge=0, description="Attitude integral rate relative to K_R [1/s].")
    att_int_limit_rad_s2: float = Field(
        2.0, ge=0, description="Bound on the attitude integral's angular acceleration."
    )


def _vee_skew(A: np.ndarray) -> np.ndarray:
    # vee(A - A^T) / 2 without forming the difference matrix.
    return 0.5 * np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])


class GeometricController:
    """Motion controller returning ``tau_p`` (body frame, about the CoM).

    Parameters
    ----------
    model : RigidBodyModel
    config : MotionControlConfig
    dt : float
        Controller period [s] (the integrators' step).
    """

    def __init__(self, model: RigidBodyModel, config: MotionControlConfig, dt: float):
        if not dt > 0:
            raise ValueError(f"dt={dt} must be > 0 s")
        self.model = model
        self.config = config
        c = config
        self.dt = float(dt)
        self.K_p = c.pos_omega_rad_s**2
        self.K_v = 2.0 * c.pos_zeta * c.pos_omega_rad_s
        self.K_i = c.pos_ki_s * self.K_p
        self.K_R = c.att_omega_rad_s**2
        self.K_W = 2.0 * c.att_zeta * c.att_omega_rad_s
        self.K_RI = c.att_ki_s * self.K_R
        # Scalars read on every tick, cached off the (pydantic) config.
        self._int_zone2 = c.int_zone_m**2
        self._int_lim_p = c.pos_int_limit_m_s2 / self.K_i if self.K_i > 0 else 0.0
        self._int_lim_R = c.att_int_limit_rad_s2 / self.K_RI if self.K_RI > 0 else 0.0
        self._a_xy = c.acc_limit_xy_m_s2
        self._a_z = c.acc_limit_z_m_s2
        self.int_p = np.zeros(3)
        self.int_R = np.zeros(3)
        self.e_p = np.zeros(3)
        self.e_R = np.zeros(3)
        self.a_des = np.zeros(3)
        # one compiled call per tick (``_update``) where numba loads; False: the Python path, the
        # reference (the products with matrices differ at the rounding level: plain-order sums
        # there, BLAS here)
        self.compiled = _update_c is not None
        self._k = np.array([self.model.m, self.dt, self.K_p, self.K_v, self.K_i, self.K_R, self.K_W, self.K_RI,
                            self._int_zone2, self._int_lim_p, self._int_lim_R, self._a_xy, self._a_z])

    def reset(self) -> None:
        """Zero both integrators."""
        self.int_p[:] = 0.0
        self.int_R[:] = 0.0

    def reset_position_integral(self) -> None:
        """Zero the position integrator (when force control hands the normal axis back: what it
        wound up against the wall is no motion error)."""
        self.int_p[:] = 0.0

    def update(self, state: VehicleState, sp: Setpoint, integrate: bool = True) -> np.ndarray:
        """Return ``tau_p`` (6,) [N, N m] for the linearized dynamics.

        Parameters
        ----------
        state : VehicleState
            Estimated state.
        sp : Setpoint
            Motion reference.
        integrate : bool
            False freezes the integrators (allocation saturated last tick).
        """
        if self.compiled:
            tau, self.e_p, self.e_R, self.a_des = _update_c(
                state.p, state.v, state.R, state.omega, sp.p, sp.v, sp.a, sp.R, sp.omega, self.int_p, self.int_R,
                self.model.J, self._k, bool(integrate))
            return tau
        return self._update_python(state, sp, integrate)

    def _update_python(self, state: VehicleState, sp: Setpoint, integrate: bool = True) -> np.ndarray:
        """:meth:`update` in Python floats and NumPy products (the compiled update's reference)."""
        m, J = self.model.m, self.model.J
        R, Om = state.R, state.omega
        dt = self.dt
        # Elementwise work on 3-vectors runs in Python floats: the same operations, in the same
        # order, as the array expressions in the comments (NumPy's per-call cost on three numbers
        # was most of this method); products with matrices stay NumPy's.
        # e_p = p - p_d,  e_v = v - v_d
        e_p = state.p - sp.p
        ep0, ep1, ep2 = e_p.tolist()
        v0, v1, v2 = state.v.tolist()
        w0, w1, w2 = sp.v.tolist()
        ev0, ev1, ev2 = v0 - w0, v1 - w1, v2 - w2
        if integrate and self.K_i > 0 and float(e_p @ e_p) < self._int_zone2:
            # int_p = clip(int_p + e_p dt, -lim, lim)
            lim = self._int_lim_p
            i0, i1, i2 = self.int_p.tolist()
            self.int_p[:] = (_clip(i0 + ep0 * dt, lim), _clip(i1 + ep1 * dt, lim), _clip(i2 + ep2 * dt, lim))
        i0, i1, i2 = self.int_p.tolist()
        # a_fb = -K_p e_p - K_v e_v - K_i int_p
        Kp, Kv, Ki = self.K_p, self.K_v, self.K_i
        f0 = -Kp * ep0 - Kv * ev0 - Ki * i0
        f1 = -Kp * ep1 - Kv * ev1 - Ki * i1
        f2 = -Kp * ep2 - Kv * ev2 - Ki * i2
        # Bound the feedback acceleration within what the thrust bounds allow (horizontal
        # direction preserved, vertical separately).
        n_xy = math.hypot(f0, f1)
        if n_xy > self._a_xy:
            k = self._a_xy / n_xy
            f0 *= k
            f1 *= k
        if abs(f2) > self._a_z:
            f2 = math.copysign(self._a_z, f2)
        d0, d1, d2 = sp.a.tolist()
        a_des = np.array([d0 + f0, d1 + f1, d2 + f2])
        Rt = R.T
        # V_dot_des = R^T a_des - Omega x (R^T v)
        o0, o1, o2 = Om.tolist()
        b0, b1, b2 = (Rt @ a_des).tolist()
        u0, u1, u2 = (Rt @ state.v).tolist()
        V0, V1, V2 = b0 - (o1 * u2 - o2 * u1), b1 - (o2 * u0 - o0 * u2), b2 - (o0 * u1 - o1 * u0)

        RdtR = sp.R.T @ R
        # e_R = vee(RdtR - RdtR^T) / 2
        (_, r01, r02), (r10, _, r12), (r20, r21, _) = RdtR.tolist()
        eR0, eR1, eR2 = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
        # e_W = Omega - R^T R_d Omega_d, with R^T R_d = (R_d^T R)^T
        c0, c1, c2 = (RdtR.T @ sp.omega).tolist()
        eW0, eW1, eW2 = o0 - c0, o1 - c1, o2 - c2
        if integrate and self.K_RI > 0:
            lim = self._int_lim_R
            j0, j1, j2 = self.int_R.tolist()
            self.int_R[:] = (_clip(j0 + eR0 * dt, lim), _clip(j1 + eR1 * dt, lim), _clip(j2 + eR2 * dt, lim))
        j0, j1, j2 = self.int_R.tolist()
        # W_dot_des = -K_R e_R - K_W e_W - K_RI int_R
        KR, KW, KRI = self.K_R, self.K_W, self.K_RI
        W_dot_des = np.array([-KR * eR0 - KW * eW0 - KRI * j0, -KR * eR1 - KW * eW1 - KRI * j1,
                              -KR * eR2 - KW * eW2 - KRI * j2])
        self.e_p, self.e_R, self.a_des = e_p, np.array([eR0, eR1, eR2]), a_des
        # tau_p = [m V_dot_des; J W_dot_des]
        return np.array([m * V0, m * V1, m * V2, *(J @ W_dot_des).tolist()])


def _clip(x: float, lim: float) -> float:
    """``np.minimum(np.maximum(x, -lim), lim)`` for one float, ties and NaN as NumPy's (which
    return the second argument on a tie, and a NaN first argument)."""
    lo = -lim
    y = x if (x > lo or x != x) else lo
    return y if (y < lim or y != y) else lim


def _update(p, v, R, Om, pd, vd, ad, Rd, Omd, int_p, int_R, J, k, integrate):  # pragma: no cover - compiled
    """:meth:`GeometricController.update` in one compiled call: ``tau_p`` (6,) and ``e_p``,
    ``e_R``, ``a_des`` (3,); the integrators ``int_p``, ``int_R`` are advanced in place. ``k``:
    m, dt, K_p, K_v, K_i, K_R, K_W, K_RI, int_zone^2, the two integral bounds, the xy and z
    acceleration bounds. The scalar steps are the Python path's; the products with R, R_d and J
    are sums in index order."""
    m, dt, Kp, Kv, Ki, KR, KW, KRI = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7]
    zone2, lim_p, lim_R, a_xy, a_z = k[8], k[9], k[10], k[11], k[12]
    e_p = np.empty(3)
    ev = np.empty(3)
    for i in range(3):
        e_p[i] = p[i] - pd[i]
        ev[i] = v[i] - vd[i]
    if integrate and Ki > 0 and e_p[0] * e_p[0] + e_p[1] * e_p[1] + e_p[2] * e_p[2] < zone2:
        for i in range(3):
            int_p[i] = _clip_c(int_p[i] + e_p[i] * dt, lim_p)
    f = np.empty(3)
    for i in range(3):
        f[i] = -Kp * e_p[i] - Kv * ev[i] - Ki * int_p[i]
    n_xy = math.hypot(f[0], f[1])
    if n_xy > a_xy:
        s = a_xy / n_xy
        f[0] *= s
        f[1] *= s
    if abs(f[2]) > a_z:
        f[2] = math.copysign(a_z, f[2])
    a_des = np.empty(3)
    for i in range(3):
        a_des[i] = ad[i] + f[i]
    # b = R^T a_des, u = R^T v (body)
    b = np.empty(3)
    u = np.empty(3)
    for i in range(3):
        b[i] = R[0, i] * a_des[0] + R[1, i] * a_des[1] + R[2, i] * a_des[2]
        u[i] = R[0, i] * v[0] + R[1, i] * v[1] + R[2, i] * v[2]
    V0 = b[0] - (Om[1] * u[2] - Om[2] * u[1])
    V1 = b[1] - (Om[2] * u[0] - Om[0] * u[2])
    V2 = b[2] - (Om[0] * u[1] - Om[1] * u[0])
    # E = R_d^T R
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = Rd[0, i] * R[0, j] + Rd[1, i] * R[1, j] + Rd[2, i] * R[2, j]
    e_R = np.empty(3)
    e_R[0] = 0.5 * (E[2, 1] - E[1, 2])
    e_R[1] = 0.5 * (E[0, 2] - E[2, 0])
    e_R[2] = 0.5 * (E[1, 0] - E[0, 1])
    # e_W = Omega - E^T Omega_d
    eW = np.empty(3)
    for i in range(3):
        eW[i] = Om[i] - (E[0, i] * Omd[0] + E[1, i] * Omd[1] + E[2, i] * Omd[2])
    if integrate and KRI > 0:
        for i in range(3):
            int_R[i] = _clip_c(int_R[i] + e_R[i] * dt, lim_R)
    Wd = np.empty(3)
    for i in range(3):
        Wd[i] = -KR * e_R[i] - KW * eW[i] - KRI * int_R[i]
    tau = np.empty(6)
    tau[0] = m * V0
    tau[1] = m * V1
    tau[2] = m * V2
    for i in range(3):
        tau[3 + i] = J[i, 0] * Wd[0] + J[i, 1] * Wd[1] + J[i, 2] * Wd[2]
    return tau, e_p, e_R, a_des


_clip_c = jit.njit(_clip)
_update_c = jit.njit(_update) if _clip_c is not None else None
