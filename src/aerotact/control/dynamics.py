"""Rigid-body model of eq. (1) and its feedback linearization.

Paper, eq. (1): ``M v_dot + C v + G = tau' + tau_c`` with the body twist ``v = [V; Omega]``,

    M = diag(m I, J),   C v = [m Omega x V;  Omega x (J Omega)],   G = [m R_B_I g e_z; 0].

(The paper writes the rotational Coriolis block as ``-J [Omega]_x``; the term it stands for
is the Euler term ``Omega x J Omega = -[J Omega]_x Omega``, which is what we compute.) With
``g > 0`` and ``e_z`` up, ``G`` is the force that cancels gravity in the body frame.
Feedback linearization: ``tau' = C v + G + tau`` turns eq. (1) into ``M v_dot = tau + tau_c``.
"""

from __future__ import annotations

import numpy as np

from aerotact.so3 import cross
from aerotact.types import VehicleState

__all__ = ["RigidBodyModel"]


class RigidBodyModel:
    """Mass, inertia and gravity of the vehicle for the controller.

    Parameters
    ----------
    mass_kg : float
    inertia_kgm2 : (3, 3) ndarray
        About the CoM, body axes.
    gravity : float
        [m/s^2], positive.
    """

    def __init__(self, mass_kg: float, inertia_kgm2: np.ndarray, gravity: float = 9.81):
        if not mass_kg > 0:
            raise ValueError(f"mass_kg must be > 0, got {mass_kg}")
        J = np.asarray(inertia_kgm2, dtype=float)
        if J.shape != (3, 3) or np.any(np.linalg.eigvalsh(0.5 * (J + J.T)) <= 0):
            raise ValueError(f"inertia_kgm2 must be a symmetric positive-definite 3x3, got {J}")
        self.m = float(mass_kg)
        self.J = J
        self.g = float(gravity)
        self.M = np.block([[self.m * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), J]])

    def coriolis(self, V_B: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """``C v``: ``[m Omega x V; Omega x J Omega]`` [N, N m]."""
        return np.concatenate([self.m * cross(omega, V_B), cross(omega, self.J @ omega)])

    def gravity_wrench(self, R_W_B: np.ndarray) -> np.ndarray:
        """``G = [m R_B_W g e_z; 0]``: the body wrench that balances gravity [N, N m]."""
        return np.concatenate([self.m * self.g * R_W_B[2], np.zeros(3)])

    def linearize(self, state: VehicleState, tau: np.ndarray) -> np.ndarray:
        """Feedback linearization ``tau' = C v + G + tau`` (body wrench to allocate).

        Same as ``coriolis(R^T v, omega) + gravity_wrench(R) + tau``, written out in scalars
        because it runs on every controller tick.
        """
        R = state.R
        # (Python floats: the same products as on NumPy scalars, and ``+ tau`` per element)
        vx, vy, vz = (R.T @ state.v).tolist()
        wx, wy, wz = state.omega.tolist()
        hx, hy, hz = (self.J @ state.omega).tolist()
        m, mg = self.m, self.m * self.g
        gx, gy, gz = R[2].tolist()
        t0, t1, t2, t3, t4, t5 = np.asarray(tau, dtype=float).tolist()
        return np.array(
            [
                m * (wy * vz - wz * vy) + mg * gx + t0,
                m * (wz * vx - wx * vz) + mg * gy + t1,
                m * (wx * vy - wy * vx) + mg * gz + t2,
                wy * hz - wz * hy + t3,
                wz * hx - wx * hz + t4,
                wx * hy - wy * hx + t5,
            ]
        )
