"""Texture library: registry, depth ranges, seeded determinism, tileability, patch sampling."""

import numpy as np
import pytest

from aerotact.sensors.gelsight.textures import (
    TEXTURE_NAMES,
    TEXTURES,
    make_texture,
    sample_patch,
    texture_class_id,
)

PITCH = 0.055
CONTACT_TEXTURES = [n for n in TEXTURE_NAMES if n != "none"]


@pytest.fixture(scope="module")
def panels() -> dict[str, np.ndarray]:
    return {n: make_texture(n, np.random.default_rng(7), 20.0, PITCH) for n in TEXTURE_NAMES}


def test_registry_order_and_ids() -> None:
    assert TEXTURE_NAMES == (
        "none", "flat", "wood_grain", "marble_mosaic", "quartz_stone", "diamond_vinyl", "foam_mat",
    )
    assert [texture_class_id(n) for n in TEXTURE_NAMES] == list(range(7))
    assert not TEXTURES["none"].in_contact and all(TEXTURES[n].in_contact for n in CONTACT_TEXTURES)


def test_unknown_name_lists_allowed() -> None:
    with pytest.raises(ValueError, match="allowed: none, flat, wood_grain"):
        make_texture("brick", np.random.default_rng(0))


@pytest.mark.parametrize("name", TEXTURE_NAMES)
def test_depth_range(panels: dict[str, np.ndarray], name: str) -> None:
    h = panels[name]
    assert h.dtype == np.float32 and h.shape == (364, 364)
    assert h.min() == 0.0
    lo, hi = TEXTURES[name].relief_mm
    p_lo, p_hi = np.percentile(h, [0.5, 99.5])
    relief = p_hi - p_lo
    assert lo <= relief <= hi, f"{name}: relief {relief:.3f} mm outside [{lo}, {hi}]"
    assert h.max() <= 1.0  # never more than ~1 mm of relief


@pytest.mark.parametrize("name", CONTACT_TEXTURES)
def test_seeded_determinism(name: str) -> None:
    a = make_texture(name, np.random.default_rng(3), 8.0, PITCH)
    b = make_texture(name, np.random.default_rng(3), 8.0, PITCH)
    c = make_texture(name, np.random.default_rng(4), 8.0, PITCH)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("name", CONTACT_TEXTURES)
def test_tileable(panels: dict[str, np.ndarray], name: str) -> None:
    h = panels[name].astype(np.float64)
    for axis in (0, 1):
        first = np.take(h, 0, axis=axis)
        last = np.take(h, -1, axis=axis)
        interior = np.abs(np.diff(h, axis=axis)).mean()
        seam = np.abs(first - last).mean()
        assert seam <= 1.5 * interior + 1e-4, f"{name}: seam {seam:.4f} vs interior step {interior:.4f}"


def test_mosaic_and_diamond_are_similar_scale(panels: dict[str, np.ndarray]) -> None:
    # Both: regular raised cells with grooves of similar depth and slope (confusable at first touch).
    def stats(h: np.ndarray) -> tuple[float, float]:
        gy, gx = np.gradient(h.astype(np.float64), PITCH)
        return float(np.percentile(h, 99.5) - np.percentile(h, 0.5)), float(np.percentile(np.hypot(gx, gy), 90))

    (rm, sm), (rd, sd) = stats(panels["marble_mosaic"]), stats(panels["diamond_vinyl"])
    assert 0.7 < rd / rm < 1.4 and 0.5 < sd / sm < 2.0


def test_sample_patch_identity_and_wrap(panels: dict[str, np.ndarray]) -> None:
    panel = panels["wood_grain"]
    # View of 40 x 30 px centred on a pixel-aligned panel point, no rotation, same pitch.
    h, w = 30, 40
    cx_px, cy_px = 100, 50  # panel pixel index of the view's top-left pixel
    centre = ((cx_px + 0.5 * (w - 1) + 0.5) * PITCH, (cy_px + 0.5 * (h - 1) + 0.5) * PITCH)
    patch = sample_patch(panel, PITCH, centre, 0.0, (h, w), PITCH)
    np.testing.assert_allclose(patch, panel[cy_px : cy_px + h, cx_px : cx_px + w], atol=2e-4)
    # Shifting by the panel size gives the same patch (periodic).
    size = panel.shape[1] * PITCH
    moved = sample_patch(panel, PITCH, (centre[0] + size, centre[1] - size), 0.0, (h, w), PITCH)
    np.testing.assert_allclose(moved, patch, atol=2e-4)


def test_sample_patch_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="panel_mm"):
        sample_patch(np.zeros((10, 10), np.int32), PITCH, (0.0, 0.0), 0.0, (5, 5), PITCH)
    with pytest.raises(ValueError, match="centre_mm"):
        sample_patch(np.zeros((10, 10), np.float32), PITCH, (np.nan, 0.0), 0.0, (5, 5), PITCH)


def test_texture_names_are_the_project_vocabulary():
    from aerotact.sensors.gelsight.textures import TEXTURE_NAMES, texture_class_id
    from aerotact.types import TEXTURE_CLASSES

    assert TEXTURE_NAMES == TEXTURE_CLASSES
    assert [texture_class_id(n) for n in TEXTURE_CLASSES] == list(range(len(TEXTURE_CLASSES)))


def test_border_index_wraps_and_mirrors_every_index():
    """The warps' border rules (kernels._border_index and _wrap_index, compiled) against Python's
    modulo and OpenCV's BORDER_REFLECT, over three periods each way."""
    from aerotact.sensors.gelsight import kernels

    for n in (1, 2, 7, 727):
        for i in range(-3 * n - 2, 3 * n + 2):
            assert kernels._border_index(i, n, True) == i % n
            # the warp's periodic border: the index and its right neighbour without a division
            xa = kernels._wrap_index(i, n)
            assert xa == i % n and (xa + 1 if xa + 1 < n else 0) == (i + 1) % n
            if -n <= i < 2 * n:
                assert kernels._border_index(i, n, False) == (-i - 1 if i < 0 else 2 * n - 1 - i if i >= n else i)


def _complex_pair_field(rng, shape, pitch_mm, corr_mm):
    """The random field as it was computed before the real transforms (fft2, ifft2, real part)."""
    h, w = shape
    white = rng.standard_normal(shape)
    kx = np.fft.fftfreq(w, d=pitch_mm)[None, :]
    ky = np.fft.fftfreq(h, d=pitch_mm)[:, None]
    filt = np.exp(-((2 * np.pi * kx * corr_mm[0]) ** 2 + (2 * np.pi * ky * corr_mm[1]) ** 2) / 4.0)
    field = np.fft.ifft2(np.fft.fft2(white) * filt).real
    field -= field.mean()
    return field / field.std()


@pytest.mark.parametrize("shape", [(145, 145), (64, 90), (91, 40)])
def test_the_random_field_by_real_transforms_is_the_complex_pairs(shape, monkeypatch) -> None:
    from aerotact.sensors.gelsight import textures

    for corr in ((0.05, 0.05), (0.35, 0.08), (6.0, 2.5)):
        a = textures._random_field(np.random.default_rng(1), shape, PITCH, corr)
        b = _complex_pair_field(np.random.default_rng(1), shape, PITCH, corr)
        assert a.shape == shape and np.allclose(a, b, rtol=0, atol=1e-12)
    # the float32 panels come out bit for bit (all 72 of the quick demo's 727 px panels were)
    new = make_texture("wood_grain", np.random.default_rng(2), 8.0, PITCH)
    monkeypatch.setattr(textures, "_random_field", _complex_pair_field)
    np.testing.assert_array_equal(new, make_texture("wood_grain", np.random.default_rng(2), 8.0, PITCH))
