"""Smooth reference trajectories: takeoff, hover, waypoints, steps.

A trajectory is a start pose and a list of ``Waypoint``s. Each move is a straight line in
position and a linear blend in roll-pitch-yaw, timed by the minimum-jerk profile

    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = (t - t0) / T,

whose peaks are ``max s_dot = 1.875 / T`` and ``max s_ddot = 5.7735 / T^2``; ``T`` is the
shortest duration that keeps speed, acceleration and angular rate within their limits. A move
with ``jump=True`` is a step: the reference changes at once (a raw setpoint step).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from aerotact.configbase import BlockConfig
from aerotact.so3 import euler_rates_to_body, rpy_to_R
from aerotact.types import Setpoint

__all__ = ["TrajectoryConfig", "Waypoint", "Trajectory"]


class TrajectoryConfig(BlockConfig):
    """Limits of the smooth reference trajectories (takeoff, waypoints, landing)."""

    v_max_m_s: float = Field(1.0, gt=0, description="Speed limit [m/s]: indoor flight in a motion-capture "
                             "space, a few metres across.")
    a_max_m_s2: float = Field(1.5, gt=0, description="Acceleration limit [m/s^2]: well inside the ~2.8 m/s^2 "
                              "the vehicle can make sideways at hover (control.motion.acc_limit_xy_m_s2).")
    yaw_rate_max_rad_s: float = Field(0.8, gt=0, description="Yaw-rate limit [rad/s].")
    takeoff_altitude_m: float = Field(1.5, gt=0, description="Take-off height of the waypoints scenario [m] (the "
                                      "push mission climbs to its contact's height): the wall's panels are at 1.5 m "
                                      "(world.wall).")

_S_DOT_PEAK = 1.875
_S_DDOT_PEAK = 5.773502691896258  # 10 / sqrt(3)


@dataclass(frozen=True)
class Waypoint:
    """A target pose and how to get there.

    Attributes
    ----------
    p : (3,) tuple
        Target CoM position in W [m].
    rpy_deg : (3,) tuple
        Target roll, pitch, yaw [deg] (ZYX).
    hold_s : float
        Time to hold the target after reaching it [s].
    jump : bool
        Step to the target at once instead of a smooth move.
    """

    p: tuple[float, float, float]
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hold_s: float = 0.0
    jump: bool = False

    def __post_init__(self) -> None:
        vals = (*self.p, *self.rpy_deg, self.hold_s)
        if len(self.p) != 3 or len(self.rpy_deg) != 3 or not all(map(math.isfinite, vals)):
            raise ValueError(f"waypoint must have finite 3-vectors p and rpy_deg, got {self}")
        if self.hold_s < 0:
            raise ValueError(f"waypoint hold_s={self.hold_s} must be >= 0")
        if abs(self.rpy_deg[0]) >= 80 or abs(self.rpy_deg[1]) >= 80:
            raise ValueError(f"waypoint roll/pitch {self.rpy_deg[:2]} deg must stay within +-80 deg")


@dataclass(frozen=True)
class _Segment:
    t0: float
    T: float
    p0: np.ndarray
    p1: np.ndarray
    e0: np.ndarray
    e1: np.ndarray


class Trajectory:
    """Piecewise minimum-jerk reference.

    Parameters
    ----------
    start_p : (3,) array_like
        Initial position [m].
    waypoints : list of Waypoint
    limits : TrajectoryConfig
    start_rpy_deg : (3,) array_like
        Initial roll, pitch, yaw [deg].
    t_start : float
        Time at which the first move begins [s].
    """

    def __init__(
        self,
        start_p,
        waypoints: list[Waypoint],
        limits: TrajectoryConfig | None = None,
        start_rpy_deg=(0.0, 0.0, 0.0),
        t_start: float = 0.0,
    ):
        lim = limits or TrajectoryConfig()
        p = np.asarray(start_p, dtype=float)
        e = np.radians(np.asarray(start_rpy_deg, dtype=float))
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"start_p must be a finite 3-vector, got {start_p!r}")
        t = float(t_start)
        self._segs: list[_Segment] = []
        self._holds: list[tuple[float, np.ndarray, np.ndarray]] = [(-math.inf, p, e)]
        for wp in waypoints:
            p1 = np.asarray(wp.p, dtype=float)
            e1 = np.radians(np.asarray(wp.rpy_deg, dtype=float))
            if wp.jump:
                T = 0.0
            else:
                D = float(np.linalg.norm(p1 - p))
                A = float(np.max(np.abs(e1 - e)))
                T = max(
                    _S_DOT_PEAK * D / lim.v_max_m_s,
                    math.sqrt(_S_DDOT_PEAK * D / lim.a_max_m_s2),
                    _S_DOT_PEAK * A / lim.yaw_rate_max_rad_s,
                )
            self._segs.append(_Segment(t, T, p, p1, e, e1))
            t += T
            self._holds.append((t, p1, e1))
            t += wp.hold_s
            p, e = p1, e1
        self.end_time = t
        self._starts = [s.t0 for s in self._segs]
        # Per segment, as Python floats: p0, p1 - p0, e0, e1 - e0 (the differences the
        # reference's array expressions took on every sample)
        self._seg_f = [(s.p0.tolist(), (s.p1 - s.p0).tolist(), s.e0.tolist(), (s.e1 - s.e0).tolist())
                       for s in self._segs]
        self._hold_times = [h[0] for h in self._holds]
        # Holding setpoints are constant: build their arrays once (read-only, shared).
        z = np.zeros(3)
        z.flags.writeable = False
        self._hold_sp = []
        for _, hp, he in self._holds:
            P, R = hp.copy(), rpy_to_R(*he)
            P.flags.writeable = False
            R.flags.writeable = False
            self._hold_sp.append((P, R))
        self._zero = z

    @property
    def arrival_s(self) -> float:
        """When the last move ends [s] (before the last waypoint's hold)."""
        return float(self._hold_times[-1]) if len(self._hold_times) > 1 else float("-inf")

    def sample(self, t: float) -> Setpoint:
        """The reference at time ``t`` [s]."""
        i = bisect.bisect_right(self._starts, t) - 1
        if i >= 0:
            s = self._segs[i]
            if s.T > 0 and t < s.t0 + s.T:
                tau = (t - s.t0) / s.T
                t2, t3 = tau * tau, tau * tau * tau
                sv = 10 * t3 - 15 * t3 * tau + 6 * t3 * t2
                sd = (30 * t2 - 60 * t3 + 30 * t2 * t2) / s.T
                sdd = (60 * tau - 180 * t2 + 120 * t3) / (s.T * s.T)
                # p = p0 + sv dp, v = sd dp, a = sdd dp, e = e0 + sv de per axis (Python floats:
                # the array expressions' operations)
                (p0, p1, p2), (d0, d1, d2), (e0, e1, e2), (f0, f1, f2) = self._seg_f[i]
                e = (e0 + sv * f0, e1 + sv * f1, e2 + sv * f2)
                R = rpy_to_R(*e)
                om = euler_rates_to_body(e, (sd * f0, sd * f1, sd * f2))
                return Setpoint(t, np.array([p0 + sv * d0, p1 + sv * d1, p2 + sv * d2]),
                                np.array([sd * d0, sd * d1, sd * d2]), np.array([sdd * d0, sdd * d1, sdd * d2]), R, om)
        # Holding: the latest target reached by time t.
        j = bisect.bisect_right(self._hold_times, t) - 1
        P, R = self._hold_sp[max(j, 0)]
        z = self._zero
        return Setpoint(t, P, z, z, R, z)
