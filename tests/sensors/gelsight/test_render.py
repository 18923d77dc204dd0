"""Renderer and sensor model: reference frame, noise, markers, golden image."""

import os

import numpy as np
import pytest

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact, GelContactModel
from aerotact.sensors.gelsight.render import FastRenderer, Renderer
from aerotact.sensors.gelsight.sensor import GelSightModel

from .golden_case import GOLDEN_NPY, golden_frame, regenerate


def test_frame_contract(model: GelSightModel) -> None:
    image, truth = model.frame(GelContact(5.0), np.random.default_rng(0))
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    assert truth.in_contact and truth.normal_force_n == 5.0
    assert truth.marker_px.shape == (80, 2)
    assert isinstance(model.renderer, Renderer)


def test_no_contact_equals_reference_exactly_without_noise(model: GelSightModel) -> None:
    ref = model.reference_frame()
    none_frame, truth = model.frame(None, rng=None)
    zero_force, _ = model.frame(GelContact(0.0, shear_force_n=(2.0, 0.0)), rng=None)
    np.testing.assert_array_equal(none_frame, ref)
    np.testing.assert_array_equal(zero_force, ref)
    assert not truth.in_contact
    np.testing.assert_array_equal(truth.marker_displacement_px, 0.0)


def test_no_contact_with_noise_is_reference_plus_white_noise(model: GelSightModel) -> None:
    ref = model.reference_frame().astype(np.float64)
    rng = np.random.default_rng(1)
    diffs = [model.frame(None, rng)[0].astype(np.float64) - ref for _ in range(4)]
    d = np.stack(diffs)
    sigma = model.config.noise_std_dn
    assert abs(d.mean()) < 0.05
    assert d.std() == pytest.approx(np.sqrt(sigma**2 + 1 / 12), rel=0.1)  # + quantisation
    assert not np.array_equal(diffs[0], diffs[1])  # fresh noise each frame
    # Seeded: the same rng seed gives the same noisy frame.
    a = model.frame(None, np.random.default_rng(5))[0]
    b = model.frame(None, np.random.default_rng(5))[0]
    np.testing.assert_array_equal(a, b)


def test_contact_changes_the_image_only_near_the_contact(model: GelSightModel) -> None:
    # Without markers, a flat 3 N press shades the gel within ~ the contact (+ decay) only.
    state = model.gel_state(GelContact(3.0))
    no_markers = np.zeros((0, 2))
    ref = model.renderer.render(model.gel_state(None), no_markers, None).astype(int)
    img = model.renderer.render(state, no_markers, None).astype(int)
    diff = np.abs(img - ref).max(axis=2)
    cfg = model.config
    v, u = np.mgrid[0 : cfg.height_px, 0 : cfg.width_px]
    r_mm = np.hypot(u - (cfg.width_px - 1) / 2, v - (cfg.height_px - 1) / 2) * cfg.pixel_pitch_mm
    a = state.contact_radius_mm
    assert diff[r_mm < a].max() > 10  # visible
    assert diff[r_mm > a + 2 * cfg.decay_length_mm].max() <= 1


def test_markers_are_dark_and_subpixel_placed(config: GelSightConfig) -> None:
    renderer = FastRenderer(config, seed=0)
    state = GelContactModel(config).no_contact()
    bg = renderer.render(state, np.zeros((0, 2)), None).astype(float).mean(axis=2)
    for u0, v0 in [(100.0, 80.0), (100.3, 80.6), (180.125, 121.875)]:
        img = renderer.render(state, np.array([[u0, v0]]), None).astype(float).mean(axis=2)
        darkness = bg - img
        assert img[int(round(v0)), int(round(u0))] < 0.45 * bg[int(round(v0)), int(round(u0))]
        v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
        w = np.clip(darkness, 0, None)
        centroid = np.array([(w * u).sum() / w.sum(), (w * v).sum() / w.sum()])
        np.testing.assert_allclose(centroid, [u0, v0], atol=0.15)


def test_marker_outside_view_is_harmless(config: GelSightConfig) -> None:
    renderer = FastRenderer(config, seed=0)
    state = GelContactModel(config).no_contact()
    ref = renderer.render(state, np.zeros((0, 2)), None)
    img = renderer.render(state, np.array([[-50.0, -50.0], [1000.0, 10.0]]), None)
    np.testing.assert_array_equal(img, ref)
    edge = renderer.render(state, np.array([[0.0, 0.0], [319.5, 239.5]]), None)
    assert edge[0, 0].mean() < 0.5 * ref[0, 0].mean()


def test_bad_marker_array_is_rejected(model: GelSightModel) -> None:
    with pytest.raises(ValueError, match="marker_px"):
        model.renderer.render(model.gel_state(None), np.zeros((3, 3)), None)
    with pytest.raises(ValueError, match="marker_px"):
        model.renderer.render(model.gel_state(None), np.array([[np.nan, 1.0]]), None)


def test_same_seed_same_sensor() -> None:
    contact = GelContact(6.0, shear_force_n=(1.0, 2.0))
    a = GelSightModel(seed=3).frame(contact, np.random.default_rng(0))
    b = GelSightModel(seed=3).frame(contact, np.random.default_rng(0))
    c = GelSightModel(seed=4).frame(contact, np.random.default_rng(0))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1].marker_px, b[1].marker_px)
    assert not np.array_equal(a[0], c[0])


def test_golden_image() -> None:
    if os.environ.get("AEROTACT_REGEN_GOLDEN") == "1":
        regenerate()
    if not GOLDEN_NPY.exists():
        pytest.fail(f"missing {GOLDEN_NPY}; run tests/sensors/gelsight/golden_case.py to create it")
    golden = np.load(GOLDEN_NPY)
    frame = golden_frame()
    assert frame.shape == golden.shape == (120, 160, 3)
    diff = np.abs(frame.astype(int) - golden.astype(int))
    assert diff.mean() < 0.5, f"mean abs diff {diff.mean():.2f} DN"
    assert np.percentile(diff, 99.9) <= 4, f"99.9th percentile diff {np.percentile(diff, 99.9)} DN"


def test_marker_outlines_built_with_the_compiled_cosines_are_numpys(monkeypatch) -> None:
    """The renderer's marker kernels (their outlines' harmonics, kernels.harmonic_cos) are the
    NumPy construction's bit for bit; and the cosines themselves on arguments of every size."""
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(4)
    theta = rng.uniform(-np.pi, np.pi, (5, 7, 9)) * rng.choice([1.0, 1e-9, 40.0], (5, 7, 9))
    harm, phase = np.arange(2, 5), rng.uniform(0, 2 * np.pi, 3)
    got = kernels.harmonic_cos(theta, harm, phase).reshape((3,) + theta.shape)
    want = np.cos(harm[:, None, None, None] * theta + phase[:, None, None, None])
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
    radii = np.linspace(2.5, 3.5, 12)
    fast = FastRenderer(GelSightConfig(), seed=11, marker_radius_px=radii)._kernels
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    plain = FastRenderer(GelSightConfig(), seed=11, marker_radius_px=radii)._kernels
    np.testing.assert_array_equal(fast.view(np.uint32), plain.view(np.uint32))
