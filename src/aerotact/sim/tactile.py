"""Glue between the world and the simulated GelSight camera: gathers the messages the camera
needs (tip contact, texture under it, poses, sliding velocity) at a capture tick."""

from __future__ import annotations

from aerotact.sensors.gelsight.camera import GelSightCamera
from aerotact.world.world import World

__all__ = ["capture_tactile"]


def capture_tactile(world: World, camera: GelSightCamera) -> None:
    """Expose one tactile frame now, from the world's present contact state."""
    t = world.time
    contact = world.tip_contact()
    if contact is None or contact.other != "wall":
        camera.capture(t)
        return
    surface = world.surface_at(contact.point)
    tip, R_W_E = world.tip_pose()
    _, R_wall = world.wall_frame()
    camera.capture(
        t,
        contact,
        surface.texture,
        surface.local_m,
        R_W_E,
        R_wall,
        tip,
        world.tip_velocity(),
    )
