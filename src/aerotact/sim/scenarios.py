"""Scenario registry: where the vehicle starts and which reference it flies.

Every scenario is pure motion control (no contact yet). Register new ones with ``register``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aerotact.config import Config
from aerotact.control.trajectory import Trajectory, Waypoint
from aerotact.so3 import rpy_to_R
from aerotact.vehicle.params import VehicleModel

__all__ = ["Scenario", "SCENARIOS", "register", "get_scenario", "ground_height"]

HOVER_POINT = (0.0, 0.0, 1.5)


def ground_height(model: VehicleModel) -> float:
    """CoM height [m] at which the landing feet rest on the floor."""
    air = next(p for p in model.parts if p.name == "airframe")
    return model.config.leg_length_m - float(air.center_m[2]) + 1e-4


@dataclass(frozen=True)
class Scenario:
    """A flight to run.

    Attributes
    ----------
    name, description : str
    duration_s : float
        Default duration [s].
    airborne : bool
        Start hovering at the first reference point with rotors at hover speed (True), or
        resting on the floor with rotors stopped (False).
    reference : callable (Config, start_p) -> Trajectory
    start : callable (Config, VehicleModel) -> (3,) start position
    start_rpy_deg : (3,) tuple
    step : dict, optional
        For step responses: ``{"t_s", "axis", "size_m"}`` used by the step metrics.
    """

    name: str
    description: str
    duration_s: float
    airborne: bool
    reference: Callable[[Config, np.ndarray], Trajectory]
    start: Callable[[Config, VehicleModel], np.ndarray]
    start_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    step: dict = field(default_factory=dict)

    def start_R(self) -> np.ndarray:
        return rpy_to_R(*np.radians(self.start_rpy_deg))


SCENARIOS: dict[str, Scenario] = {}


def register(s: Scenario) -> Scenario:
    if s.name in SCENARIOS:
        raise ValueError(f"scenario {s.name!r} is already registered")
    SCENARIOS[s.name] = s
    return s


def get_scenario(name: str) -> Scenario:
    """Look a scenario up; unknown names raise ``KeyError`` listing the known ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(
            f"unknown scenario {name!r}; known scenarios: {', '.join(sorted(SCENARIOS))}"
        ) from None


def _hover_start(cfg: Config, model: VehicleModel) -> np.ndarray:
    return np.array(HOVER_POINT)


def _ground_start(cfg: Config, model: VehicleModel) -> np.ndarray:
    return np.array([0.0, 0.0, ground_height(model)])


register(
    Scenario(
        name="hover",
        description="Hold position and attitude at 1.5 m with motion-capture noise.",
        duration_s=20.0,
        airborne=True,
        reference=lambda cfg, p0: Trajectory(p0, [], cfg.trajectory),
        start=_hover_start,
    )
)


def _waypoints(cfg: Config, p0: np.ndarray) -> Trajectory:
    z = cfg.trajectory.takeoff_altitude_m
    wps = [
        Waypoint((0.0, 0.0, z), hold_s=1.0),  # takeoff
        Waypoint((1.0, 0.0, z), hold_s=1.0),
        Waypoint((1.0, 1.0, z), (0.0, 0.0, 45.0), hold_s=1.0),
        Waypoint((0.0, 1.0, z + 0.5), (0.0, 0.0, 90.0), hold_s=1.0),
        Waypoint((0.0, 0.0, z), (0.0, 0.0, 0.0), hold_s=1.0),
        Waypoint((0.0, 0.0, 0.6), hold_s=1.0),  # descend towards landing
    ]
    return Trajectory(p0, wps, cfg.trajectory, t_start=0.5)


register(
    Scenario(
        name="waypoints",
        description="Take off from the floor, fly a square with yaw and climb, return, descend.",
        duration_s=25.0,
        airborne=False,
        reference=_waypoints,
        start=_ground_start,
    )
)

STEP_T_S = 2.0

register(
    Scenario(
        name="step",
        description="Hover, then a raw 1 m setpoint step along world y at t = 2 s.",
        duration_s=8.0,
        airborne=True,
        reference=lambda cfg, p0: Trajectory(
            p0,
            [Waypoint(tuple(np.asarray(p0) + [0.0, 1.0, 0.0]), jump=True)],
            cfg.trajectory,
            t_start=STEP_T_S,
        ),
        start=_hover_start,
        step={"t_s": STEP_T_S, "axis": 1, "size_m": 1.0},
    )
)

register(
    Scenario(
        name="pitch_hold",
        description="Hover in place while pitching to 15 deg and holding it (full actuation).",
        duration_s=12.0,
        airborne=True,
        reference=lambda cfg, p0: Trajectory(
            p0, [Waypoint(tuple(p0), (0.0, 15.0, 0.0), hold_s=60.0)], cfg.trajectory, t_start=1.0
        ),
        start=_hover_start,
    )
)
