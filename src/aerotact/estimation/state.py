"""Vehicle state estimator: motion-capture pose fused with the IMU.

Translation: per axis a linear Kalman filter on ``x = [p, v]`` with the accelerometer as the
input, ``p+ = p + v dt + a dt^2 / 2``, ``v+ = v + a dt``, where ``a = R f_imu + g`` is the
measured world acceleration; process noise is white acceleration of std ``q``. Mocap positions
arrive late by their latency: the innovation is formed against the state buffered at the
capture time and the correction applied to the present state with the same gain (the
standard approximation for a small, known delay). All three axes share one covariance because
their noises are equal, which keeps the filter a few scalar operations per tick.

Attitude: the gyro is integrated on SO(3) and pulled towards the mocap attitude (propagated
over the latency with the gyro) by a complementary gain. Angular velocity is the gyro.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from pydantic import Field

from aerotact import jit
from aerotact.configbase import BlockConfig
from aerotact.so3 import expm_so3, expm_so3_xyz, expm_so3_xyz_c
from aerotact.types import ImuSample, MocapSample, VehicleState

__all__ = ["EstimatorConfig", "StateEstimator"]


class EstimatorConfig(BlockConfig):
    """Vehicle state estimator: mocap pose fused with the IMU."""

    accel_process_noise_m_s2: float = Field(
        0.5, gt=0, description="Unmodelled acceleration std for the position/velocity filter."
    )
    attitude_gain: float = Field(
        0.2, gt=0, le=1, description="Complementary-filter gain pulling the gyro attitude to mocap."
    )
    mocap_pos_noise_m: float | None = Field(
        None, ge=0, description="Mocap position noise std, the filter's measurement noise [m]; null: the "
        "motion-capture model's (sensors.mocap.pos_noise_m), derived in aerotact.onboard.derive."
    )


class StateEstimator:
    """Mocap + IMU state estimator, stepped at the controller rate.

    Parameters
    ----------
    config : EstimatorConfig
    dt : float
        Controller period [s].
    pos_noise_m : float
        Mocap position noise std [m] (the measurement noise of the filter).
    gravity : float
        [m/s^2].
    initial : VehicleState
        Initial state (e.g. the first mocap pose at rest).
    """

    def __init__(
        self,
        config: EstimatorConfig,
        dt: float,
        pos_noise_m: float,
        gravity: float,
        initial: VehicleState,
    ):
        self.dt = dt
        self._g = np.array([0.0, 0.0, -gravity])
        self._q = config.accel_process_noise_m_s2**2
        self._r = max(pos_noise_m, 1e-5) ** 2
        self._k_att = config.attitude_gain
        self.p = initial.p.copy()
        self.v = initial.v.copy()
        self.R = initial.R.copy()
        self.omega = initial.omega.copy()
        self.t = initial.t
        # Shared 2x2 covariance of [p, v] per axis, kept as Python floats (p00, p01, p10, p11):
        # a few scalar operations per tick, which NumPy scalars or 2x2 arrays made several
        # times dearer (``P`` gives it as an array).
        self._Pf = (1e-4, 0.0, 0.0, 1e-2)
        dt2 = dt * dt
        self._F = np.array([[1.0, dt], [0.0, 1.0]])
        self._Q = self._q * np.array([[dt2 * dt2 / 4, dt2 * dt / 2], [dt2 * dt / 2, dt2]])
        self._Qf = (float(self._Q[0, 0]), float(self._Q[0, 1]), float(self._Q[1, 1]))
        self._n_corr = 0
        self.innovation_m = 0.0
        self._hist: collections.deque[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = (
            collections.deque(maxlen=64)
        )
        # the vector and matrix steps of a prediction and a correction by one compiled call each
        # (``_propagate``, ``_correct``) where numba loads; False: Python floats and NumPy
        # products (the reference; the products differ at the rounding level)
        self.compiled = _propagate_c is not None

    @property
    def P(self) -> np.ndarray:
        """Covariance of ``[p, v]`` per axis (2, 2) [m^2, m^2/s, m^2/s^2] (a new array)."""
        p00, p01, p10, p11 = self._Pf
        return np.array([[p00, p01], [p10, p11]])

    @P.setter
    def P(self, P) -> None:
        (p00, p01), (p10, p11) = np.asarray(P, dtype=float).tolist()
        self._Pf = (p00, p01, p10, p11)

    def predict(self, imu: ImuSample) -> None:
        """Propagate one controller period with the IMU reading taken now."""
        dt = self.dt
        if self.compiled:
            self.p, self.v, self.R = _propagate_c(self.p, self.v, self.R, imu.accel, imu.gyro, self._g, dt)
        else:
            # (elementwise work on 3-vectors in Python floats: the same operations in the same
            # order as the array expressions in the comments, without NumPy's per-call cost)
            # a_W = R f + g;  p += v dt + dt^2 / 2 a_W;  v += a_W dt
            a0, a1, a2 = (self.R @ imu.accel + self._g).tolist()
            p0, p1, p2 = self.p.tolist()
            v0, v1, v2 = self.v.tolist()
            c = 0.5 * dt * dt
            self.p = np.array([p0 + v0 * dt + c * a0, p1 + v1 * dt + c * a1, p2 + v2 * dt + c * a2])
            self.v = np.array([v0 + a0 * dt, v1 + a1 * dt, v2 + a2 * dt])
            self.R = self.R @ expm_so3(imu.gyro * dt)
        self.omega = imu.gyro
        self.t = imu.t
        # P = F P F^T + Q with F = [[1, dt], [0, 1]], written out (2x2, per tick)
        a, b, _, d = self._Pf
        q00, q01, q11 = self._Qf
        p00 = a + 2 * dt * b + dt * dt * d + q00
        p01 = b + dt * d + q01
        self._Pf = (p00, p01, p01, d + q11)
        self._hist.append((imu.t, self.p, self.v, self.R))

    def correct(self, z: MocapSample) -> None:
        """Fuse a (late) mocap pose."""
        p_then, R_then = self._state_at(z.t_capture)
        p00, p01, p10, p11 = self._Pf
        # S = P00 + r,  K = P[:, 0] / S,  P -= K P[0]^T  (in Python floats, see predict)
        S = p00 + self._r
        k0, k1 = p00 / S, p10 / S
        if self.compiled:
            self.p, self.v, self.R, self.innovation_m = _correct_c(self.p, self.v, self.R, p_then, R_then, z.p, z.R,
                                                                   k0, k1, self._k_att)
            self._Pf = (p00 - k0 * p00, p01 - k0 * p01, p10 - k1 * p00, p11 - k1 * p01)
            self._renormalise()
            return
        y = z.p - p_then
        self.innovation_m = math.sqrt(float(y @ y))  # for the supervisor: a jump is a biased fix
        y0, y1, y2 = y.tolist()
        p0, p1, p2 = self.p.tolist()
        v0, v1, v2 = self.v.tolist()
        self.p = np.array([p0 + k0 * y0, p1 + k0 * y1, p2 + k0 * y2])
        self.v = np.array([v0 + k1 * y0, v1 + k1 * y1, v2 + k1 * y2])
        self._Pf = (p00 - k0 * p00, p01 - k0 * p01, p10 - k1 * p00, p11 - k1 * p01)
        # Attitude: the correction seen at capture time applies unchanged now (body frame):
        # phi = vee(E - E^T) / 2 of E = R_then^T R_z, times the gain
        (_, e01, e02), (e10, _, e12), (e20, e21, _) = (R_then.T @ z.R).tolist()
        k = self._k_att
        self.R = self.R @ expm_so3_xyz(k * (0.5 * (e21 - e12)), k * (0.5 * (e02 - e20)), k * (0.5 * (e10 - e01)))
        self._renormalise()

    def _renormalise(self) -> None:
        self._n_corr += 1
        if self._n_corr % 1000 == 0:  # remove accumulated rounding from the product
            U, _, Vt = np.linalg.svd(self.R)
            self.R = U @ Vt

    def _state_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position and attitude estimated for time ``t``: the buffered state at the last tick
        before it, moved on with its velocity to ``t`` (captures fall between ticks)."""
        for tk, pk, vk, Rk in reversed(self._hist):
            if tk <= t + 1e-9:
                return pk + vk * (t - tk), Rk
        if self._hist:
            tk, pk, vk, Rk = self._hist[0]
            return pk + vk * (t - tk), Rk
        return self.p, self.R

    def state(self) -> VehicleState:
        return VehicleState(self.t, self.p.copy(), self.R.copy(), self.v.copy(), self.omega.copy())


def _expm_times(R, x, y, z):  # pragma: no cover - compiled
    """``R exp([(x, y, z)]_x)``: ``so3.expm_so3_xyz`` compiled (the same bits), the product as
    sums in index order."""
    E = expm_so3_xyz_c(x, y, z)
    R1 = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R1[i, j] = R[i, 0] * E[0, j] + R[i, 1] * E[1, j] + R[i, 2] * E[2, j]
    return R1


def _correct(p, v, R, p_then, R_then, zp, zR, k0, k1, k_att):  # pragma: no cover - compiled
    """:meth:`StateEstimator.correct`'s state step in one compiled call -> new (p, v, R) and the
    innovation's norm [m]: the Python path's scalar steps; ``R_then^T R_z``, ``y . y`` and the
    attitude product as sums in index order."""
    y = np.empty(3)
    for i in range(3):
        y[i] = zp[i] - p_then[i]
    innovation = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
    p1 = np.empty(3)
    v1 = np.empty(3)
    for i in range(3):
        p1[i] = p[i] + k0 * y[i]
        v1[i] = v[i] + k1 * y[i]
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = R_then[0, i] * zR[0, j] + R_then[1, i] * zR[1, j] + R_then[2, i] * zR[2, j]
    R1 = _expm_times_c(R, k_att * (0.5 * (E[2, 1] - E[1, 2])), k_att * (0.5 * (E[0, 2] - E[2, 0])),
                       k_att * (0.5 * (E[1, 0] - E[0, 1])))
    return p1, v1, R1, innovation


def _propagate(p, v, R, accel, gyro, g, dt):  # pragma: no cover - compiled
    """:meth:`StateEstimator.predict`'s state step in one compiled call -> new (p, v, R): the
    scalar steps of the Python path (``expm_so3_xyz`` itself among them); ``R f`` and
    ``R exp([w dt]_x)`` as sums in index order."""
    c = 0.5 * dt * dt
    p1 = np.empty(3)
    v1 = np.empty(3)
    for i in range(3):
        a = (R[i, 0] * accel[0] + R[i, 1] * accel[1] + R[i, 2] * accel[2]) + g[i]
        p1[i] = p[i] + v[i] * dt + c * a
        v1[i] = v[i] + a * dt
    return p1, v1, _expm_times_c(R, gyro[0] * dt, gyro[1] * dt, gyro[2] * dt)


_expm_times_c = jit.njit(_expm_times)  # (jit.njit is None where numba does not load: so are these)
_propagate_c = jit.njit(_propagate)
_correct_c = jit.njit(_correct)
