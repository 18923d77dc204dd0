"""Contact force at the tip from each sensor, in the end-effector frame E [N].

Both give the force the surface exerts on the pad, ``F_c``, in E (z along the rod, out of
the tip; pushing a wall straight ahead gives ``F_c,z < 0``).

F/T at the rod base. Newton for the rod assembly (rod + GelSight, mass ``m_r``, centre of
mass ``r`` from the vehicle's CoM):

    m_r a_r = F_ft + m_r g + F_c      =>      F_c = m_r (a_r - g) - F_ft

with ``F_ft`` the force the vehicle exerts on the assembly (the sensor's reading) and
``a_r - g`` the specific force at the assembly's CoM, from the IMU at the vehicle's CoM:
``f_r = f_imu + Omega x (Omega x r)`` (the angular-acceleration term ``Omega_dot x r`` is not
measured and left out; in force control it is small). This compensates the rod and GelSight
weight (through the attitude in ``f_imu``) and their inertia.

Tactile: the estimator gives the force in the sensor frame S; ``F_E = R_E_S F_S``.
"""

from __future__ import annotations

import numpy as np

from aerotact.sensors.gelsight.camera import R_E_S
from aerotact.so3 import cross
from aerotact.types import BaseWrench, ImuSample

__all__ = ["FtCompensator", "tactile_to_E"]


class FtCompensator:
    """F/T reading -> contact force in E.

    Parameters
    ----------
    rod_mass_kg : float
        Mass on the sensor's tool side [kg].
    rod_com_B : (3,) ndarray
        Its centre of mass relative to the vehicle's CoM, body frame [m].
    R_B_E : (3, 3) ndarray
        End-effector (= F/T) axes in the body frame.
    """

    def __init__(self, rod_mass_kg: float, rod_com_B: np.ndarray, R_B_E: np.ndarray):
        self.m = float(rod_mass_kg)
        self.r = np.asarray(rod_com_B, dtype=float)
        self.R_E_B = np.asarray(R_B_E, dtype=float).T

    def contact_force(self, ft: BaseWrench, imu: ImuSample) -> np.ndarray:
        w = imu.gyro
        # F_c = m_r (f_imu + Omega x (Omega x r)) - F_ft, in E
        f_r = imu.accel + cross(w, cross(w, self.r))
        return self.m * (self.R_E_B @ f_r) - ft.force


def tactile_to_E(force_S: np.ndarray) -> np.ndarray:
    """Tactile force (sensor frame S) in the end-effector frame E."""
    return R_E_S @ np.asarray(force_S, dtype=float)
