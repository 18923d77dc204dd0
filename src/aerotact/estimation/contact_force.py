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

from collections import deque

import numpy as np
from pydantic import Field

from aerotact.configbase import BlockConfig
from aerotact.smallvec import all_finite, floats
from aerotact.types import BaseWrench, ImuSample
from aerotact.vehicle.params import R_E_S

__all__ = ["FtTareConfig", "FtCompensator", "FtTare", "tactile_to_E"]


class FtTareConfig(BlockConfig):
    """When and how the compensated F/T is re-zeroed (``FtTare``)."""

    retare: bool = Field(True, description="Re-tare on the free flight before each contact, for every force "
                         "source that uses the F/T (what a practitioner does before touching anything); false: "
                         "only the tare before take-off, as a sensor left alone drifts.")
    window_s: float = Field(1.0, gt=0, description="Free flight averaged for the tare [s].")
    guard_s: float = Field(0.3, ge=0, description="Left out around contacts [s]: the contact detector reacts a "
                           "frame or two after the touch, and the gel lets go slowly.")
    drift_n_sqrt_s: float | None = Field(
        None, ge=0, description="The sensor's bias random walk, for the tare's uncertainty [N/sqrt(s)]; null: "
        "the F/T sensor model's (sensors.ft.bias_walk_n_sqrt_s).")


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
        self._r = tuple(self.r.tolist())
        self.R_E_B = np.asarray(R_B_E, dtype=float).T

    def contact_force(self, ft: BaseWrench, imu: ImuSample) -> np.ndarray:
        """``F_c`` in E [N] from the F/T reading ``ft`` and the IMU sample taken with it."""
        return self.contact_force_of(floats(ft.force, 3), imu)

    def contact_force_of(self, force: list[float], imu: ImuSample) -> np.ndarray:
        """:meth:`contact_force` of the F/T force given as three Python floats [N]."""
        # F_c = m_r (f_imu + Omega x (Omega x r)) - F_ft, in E; the elementwise work in Python
        # floats (the operations of so3.cross twice and of the array expressions), the
        # rotation NumPy's
        w0, w1, w2 = floats(imu.gyro, 3)
        r0, r1, r2 = self._r
        d0, d1, d2 = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0
        c0, c1, c2 = w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0
        a0, a1, a2 = floats(imu.accel, 3)
        g0, g1, g2 = (self.R_E_B @ np.array([a0 + c0, a1 + c1, a2 + c2])).tolist()
        f0, f1, f2 = force
        m = self.m
        return np.array([m * g0 - f0, m * g1 - f1, m * g2 - f2])


def tactile_to_E(force_S: np.ndarray) -> np.ndarray:
    """Tactile force (sensor frame S) in the end-effector frame E."""
    return R_E_S @ np.asarray(force_S, dtype=float)


class FtTare:
    """Re-zero the compensated F/T force against the free flight just before each contact.

    The sensor is tared before take-off, but its bias drifts (``sensors/ft.py``); what a
    practitioner does before touching anything is tare it again. Here the contact force is
    zero whenever the tactile sensor sees no contact, so the compensated F/T reading of
    those moments is its bias. ``update`` keeps the readings of the last ``window_s`` of
    free flight, leaving out the ``guard_s`` before each contact (the contact detector
    reacts a frame or two after the touch) and after it (the gel lets go slowly). At the
    contact event ``freeze`` takes their mean as the new zero (``value``) and reports its
    uncertainty: the standard error of the mean plus the drift since the samples' centre
    (a light touch that lasts before the contact event leaves older free flight, and a
    larger uncertainty).

    Parameters
    ----------
    window_s : float
        Free flight averaged [s].
    guard_s : float
        Left out around contacts [s].
    drift_n_sqrt_s : float
        The sensor's bias random walk [N / sqrt(s)] (for the uncertainty).
    """

    def __init__(self, window_s: float = 1.0, guard_s: float = 0.3, drift_n_sqrt_s: float = 0.05):
        if not (window_s > 0 and guard_s >= 0 and drift_n_sqrt_s >= 0):
            raise ValueError(f"window_s={window_s} must be > 0, guard_s={guard_s} and "
                             f"drift_n_sqrt_s={drift_n_sqrt_s} >= 0")
        self.window_s, self.guard_s, self.drift = float(window_s), float(guard_s), float(drift_n_sqrt_s)
        self._buf: deque[tuple[float, np.ndarray]] = deque()
        self._t_contact = -np.inf
        self.value = np.zeros(3)
        self.std = np.zeros(3)
        self.t_value = 0.0
        self.tares = 0

    def update(self, t: float, force_E: np.ndarray, touching: bool) -> None:
        """One compensated F/T reading in E [N] at ``t`` [s] and whether the gel is touched
        then (``ContactDetector.touching``)."""
        if touching:
            self._t_contact = t
            while self._buf and self._buf[-1][0] > t - self.guard_s:
                self._buf.pop()
        elif t - self._t_contact > self.guard_s and force_E is not None:
            f = np.array(force_E, dtype=float)
            if all_finite(f):
                self._buf.append((t, f))
        # the last window_s of free flight, however long ago (up to guard_s of it is dropped
        # again if a touch follows)
        if self._buf:
            newest = self._buf[-1][0]
            while self._buf[0][0] < newest - self.guard_s - self.window_s:
                self._buf.popleft()

    def freeze(self, t: float) -> bool:
        """Take the buffered free flight as the new zero at ``t`` (the readings are used up:
        the next tare needs free flight after this contact). Returns False, and keeps the old
        zero with its uncertainty grown by the drift since, when fewer than 10 readings are
        left: a contact that follows the last within about ``2 guard_s``, or the detector
        flickering out and back in during one contact."""
        samples = [(ts, f) for ts, f in self._buf if ts <= t - self.guard_s]
        if len(samples) < 10:
            self.std = np.sqrt(self.std**2 + self.drift**2 * max(t - self.t_value, 0.0))
            self.t_value = t
            return False
        F = np.asarray([f for _, f in samples])
        t_mid = float(np.mean([ts for ts, _ in samples]))
        self._buf.clear()
        self.value = F.mean(axis=0)
        sem2 = F.var(axis=0, ddof=1) / len(F)
        self.std = np.sqrt(sem2 + self.drift**2 * max(t - t_mid, 0.0))
        self.t_value = t
        self.tares += 1
        return True
