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
            self.int_p = np.array([_clip(i0 + ep0 * dt, lim), _clip(i1 + ep1 * dt, lim), _clip(i2 + ep2 * dt, lim)])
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
            self.int_R = np.array([_clip(j0 + eR0 * dt, lim), _clip(j1 + eR1 * dt, lim), _clip(j2 + eR2 * dt, lim)])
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
