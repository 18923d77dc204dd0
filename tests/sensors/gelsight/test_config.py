"""GelSightConfig: defaults, validation messages, the normal stiffness model."""

import numpy as np
import pytest
from pydantic import ValidationError

from aerotact.sensors.gelsight.config import GelSightConfig


def test_defaults_match_the_paper(config: GelSightConfig) -> None:
    assert config.shape == (240, 320)
    assert config.frame_rate_hz == 30.0
    assert config.marker_spacing_mm == 1.7
    assert config.markers_in_view == 80  # "approximately 80 markers within the field of view"
    assert 20.0 < config.marker_spacing_px < 40.0


@pytest.mark.parametrize(
    ("field", "value"),
    [("pixel_pitch_mm", -1.0), ("poisson_ratio", 0.6), ("noise_std_dn", float("nan")), ("led_gain_dn", (1.0, -2.0, 3.0))],
)
def test_bad_value_names_field_value_and_range(field: str, value: object) -> None:
    with pytest.raises(ValidationError) as err:
        GelSightConfig(**{field: value})
    text = str(err.value)
    assert f"{field}=" in text and "allowed range" in text


def test_unknown_field_and_frozen() -> None:
    with pytest.raises(ValidationError):
        GelSightConfig(pixel_pitch=0.05)  # type: ignore[call-arg]
    cfg = GelSightConfig()
    with pytest.raises(ValidationError):
        cfg.width_px = 10  # type: ignore[misc]


def test_marker_radius_must_leave_gaps() -> None:
    with pytest.raises(ValidationError, match="marker_radius_mm"):
        GelSightConfig(marker_radius_mm=0.8)


def test_stiffness_round_trip(config: GelSightConfig) -> None:
    forces = np.linspace(0.0, 30.0, 61)
    d = config.indentation_m(forces)
    np.testing.assert_allclose(config.force_n(d), forces, rtol=1e-12, atol=1e-12)
    assert np.all(np.diff(d) > 0)


def test_stiffness_range_is_realistic(config: GelSightConfig) -> None:
    # A real gel indents from a fraction of a mm to about 1 mm over 0-15 N.
    assert 0.05e-3 < config.indentation_m(1.0) < 0.5e-3
    assert 0.8e-3 < config.indentation_m(15.0) < 1.2e-3
    assert config.force_n(-1e-3) == 0.0  # separated: no force


def test_indentation_rejects_negative_or_nan_force(config: GelSightConfig) -> None:
    with pytest.raises(ValueError, match="force_n"):
        config.indentation_m(-1.0)
    with pytest.raises(ValueError, match="force_n"):
        config.indentation_m(np.array([1.0, np.nan]))
