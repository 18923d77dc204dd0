"""Flight-controller IMU: the ideal gyro and accelerometer from the physics plus white noise
(``ImuConfig``), read at the controller rate."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from aerotact.configbase import BlockConfig
from aerotact.types import ImuSample

__all__ = ["ImuConfig", "Imu"]


class ImuConfig(BlockConfig):
    """Flight-controller IMU (MPU-9250 class on a Pixracer), sampled at the control rate."""

    gyro_noise_rad_s: float = Field(
        0.002, ge=0, description="Gyro noise std per sample (0.01 dps/sqrt(Hz) at 300 Hz)."
    )
    accel_noise_m_s2: float = Field(
        0.035, ge=0, description="Accelerometer noise std per sample (300 ug/sqrt(Hz) at 300 Hz)."
    )


class Imu:
    """Adds sensor noise to ideal IMU readings.

    Parameters
    ----------
    config : ImuConfig
    rng : numpy.random.Generator
        Owned by the IMU from here on (its noise is drawn in blocks, see ``read``).
    """

    _BLOCK = 512  # readings of noise drawn at once

    def __init__(self, config: ImuConfig, rng: np.random.Generator):
        self.config = config
        self._rng = rng
        # The six standard normals of each reading are drawn a block of readings at a time:
        # the same numbers as one draw per reading (NumPy fills arrays from the stream in
        # order), without the generator's per-call cost at the controller rate. Anything else
        # drawing from the generator would see its stream advanced by up to a block.
        self._noise: list[list[float]] = []
        self._k = 0

    def read(self, ideal: ImuSample) -> ImuSample:
        c = self.config
        k = self._k
        if k == len(self._noise):
            self._noise = self._rng.normal(0.0, 1.0, (self._BLOCK, 6)).tolist()
            k = 0
        self._k = k + 1
        n0, n1, n2, n3, n4, n5 = self._noise[k]
        sg, sa = c.gyro_noise_rad_s, c.accel_noise_m_s2
        # gyro + sigma_g n[:3], accel + sigma_a n[3:], per axis in Python floats (the same
        # products and sums as the array expressions)
        g0, g1, g2 = np.asarray(ideal.gyro, dtype=float).tolist()
        a0, a1, a2 = np.asarray(ideal.accel, dtype=float).tolist()
        return ImuSample(
            ideal.t,
            np.array([g0 + sg * n0, g1 + sg * n1, g2 + sg * n2]),
            np.array([a0 + sa * n3, a1 + sa * n4, a2 + sa * n5]),
        )
