import numpy as np
import pytest

from aerotact.world.pad import pad_penetration_curve

K_GEL = 4.74e5  # N/m^1.5, the gel model's default (sensors/gelsight GelSightConfig)


def test_pad_penetration_follows_gel_stiffness_model():
    F = np.array([1.0, 2.0, 5.0, 10.0, 15.0])
    curve = pad_penetration_curve(F)
    np.testing.assert_allclose(curve.normal_force_n, F, rtol=1e-3)  # at rest: contact = push
    d_model = (F / K_GEL) ** (2.0 / 3.0)
    rel = curve.penetration_m / d_model - 1.0
    assert np.max(np.abs(rel)) < 0.12, rel
    # a real gel indents a fraction of a mm to about 1 mm over 0-15 N, stiffening with depth
    assert 0.1e-3 < curve.penetration_m[0] < 0.25e-3
    assert 0.8e-3 < curve.penetration_m[-1] < 1.1e-3
    assert np.all(np.diff(curve.penetration_m) > 0)
    assert np.all(np.diff(F / curve.penetration_m) > 0)


def test_gel_config_default_matches_physics_constant():
    gel = pytest.importorskip("aerotact.sensors.gelsight.config")
    assert gel.GelSightConfig().normal_stiffness_n_per_m1p5 == pytest.approx(K_GEL)


def test_bad_forces_rejected():
    with pytest.raises(ValueError, match="positive"):
        pad_penetration_curve([1.0, -2.0])
