"""Push mission: take off -> approach the wall along its normal -> contact -> force control
at ``F_ref`` for a set time while holding position in the wall plane -> retreat -> land,
with a safety supervisor. Given several contact points (the texture tour), the vehicle backs
off to the stand-off point after each contact and moves to the next one (TRANSIT) without
landing.

Phases (``Phase``): TAKEOFF, APPROACH, FORCE, RETREAT, LAND, DONE, TRANSIT. The contact event
(from tactile contact detection) ends APPROACH; FORCE ends after ``force_time_s``. The supervisor
aborts to RETREAT when the measured push exceeds ``max_force_n`` (for ``max_force_hold_s``), when contact is lost for
longer than ``contact_loss_s`` during FORCE, or when the force estimate is not finite; the
reason is kept in ``abort_reason``.
"""

from __future__ import annotations

import enum
import math

import numpy as np
from pydantic import Field, model_validator

from aerotact.configbase import BlockConfig, with_fields
from aerotact.control.trajectory import Trajectory, Waypoint
from aerotact.so3 import rpy_to_R
from aerotact.types import Setpoint, VehicleState

__all__ = ["Phase", "MissionConfig", "PushMission"]


class Phase(enum.IntEnum):
    TAKEOFF = 0
    APPROACH = 1
    FORCE = 2
    RETREAT = 3
    LAND = 4
    DONE = 5
    TRANSIT = 6  # between two contacts of a multi-contact mission (appended: logs keep their codes)


class MissionConfig(BlockConfig):
    """Timing and geometry of the push mission."""

    contacts_uv_m: tuple[tuple[float, float], ...] = Field(
        ((0.0, 0.0),), min_length=1,
        description="Where to push on the wall face, in order, without landing between [m]: (u, v) wall-face "
        "coordinates from the wall's pivot (u along the face, v up it; world.wall). One point: the paper's push "
        "flight; several: a tour (the texture tour plans its own from the panels).")
    standoff_m: float = Field(0.25, gt=0, description="Gap between the tip and the wall at the end of the "
                              "approach hover [m]: clear of the wall's ground effect on the rotor disks.")
    approach_speed_m_s: float = Field(0.05, gt=0, description="Speed of the final approach along the normal "
                                      "[m/s]: slow enough that the touch is absorbed by the impedance law.")
    overtravel_m: float = Field(0.015, ge=0, description="How far past the wall surface the approach reference "
                                "aims, to make sure of the contact [m].")
    touch_zone_m: float = Field(0.02, ge=0, description="The approach slows to touch_speed_m_s this far before the "
                                "wall face [m] (0: one speed all the way): more than the wall's position is known to.")
    rebound_s: float = Field(0.5, ge=0, description="A contact lost within this long of the start of force control "
                             "is the touch rebounding (a slow touch in the rotors' wash near the wall), not a wall "
                             "that gave way: the approach resumes at touch_speed_m_s from where the vehicle is [s] "
                             "(0: always hold).")
    touch_speed_m_s: float = Field(0.01, gt=0, description="Speed of the last touch_zone_m of the approach [m/s]. The "
                                   "touch stops the vehicle's momentum along the normal within a few ms, and the "
                                   "spike grows with the speed: on a stiff wall 15.8 N at 0.05 m/s, 14.5 N at 0.02 "
                                   "(docs/safety.md).")
    force_time_s: float = Field(12.0, gt=0, description="Duration of force control [s] (paper: at least 10 s).")
    max_force_n: float = Field(15.0, gt=0, description="Supervisor limit on the measured push [N]: 3 F_ref.")
    max_force_hold_s: float = Field(0.0, ge=0, le=0.5, description="A push above max_force_n must last this long "
                                    "before the mission retreats [s]; 0: the first reading above it. An impact's "
                                    "transient lasts milliseconds (the gel's 4 ms contact time constant); the "
                                    "lab profile's experiments hold 0.02 s (sim/realism.py EXPERIMENT_LAYER).")
    contact_loss_s: float = Field(0.5, gt=0, description="Contact lost for longer than this during force "
                                  "control aborts [s] (15 frames at 30 Hz).")
    hover_s: float = Field(1.0, ge=0, description="Hold before the approach and after the retreat [s].")

    @model_validator(mode="after")
    def _touch_inside_approach(self):
        if self.touch_zone_m >= self.standoff_m:
            raise ValueError(f"touch_zone_m={self.touch_zone_m:g} m must be less than standoff_m={self.standoff_m:g} m "
                             "(the slow touch leg is the end of the approach)")
        if self.touch_speed_m_s > self.approach_speed_m_s:
            raise ValueError(f"touch_speed_m_s={self.touch_speed_m_s:g} must be at most approach_speed_m_s="
                             f"{self.approach_speed_m_s:g} m/s")
        return self

    def approach_s(self) -> float:
        """Least time from the stand-off point to the end of the approach reference, at cruise [s]."""
        fast = self.standoff_m - self.touch_zone_m
        return fast / self.approach_speed_m_s + (self.touch_zone_m + self.overtravel_m) / (
            self.touch_speed_m_s if self.touch_zone_m > 0 else self.approach_speed_m_s)



class PushMission:
    """The mission state machine; produces the motion setpoint and the force-control switch.

    Parameters
    ----------
    config : MissionConfig
    limits : TrajectoryConfig
    start_p : (3,) ndarray
        Start (on the floor) CoM position [m].
    contact_p : (3,) or (N, 3) ndarray
        Target contact point(s) on the wall face [m], visited in order.
    R_world_wall : (3, 3) ndarray
        Wall frame (z into the wall).
    tip_B : (3,) ndarray
        Pad apex in the body frame [m].
    ground_z : float
        CoM height when resting on the floor [m].
    """

    def __init__(self, config, limits, start_p, contact_p, R_world_wall, tip_B, ground_z):
        self.config = config
        self.limits = limits
        n = np.asarray(R_world_wall, dtype=float)[:, 2]
        self.n = n
        # Rod along the wall normal: yaw and pitch from the normal (fully actuated: the body
        # can pitch to meet a tilted wall without translating).
        yaw = math.atan2(n[1], n[0])
        pitch = math.asin(max(-1.0, min(1.0, -n[2])))
        self.rpy_deg = (0.0, math.degrees(pitch), math.degrees(yaw))
        self.R_d = rpy_to_R(0.0, pitch, yaw)
        tip_W = self.R_d @ np.asarray(tip_B, dtype=float)
        pts = np.asarray(contact_p, dtype=float)
        if pts.ndim == 1:
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or not np.all(np.isfinite(pts)):
            raise ValueError(f"contact_p must be (3,) or (N, 3) finite points, got shape {pts.shape}")
        self.contact_points = pts
        self.hover_points = pts - tip_W - config.standoff_m * n
        self.i_contact = 0
        # One entry per contact reached: {"t_force_start", "t_force_end", "contact_p"}.
        self.contacts: list[dict] = []
        self.ground_z = float(ground_z)
        self.start_p = np.asarray(start_p, dtype=float)
        self.phase = Phase.TAKEOFF
        self.t_phase = 0.0
        self.abort_reason = ""
        self.t_force_start = math.nan
        self.t_force_end = math.nan
        self._hold_p = None
        self._lost_since = math.nan
        self._over_since = math.nan
        self._touch_pending = False
        lift = np.array([self.start_p[0], self.start_p[1], self.hover_p[2]])
        self.traj = Trajectory(
            self.start_p,
            [Waypoint(tuple(lift)), Waypoint(tuple(self.hover_p), self.rpy_deg, hold_s=config.hover_s)],
            limits,
        )

    @property
    def contact_p(self) -> np.ndarray:
        """The present (or next) contact point on the wall face [m]."""
        return self.contact_points[self.i_contact]

    @property
    def hover_p(self) -> np.ndarray:
        """Its stand-off point, where the approach starts [m] (CoM position)."""
        return self.hover_points[self.i_contact]

    def _approach_leg(self, t: float, p0: np.ndarray, dist_m: float, speed_m_s: float) -> None:
        """A straight move of ``dist_m`` along the wall normal from ``p0``, at most ``speed_m_s``."""
        lim = with_fields(self.limits, v_max_m_s=speed_m_s)
        goal = np.asarray(p0, dtype=float) + dist_m * self.n
        self.traj = Trajectory(p0, [Waypoint(tuple(goal), self.rpy_deg)], lim, start_rpy_deg=self.rpy_deg, t_start=t)

    def _begin(self, phase: Phase, t: float) -> None:
        self.phase = phase
        self.t_phase = t

    def hold_at(self, p: np.ndarray, t: float | None = None) -> None:
        """In force control, hold ``p`` [m] from now on instead of the contact point (the push was
        released: stay where the vehicle is, neither pulling the pad off the wall nor following a
        wall that gave way). Within ``rebound_s`` of the start of force control (given ``t`` [s])
        the touch rebounded instead: the approach resumes slowly from ``p``."""
        if self.phase != Phase.FORCE:
            return
        p = np.asarray(p, dtype=float)
        c = self.config
        if t is not None and t - self.contacts[-1]["t_force_start"] < c.rebound_s:
            goal = self.hover_p + (c.standoff_m + c.overtravel_m) * self.n
            dist = float((goal - p) @ self.n)
            if dist > 0:
                self.contacts.pop()  # the contact starts again when the pad touches again
                if not self.contacts:
                    self.t_force_start = math.nan
                self._hold_p = None
                self._lost_since = math.nan
                self._touch_pending = False
                self._approach_leg(t, p, dist, c.touch_speed_m_s)
                self._begin(Phase.APPROACH, t)
                return
        self._hold_p = p.copy()

    def abort(self, t: float, reason: str) -> None:
        if self.phase in (Phase.TAKEOFF, Phase.APPROACH, Phase.FORCE, Phase.TRANSIT):
            self.abort_reason = reason
            # In contact the vehicle holds its contact point; otherwise it is on its way (take-off,
            # approach, between contacts): retreat from where the reference is now.
            self._retreat(t, None if self.phase == Phase.FORCE else self.traj.sample(t).p)

    def _retreat(self, t: float, p_now: np.ndarray | None = None) -> None:
        if self.phase == Phase.FORCE:
            self._end_contact(t)
        p0 = self._hold_p if p_now is None else p_now
        if p0 is None:
            p0 = self.hover_p
        lim = self.limits
        self.traj = Trajectory(
            p0,
            [
                Waypoint(tuple(self.hover_p), self.rpy_deg, hold_s=self.config.hover_s),
                Waypoint((self.hover_p[0], self.hover_p[1], self.ground_z + 0.05), (0.0, 0.0, self.rpy_deg[2])),
            ],
            lim,
            start_rpy_deg=self.rpy_deg,
            t_start=t,
        )
        self._begin(Phase.RETREAT, t)

    def _end_contact(self, t: float) -> None:
        if len(self.contacts) == 1:
            self.t_force_end = t  # t_force_start/_end describe the first contact
        self.contacts[-1]["t_force_end"] = t

    def _transit(self, t: float) -> None:
        """Back off along the normal to this contact's stand-off point, then move to the next."""
        self._end_contact(t)
        back = self.hover_p
        self.i_contact += 1
        self.traj = Trajectory(
            self._hold_p,
            [Waypoint(tuple(back), self.rpy_deg), Waypoint(tuple(self.hover_p), self.rpy_deg, hold_s=self.config.hover_s)],
            self.limits,
            start_rpy_deg=self.rpy_deg,
            t_start=t,
        )
        self._hold_p = None
        self._lost_since = math.nan
        self._begin(Phase.TRANSIT, t)

    def update(self, t: float, state: VehicleState, in_contact: bool, push_n: float) -> Setpoint:
        """Advance the state machine; return the setpoint for the motion controller.

        Parameters
        ----------
        t : float
        state : VehicleState
            Estimated state.
        in_contact : bool
            The contact detector's state.
        push_n : float
            Measured push along the normal [N] (non-finite: estimator fault).
        """
        c = self.config
        if self.phase in (Phase.APPROACH, Phase.FORCE):
            if not math.isfinite(push_n):
                self.abort(t, "force estimate not finite")
            elif push_n > c.max_force_n:
                if math.isnan(self._over_since):
                    self._over_since = t
                if t - self._over_since >= c.max_force_hold_s:
                    self.abort(t, f"push {push_n:.1f} N above the limit {c.max_force_n} N"
                               + (f" for {t - self._over_since:.3f} s" if c.max_force_hold_s else ""))
            else:
                self._over_since = math.nan
        if self.phase in (Phase.TAKEOFF, Phase.TRANSIT) and t >= self.traj.end_time:
            # Approach: straight along the normal, slowly, then slower for the touch, aiming a
            # little past the face.
            if c.touch_zone_m > 0:
                self._approach_leg(t, self.hover_p, c.standoff_m - c.touch_zone_m, c.approach_speed_m_s)
                self._touch_pending = True
            else:
                self._approach_leg(t, self.hover_p, c.standoff_m + c.overtravel_m, c.approach_speed_m_s)
            self._begin(Phase.APPROACH, t)
        elif self.phase == Phase.APPROACH:
            if not in_contact and self._touch_pending and t >= self.traj.end_time:
                self._touch_pending = False
                self._approach_leg(t, self.traj.sample(t).p, c.touch_zone_m + c.overtravel_m, c.touch_speed_m_s)
            if in_contact:
                self._touch_pending = False
                self._hold_p = state.p.copy()
                if not self.contacts:
                    self.t_force_start = t
                self.contacts.append({"t_force_start": t, "t_force_end": math.nan,
                                      "contact_p": self.contact_p.tolist()})
                self._begin(Phase.FORCE, t)
            elif t >= self.traj.end_time + 2.0:
                self.abort(t, "no contact at the end of the approach (wall out of reach)")
        elif self.phase == Phase.FORCE:
            if not in_contact:
                if math.isnan(self._lost_since):
                    self._lost_since = t
                elif t - self._lost_since > c.contact_loss_s:
                    self.abort(t, "contact lost during force control")
            else:
                self._lost_since = math.nan
            if self.phase == Phase.FORCE and t - self.contacts[-1]["t_force_start"] >= c.force_time_s:
                if self.i_contact + 1 < len(self.contact_points):
                    self._transit(t)
                else:
                    self._retreat(t)
        elif self.phase == Phase.RETREAT and t >= self.traj.end_time:
            self._begin(Phase.DONE, t)
        if self.phase == Phase.FORCE:
            z = np.zeros(3)
            return Setpoint(t, self._hold_p, z, z, self.R_d, z)
        return self.traj.sample(t)

    @property
    def force_control(self) -> bool:
        return self.phase == Phase.FORCE

    def describe(self) -> dict:
        return {
            "phase": self.phase.name,
            "t_force_start": self.t_force_start,
            "t_force_end": self.t_force_end,
            "abort_reason": self.abort_reason,
            "rpy_deg": self.rpy_deg,
            "hover_p": self.hover_p.tolist(),
            "contacts": [dict(c) for c in self.contacts],
            "contacts_planned": len(self.contact_points),
        }
