"""Motion capture: pose of the vehicle at its own rate, with latency and noise.

Rate, latency and noise come from ``MocapConfig`` (OptiTrack class: 100-240 Hz, a few ms,
sub-mm). Position noise is white Gaussian per axis; attitude noise is a white rotation vector
applied on the right (body frame).
"""

from __future__ import annotations

import collections
import math

import numpy as np
from pydantic import Field

from aerotact.clock import Clock
from aerotact.configbase import BlockConfig
from aerotact.so3 import expm_so3_xyz
from aerotact.types import MocapSample, VehicleState

__all__ = ["MocapConfig", "MotionCapture"]


class MocapConfig(BlockConfig):
    """Motion capture (OptiTrack class): pose of the vehicle body."""

    rate_hz: int = Field(240, gt=0, description="Pose rate (OptiTrack Prime: 100-240 Hz).")
    latency_s: float = Field(0.005, ge=0, description="Capture-to-controller latency (a few ms).")
    pos_noise_m: float = Field(0.0002, ge=0, description="Position noise std (sub-mm).")
    att_noise_deg: float = Field(0.05, ge=0, description="Attitude noise std per axis.")


class MotionCapture:
    """Pose sensor.

    Parameters
    ----------
    config : MocapConfig
    clock : Clock
        Checks that the rate divides the physics rate and the latency is whole ticks.
    rng : numpy.random.Generator
    """

    def __init__(self, config: MocapConfig, clock: Clock, rng: np.random.Generator):
        self.config = config
        self.rate_hz = config.rate_hz
        self.divisor = clock.divisor(config.rate_hz, "mocap")
        self.latency_ticks = clock.ticks(config.latency_s, "mocap.latency_s")
        self.latency_s = self.latency_ticks * clock.dt
        self._rng = rng
        self._sig_p = config.pos_noise_m
        self._sig_r = math.radians(config.att_noise_deg)
        self._queue: collections.deque[MocapSample] = collections.deque()
        # Per capture the generator gives 3 position normals (when sigma_p > 0), then 3 for the
        # attitude (when sigma_r > 0), drawn a block of captures at a time: the same numbers,
        # each ``0 + sigma z`` as its own draw computes it (NumPy fills arrays from the stream
        # in order), without the per-call cost. The generator belongs to this sensor.
        self._scales = [self._sig_p] * 3 * (self._sig_p > 0) + [self._sig_r] * 3 * (self._sig_r > 0)
        self._noise: list[list[float]] = []
        self._k = 0

    _BLOCK = 256  # captures of noise drawn at once

    def capture(self, truth: VehicleState) -> None:
        """Take a pose from the true state now; it becomes available after the latency."""
        if self._scales:
            k = self._k
            if k == len(self._noise):
                self._noise = self._rng.normal(0.0, self._scales, (self._BLOCK, len(self._scales))).tolist()
                k = 0
            self._k = k + 1
            n = self._noise[k]
        if self._sig_p > 0:
            # p + noise per axis in Python floats (the array sum's additions)
            p0, p1, p2 = np.asarray(truth.p, dtype=float).tolist()
            p = np.array([p0 + n[0], p1 + n[1], p2 + n[2]])
        else:
            p = truth.p.copy()
        if self._sig_r > 0:
            j = 3 if self._sig_p > 0 else 0
            R = truth.R @ expm_so3_xyz(n[j], n[j + 1], n[j + 2])
        else:
            R = truth.R
        self._queue.append(MocapSample(truth.t, truth.t + self.latency_s, p, R))

    def pending(self, t: float) -> bool:
        """Whether a sample has become available by time ``t``."""
        q = self._queue
        return bool(q) and q[0].t_available <= t + 1e-9

    def available(self, t: float) -> list[MocapSample]:
        """The samples that have become available by time ``t``, oldest first (each once)."""
        out = []
        q = self._queue
        while q and q[0].t_available <= t + 1e-9:
            out.append(q.popleft())
        return out

    def poll(self, t: float) -> MocapSample | None:
        """The newest sample available at time ``t`` (older ones are dropped), or None."""
        got = self.available(t)
        return got[-1] if got else None
