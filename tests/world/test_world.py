import math

import numpy as np
import pytest

from aerotact.so3 import rpy_to_R
from aerotact.vehicle import Allocator
from aerotact.world import World
from aerotact.world.config import WallConfig, WorldConfig

G = 9.81


def test_mujoco_mass_com_and_inertia_match_vehicle_model():
    w = World()
    vm = w.vehicle
    assert w.subtree_mass() == pytest.approx(vm.mass_kg)
    np.testing.assert_allclose(w.subtree_com(), [0, 0, 1.5], atol=1e-9)
    # Composite inertia about the CoM from MuJoCo's per-body inertias.
    import mujoco

    m, d = w.model, w.data
    J = np.zeros((3, 3))
    com = w.subtree_com()
    for b in range(1, m.nbody):
        if m.body_rootid[b] != m.body("vehicle").id:
            continue
        R = d.ximat[b].reshape(3, 3)
        Jb = R @ np.diag(m.body_inertia[b]) @ R.T
        r = d.xipos[b] - com
        J += Jb + m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    np.testing.assert_allclose(J, vm.inertia_kgm2, atol=1e-9)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ft") >= 0


def test_free_fall_matches_closed_form():
    w = World(WorldConfig(wall=WallConfig(enabled=False)), spawn_pos=(0, 0, 20.0))
    w.set_thrusts(np.zeros(6))
    n = 1000
    w.step(n)
    dt = w.dt
    z = w.vehicle_state().p[2]
    # The integrator is semi-implicit Euler for a free body: v_k = -g k dt, z_n = z0 - g dt^2 n(n+1)/2
    assert z == pytest.approx(20.0 - G * dt * dt * n * (n + 1) / 2, abs=1e-9)
    # and within g dt t / 2 of the continuous solution
    t = n * dt
    assert abs(z - (20.0 - 0.5 * G * t * t)) <= 0.5 * G * dt * t + 1e-9
    assert w.vehicle_state().v[2] == pytest.approx(-G * t, rel=1e-12)


def test_constant_thrust_gives_constant_acceleration():
    w = World(WorldConfig(wall=WallConfig(enabled=False)), spawn_pos=(0, 0, 2.0))
    f = 1.2 * Allocator(w.vehicle).hover_thrusts(gravity=G)
    w.set_thrusts(f)
    n = 500
    w.step(n)
    s = w.vehicle_state()
    a = 0.2 * G  # net upward acceleration, no moment so no rotation
    t = n * w.dt
    assert s.v[2] == pytest.approx(a * t, rel=1e-7)
    assert s.p[2] == pytest.approx(2.0 + a * w.dt * w.dt * n * (n + 1) / 2, abs=1e-7)
    np.testing.assert_allclose(s.omega, 0, atol=1e-7)
    np.testing.assert_allclose(s.p[:2], 0, atol=1e-9)


def test_yaw_drag_torque_spins_vehicle_in_expected_direction():
    w = World(WorldConfig(wall=WallConfig(enabled=False)), spawn_pos=(0, 0, 5.0))
    vm = w.vehicle
    alloc = Allocator(vm)
    f = alloc.allocate(np.array([0, 0, vm.mass_kg * G, 0, 0, 1.0])).thrusts
    w.set_thrusts(f)
    w.step(200)
    Jz = vm.inertia_kgm2[2, 2]
    assert w.vehicle_state().omega[2] == pytest.approx(1.0 / Jz * 200 * w.dt, rel=0.02)


def test_ft_sensor_reads_rod_weight_at_hover():
    w = World()
    vm = w.vehicle
    w.set_thrusts(Allocator(vm).hover_thrusts(gravity=G))
    w.step(10)
    ft = w.base_wrench()
    m_rod = sum(p.mass_kg for p in vm.parts if p.name in ("rod", "gelsight"))
    # F/T axes = E axes: y_E = z_B (up). The vehicle holds the rod up.
    np.testing.assert_allclose(ft.force, [0, m_rod * G, 0], atol=1e-6)
    arm = sum(p.mass_kg * (p.center_m[0] - vm.ft_pos_m[0]) for p in vm.parts if p.name in ("rod", "gelsight"))
    # torque about x_E = y_B: holding the rod's weight ahead of the base pitches it nose-up
    assert ft.torque[0] == pytest.approx(-arm * G, rel=1e-6)


def test_base_wrench_views_read_what_base_wrench_copies():
    w = World(spawn_pos=(0.0, 0.0, 1.0))
    for _ in range(3):
        w.set_thrusts(np.full(6, 3.0))
        w.step()
        t, f, tq = w.base_wrench_views()
        ft = w.base_wrench()
        assert t == ft.t
        np.testing.assert_array_equal(f, ft.force)
        np.testing.assert_array_equal(tq, ft.torque)


def test_tip_contact_against_wall():
    w = World()
    vm = w.vehicle
    tip_x = vm.tip_pos_m[0]
    d = w.config.wall.distance_m
    # Place the vehicle so the pad penetrates the wall by 1 mm.
    w.set_state(np.array([d - tip_x + 0.001, 0, 1.5]), np.eye(3))
    c = w.tip_contact()
    assert c is not None and c.other == "wall"
    assert c.penetration_m == pytest.approx(0.001, abs=2e-4)
    np.testing.assert_allclose(c.normal, [-1, 0, 0], atol=1e-6)
    w.set_thrusts(Allocator(vm).hover_thrusts(gravity=G))
    w.step(1)
    c = w.tip_contact()
    assert c.force_E[2] < -1.0  # the wall pushes the pad back along -z_E
    # away from the wall: no contact
    w.set_state(np.array([0, 0, 1.5]), np.eye(3))
    assert w.tip_contact() is None


def test_tilted_wall_normal():
    w = World(WorldConfig(wall=WallConfig(tilt_deg=10.0)))
    p, R = w.wall_frame()
    z = R[:, 2]
    np.testing.assert_allclose(z, [math.cos(math.radians(10)), 0, -math.sin(math.radians(10))], atol=1e-12)


def test_imu_at_rest_reads_gravity_up():
    w = World()
    w.set_state(np.array([0, 0, 1.5]), rpy_to_R(0, 0, 0))
    w.set_thrusts(Allocator(w.vehicle).hover_thrusts(gravity=G))
    w.step(5)
    np.testing.assert_allclose(w.imu().accel, [0, 0, G], atol=1e-6)


def test_bad_spawn_rejected():
    with pytest.raises(ValueError, match="spawn_pos"):
        World(spawn_pos=(0, np.nan, 1))


def test_contact_point_maps_to_panel_texture_and_local_patch():
    w = World()
    surf = w.wall_surface
    for i, panel in enumerate(w.config.wall.panels):
        c = surf.panel_center_world(i)
        sp = w.surface_at(c + w.wall_frame()[1] @ np.array([0.05, 0.02, 0.0]))
        assert sp.texture == panel.texture and sp.panel == i
        np.testing.assert_allclose(sp.local_m, [0.05, 0.02], atol=1e-12)
    sp = w.surface_at(np.array([w.config.wall.distance_m, 0.0, 3.0]))
    assert sp.panel == -1 and sp.texture == "flat"
    # a real contact on panel 3 (quartz_stone at u = 0.2 m: world y = 0.2)
    vm = w.vehicle
    w.set_state(np.array([w.config.wall.distance_m - vm.tip_pos_m[0] + 0.001, 0.2, 1.5]), np.eye(3))
    c = w.tip_contact()
    assert w.surface_at(c.point).texture == "quartz_stone"


def test_overlapping_panels_rejected():
    from aerotact.config import ConfigError, build_config

    with pytest.raises(ConfigError, match="overlap"):
        build_config({"world": {"wall": {"panels": [{"texture": "flat"}, {"texture": "foam_mat"}]}}})
    with pytest.raises(ConfigError, match="texture='brick'"):
        build_config({"world": {"wall": {"panels": [{"texture": "brick"}]}}})
