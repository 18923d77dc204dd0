"""Untextured indenter presses of the texture rig (TextureGenConfig.indenters, label CONTACT_LABEL)."""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from aerotact.datasets import texture as td
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.types import CONTACT_LABEL, TEXTURE_CLASSES


@pytest.fixture(scope="module")
def with_indenters(small_config):
    cfg = small_config.model_copy(update={"indenters": 1.5})
    return td.generate_split(4, seed=5, split="train", config=cfg)


def test_indenter_presses_follow_the_classes_and_leave_their_frames_as_they_were(split, with_indenters):
    n = len(TEXTURE_CLASSES) * 4
    assert len(with_indenters) == n + 6
    assert (with_indenters.labels[n:] == CONTACT_LABEL).all()
    assert (with_indenters.meta["kind"][n:] == td.FrameKind.INDENT).all()
    # the class frames: the same bytes and metadata as in a split without indenters
    assert all(bytes(a) == bytes(b) for a, b in zip(split.images, with_indenters.images[:n]))
    assert np.array_equal(split.labels, with_indenters.labels[:n])
    for k, v in split.meta.items():
        assert np.array_equal(v, with_indenters.meta[k][:n]), k
    assert (with_indenters.meta["indenter_radius_mm"][:n] == 0).all()


def test_an_indenter_press_is_a_ball_of_the_drawn_radius_and_depth(with_indenters):
    cfg, gel = td.TextureGenConfig(), GelSightConfig()
    n = len(TEXTURE_CLASSES) * 4
    r = with_indenters.meta["indenter_radius_mm"][n:].astype(float)
    f = with_indenters.meta["normal_force_n"][n:].astype(float)
    lo, hi = cfg.indenter_radius_mm_range
    assert ((r >= lo) & (r <= hi)).all()
    # F = k sqrt(R_eff / R) d^1.5 with d in the drawn range: invert for d
    r_eff = r * gel.gel_radius_mm / (r + gel.gel_radius_mm)
    d_mm = (f / (gel.normal_stiffness_n_per_m1p5 * np.sqrt(r_eff / gel.gel_radius_mm))) ** (2 / 3) * 1e3
    assert ((d_mm >= cfg.indenter_depth_mm_range[0] - 1e-4) & (d_mm <= cfg.indenter_depth_mm_range[1] + 1e-4)).all()
    # the press shows: the frame differs from its reference near the contact, not far from it
    for i in range(n, len(with_indenters)):
        diff = np.abs(with_indenters.frame(i).astype(float) - with_indenters.reference(i).astype(float)).mean(-1)
        c = with_indenters.meta["centre_mm"][i] / gel.pixel_pitch_mm + np.array([159.5, 119.5])
        yy, xx = np.mgrid[0:240, 0:320]
        near = np.hypot(xx - c[0], yy - c[1]) < 25
        assert diff[near].mean() > 2 * diff[~near].mean(), i


def test_indenter_counts_and_streams():
    cfg = td.TextureGenConfig(indenters=0.5)
    assert td.generate.n_indenters(cfg, 3000) == 1500 and td.generate.n_indenters(td.TextureGenConfig(), 3000) == 0
    for bad in ({"indenters": -0.1}, {"indenters": math.nan}, {"indenter_radius_mm_range": (0.0, 2.0)},
                {"indenter_depth_mm_range": (1.0, 0.5)}):
        with pytest.raises(ValidationError, match=next(iter(bad))):
            td.TextureGenConfig(**bad)


def test_split_counts_leave_the_contact_only_frames_out(with_indenters):
    assert with_indenters.counts().tolist() == [4] * len(TEXTURE_CLASSES)
