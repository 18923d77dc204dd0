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

from aerotact import jit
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
        # linearize by one compiled call (``_linearize``) where numba loads; False: Python floats
        # and NumPy's products (the reference; R^T v and J Omega differ at the rounding level)
        self.compiled = _linearize_c is not None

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
        if self.compiled:
            t = tau if type(tau) is np.ndarray and tau.dtype == np.float64 else np.asarray(tau, dtype=float)
            return _linearize_c(R, state.v, state.omega, self.J, self.m, self.m * self.g, t)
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


def _linearize(R, v, w, J, m, mg, tau):  # pragma: no cover - compiled
    """:meth:`RigidBodyModel.linearize` in one compiled call (``R^T v`` and ``J Omega`` as sums
    in index order)."""
    vx = R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2]
    vy = R[0, 1] * v[0] + R[1, 1] * v[1] + R[2, 1] * v[2]
    vz = R[0, 2] * v[0] + R[1, 2] * v[1] + R[2, 2] * v[2]
    wx, wy, wz = w[0], w[1], w[2]
    hx = J[0, 0] * wx + J[0, 1] * wy + J[0, 2] * wz
    hy = J[1, 0] * wx + J[1, 1] * wy + J[1, 2] * wz
    hz = J[2, 0] * wx + J[2, 1] * wy + J[2, 2] * wz
    out = np.empty(6)
    out[0] = m * (wy * vz - wz * vy) + mg * R[2, 0] + tau[0]
    out[1] = m * (wz * vx - wx * vz) + mg * R[2, 1] + tau[1]
    out[2] = m * (wx * vy - wy * vx) + mg * R[2, 2] + tau[2]
    out[3] = wy * hz - wz * hy + tau[3]
    out[4] = wz * hx - wx * hz + tau[4]
    out[5] = wx * hy - wy * hx + tau[5]
    return out


_linearize_c = jit.njit(_linearize)
