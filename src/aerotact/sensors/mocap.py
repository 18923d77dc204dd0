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

from aerotact import jit
from aerotact.clock import Clock
from aerotact.configbase import BlockConfig
from aerotact.so3 import expm_so3_xyz, expm_so3_xyz_c, quat_to_R, quat_to_R_c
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
        self._noise_a = np.zeros((1, 6))  # the same block as an array (the compiled capture's)
        self._k = 0
        # capture_pose by one compiled call where numba loads; False: through capture
        self.compiled = _pose_c is not None

    _BLOCK = 256  # captures of noise drawn at once

    def _next_noise(self) -> int:
        """This capture's row of the noise block (a new block when it is used up)."""
        k = self._k
        if k == len(self._noise):
            block = self._rng.normal(0.0, self._scales, (self._BLOCK, len(self._scales)))
            self._noise, self._noise_a = block.tolist(), block
            k = 0
        self._k = k + 1
        return k

    def capture_pose(self, t: float, p: np.ndarray, q: np.ndarray) -> None:
        """:meth:`capture` of the true pose given as the CoM position ``p`` (3,) [m] and the body's
        unit quaternion ``q`` (w, x, y, z) at time ``t`` [s], views that are only read (e.g.
        ``World.pose_views``): the same sample, without the whole true state. One compiled call
        where numba loads: ``so3.quat_to_R``'s products, the noise's sums and the rotation
        ``R exp([n]_x)`` as NumPy's product (the same numbers; tests/app/bench/test_equivalence.py)."""
        if _pose_c is None or not self.compiled:
            self.capture(VehicleState(t, np.array(p, dtype=float), quat_to_R(q), _ZERO3, _ZERO3))
            return
        k = self._next_noise() if self._scales else 0
        p_m, R_m = _pose_c(p, q, self._noise_a, k, self._sig_p > 0, self._sig_r > 0)
        self._queue.append(MocapSample(t, t + self.latency_s, p_m, R_m))

    def capture(self, truth: VehicleState) -> None:
        """Take a pose from the true state now; it becomes available after the latency."""
        if self._scales:
            k = self._next_noise()  # (first: it may draw a new block)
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


_ZERO3 = np.zeros(3)


def _pose(p, q, noise, k, noisy_p, noisy_r):  # pragma: no cover - compiled
    """:meth:`MotionCapture.capture_pose`'s numbers: ``R = quat_to_R(q)`` (its products in its
    order), ``p + n_p`` per axis and ``R @ expm_so3_xyz(n_r)`` (NumPy's product: numba's
    ``np.dot`` makes the same BLAS call) with the noise row ``noise[k]`` (position first, where
    each is drawn). Returns new (p (3,), R (3, 3)) arrays."""
    R = quat_to_R_c(q[0], q[1], q[2], q[3])
    p_m = np.empty(3)
    for i in range(3):
        p_m[i] = p[i] + noise[k, i] if noisy_p else p[i]
    if not noisy_r:
        return p_m, R
    j = 3 if noisy_p else 0
    return p_m, np.dot(R, expm_so3_xyz_c(noise[k, j], noise[k, j + 1], noise[k, j + 2]))


_pose_c = jit.njit(_pose)
