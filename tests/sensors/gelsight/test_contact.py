"""Contact mechanics of the gel: press, shear with stick/slip, twist, texture, input errors."""

import numpy as np
import pytest

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact, GelContactModel
from aerotact.sensors.gelsight.markers import MarkerGrid, displaced_markers_px, px_to_mm
from aerotact.sensors.gelsight.textures import make_texture, sample_patch


def _motion_px(model: GelContactModel, grid: MarkerGrid, contact: GelContact | None) -> np.ndarray:
    state = model.compute(contact)
    return displaced_markers_px(grid, state, model.config) - grid.reference_px


def _central(grid: MarkerGrid, config: GelSightConfig, radius_mm: float = 2.0) -> np.ndarray:
    return np.linalg.norm(px_to_mm(grid.reference_px, config), axis=1) < radius_mm


# ---- input validation --------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"normal_force_n": -1.0}, "normal_force_n"),
        ({"normal_force_n": float("nan")}, "normal_force_n"),
        ({"normal_force_n": 1.0, "shear_force_n": (np.inf, 0.0)}, "shear_force_n"),
        ({"normal_force_n": 1.0, "torque_nm": float("nan")}, "torque_nm"),
        ({"normal_force_n": 1.0, "centre_mm": (1.0, 2.0, 3.0)}, "centre_mm"),
        ({"normal_force_n": 1.0, "texture_mm": np.zeros((240, 320), np.int16)}, "texture_mm"),
        ({"normal_force_n": 1.0, "texture_mm": np.zeros(320, np.float32)}, "texture_mm"),
        ({"normal_force_n": 1.0, "texture_mm": np.full((240, 320), np.nan, np.float32)}, "NaN"),
    ],
)
def test_bad_contact_is_rejected(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        GelContact(**kwargs)


def test_texture_of_wrong_shape_is_rejected(contact_model: GelContactModel) -> None:
    with pytest.raises(ValueError, match=r"\(240, 320\)"):
        contact_model.compute(GelContact(2.0, texture_mm=np.zeros((100, 100), np.float32)))


def test_force_above_limit_is_rejected(contact_model: GelContactModel) -> None:
    with pytest.raises(ValueError, match="max_force_n"):
        contact_model.compute(GelContact(1e4))


# ---- normal press ----------------------------------------------------------------------------------
def test_no_contact_is_undeformed(contact_model: GelContactModel, grid: MarkerGrid) -> None:
    for contact in (None, GelContact(0.0, shear_force_n=(3.0, 0.0), torque_nm=0.1)):
        state = contact_model.compute(contact)
        assert not state.in_contact
        assert not state.height_mm.any() and not state.pressure_pa.any()
        np.testing.assert_array_equal(_motion_px(contact_model, grid, contact), 0.0)


def test_state_uses_the_shared_stiffness_model(contact_model: GelContactModel, config: GelSightConfig) -> None:
    state = contact_model.compute(GelContact(7.0))
    assert state.indentation_m == pytest.approx(config.indentation_m(7.0))
    assert state.height_mm.max() == pytest.approx(state.indentation_m * 1e3, rel=1e-3)
    assert state.contact_radius_mm == pytest.approx(np.sqrt(config.gel_radius_mm * state.indentation_m * 1e3))
    # Contact area from the geometry: the mask is the disc of radius a.
    area_mm2 = state.contact_mask.sum() * config.pixel_pitch_mm**2
    assert area_mm2 == pytest.approx(np.pi * state.contact_radius_mm**2, rel=0.03)


@pytest.mark.parametrize("texture", [None, "diamond_vinyl"])
def test_pressure_integrates_to_normal_force(contact_model: GelContactModel, config: GelSightConfig, texture) -> None:
    patch = None
    if texture:
        panel = make_texture(texture, np.random.default_rng(0), 30.0, config.pixel_pitch_mm)
        patch = sample_patch(panel, config.pixel_pitch_mm, (15.0, 15.0), 0.2, config.shape, config.pixel_pitch_mm)
    state = contact_model.compute(GelContact(8.0, texture_mm=patch))
    total = state.pressure_pa.sum(dtype=np.float64) * (config.pixel_pitch_mm * 1e-3) ** 2
    assert total == pytest.approx(8.0, rel=1e-3)
    assert np.all(state.pressure_pa[~state.contact_mask] == 0.0)
    if texture:  # the gel does not reach the bottom of every groove
        assert state.contact_mask.sum() < np.pi * state.contact_radius_mm**2 / config.pixel_pitch_mm**2


def test_marker_motion_grows_monotonically_with_force(contact_model: GelContactModel, grid: MarkerGrid) -> None:
    forces = [0.5, 1.0, 2.0, 4.0, 7.0, 10.0, 15.0]
    mean_motion = [np.linalg.norm(_motion_px(contact_model, grid, GelContact(f)), axis=1).mean() for f in forces]
    assert np.all(np.diff(mean_motion) > 0)


def test_press_spreads_markers_outward_by_a_few_px(contact_model: GelContactModel, grid: MarkerGrid, config) -> None:
    motion = _motion_px(contact_model, grid, GelContact(15.0))
    rel = px_to_mm(grid.reference_px, config)
    radial = np.sum(motion * rel, axis=1) / np.linalg.norm(rel, axis=1)
    moved = np.linalg.norm(motion, axis=1) > 0.2
    assert np.all(radial[moved] > 0)  # outward
    assert 1.5 < np.abs(motion).max() < 8.0  # a few px


# ---- shear -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("angle_deg", [0.0, 60.0, 135.0, 250.0])
def test_mean_motion_points_along_shear(contact_model: GelContactModel, grid: MarkerGrid, angle_deg: float) -> None:
    direction = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    press = _motion_px(contact_model, grid, GelContact(8.0)).mean(axis=0)
    sheared = _motion_px(contact_model, grid, GelContact(8.0, shear_force_n=tuple(3.0 * direction))).mean(axis=0)
    assert np.dot(sheared, direction) / np.linalg.norm(sheared) > 0.97
    assert np.linalg.norm(sheared) > 3.0 * np.linalg.norm(press)  # the press alone averages ~0


def test_stick_slip_saturation(contact_model: GelContactModel, grid: MarkerGrid, config: GelSightConfig) -> None:
    normal = 10.0
    limit = config.friction_coefficient * normal
    central = _central(grid, config)
    shears = np.array([0.0, 0.25, 0.5, 0.75, 0.95, 1.0, 1.5, 3.0]) * limit
    ux = np.array([_motion_px(contact_model, grid, GelContact(normal, (q, 0.0)))[central, 0].mean() for q in shears])
    stick = shears < limit
    assert np.all(np.diff(ux[stick]) > 0)  # grows while sticking
    np.testing.assert_allclose(ux[~stick], ux[~stick][0], rtol=1e-9)  # saturated once sliding
    # Mindlin-Cattaneo: the tangential compliance grows as the slip annulus spreads.
    assert (ux[1] - ux[0]) / 0.25 < (ux[4] - ux[3]) / 0.2
    flags = [contact_model.compute(GelContact(normal, (q, 0.0))).gross_slip for q in shears]
    assert flags == list(~stick)


def test_firm_press_with_shear_moves_central_markers_about_one_spacing(
    contact_model: GelContactModel, grid: MarkerGrid, config: GelSightConfig
) -> None:
    motion = _motion_px(contact_model, grid, GelContact(15.0, (15.0, 0.0)))
    central = _central(grid, config)
    assert 0.6 * config.marker_spacing_px < motion[central, 0].mean() < 1.3 * config.marker_spacing_px


# ---- twist -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("torque", [-0.02, -0.005, 0.005, 0.02])
def test_twist_rotates_with_the_sign_of_the_torque(
    contact_model: GelContactModel, grid: MarkerGrid, config: GelSightConfig, torque: float
) -> None:
    rel = px_to_mm(grid.reference_px, config)
    base = _motion_px(contact_model, grid, GelContact(10.0))
    motion = _motion_px(contact_model, grid, GelContact(10.0, torque_nm=torque)) - base
    curl = rel[:, 0] * motion[:, 1] - rel[:, 1] * motion[:, 0]  # (r x u)_z about +z
    assert np.sign(curl.mean()) == np.sign(torque)
    assert np.abs(curl.mean()) > 0.1
    # Twist saturates at the gross-slip torque.
    big = contact_model.compute(GelContact(10.0, torque_nm=np.sign(torque) * 1.0)).displacement.twist_rad
    huge = contact_model.compute(GelContact(10.0, torque_nm=np.sign(torque) * 5.0)).displacement.twist_rad
    assert big == huge


def test_tilt_moves_the_contact(contact_model: GelContactModel, config: GelSightConfig) -> None:
    state = contact_model.compute(GelContact(5.0, tilt_rad=(0.1, 0.0)))
    assert state.centre_mm[0] == pytest.approx(config.gel_radius_mm * np.tan(0.1))
    col = np.argmax(state.height_mm.max(axis=0))
    assert col > config.width_px / 2 + 20


def test_imprint_moves_with_the_stuck_gel(contact_model: GelContactModel, config: GelSightConfig) -> None:
    panel = make_texture("marble_mosaic", np.random.default_rng(1), 30.0, config.pixel_pitch_mm)
    patch = sample_patch(panel, config.pixel_pitch_mm, (15.0, 15.0), 0.3, config.shape, config.pixel_pitch_mm)
    still = contact_model.compute(GelContact(10.0, texture_mm=patch))
    sheared = contact_model.compute(GelContact(10.0, shear_force_n=(6.0, 0.0), texture_mm=patch))
    delta_px = sheared.displacement(np.zeros((1, 2)))[0, 0] / config.pixel_pitch_mm
    assert delta_px > 5.0
    win = (slice(100, 140), slice(130, 190))
    errors = [
        np.abs(np.roll(still.height_mm, s, axis=1)[win] - sheared.height_mm[win]).mean() for s in range(0, 30)
    ]
    assert abs(int(np.argmin(errors)) - delta_px) <= 1.0
