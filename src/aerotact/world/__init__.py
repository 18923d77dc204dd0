"""World block: the only code that touches MuJoCo.

Builds an MJCF from the configs (vehicle with its inertia, rod with an F/T site at its base,
GelSight dome pad at the tip, floor, wall), steps the physics at the base tick, applies rotor
thrusts and drag torques along each tilted axis, and exposes named accessors: vehicle state,
IMU readings, the true base wrench and the tip contact.
"""

from aerotact.world.mjcf import build_mjcf
from aerotact.world.world import World

__all__ = ["World", "build_mjcf"]
