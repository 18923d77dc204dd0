"""The speed-ups of docs/performance.md: each optimised path against the straightforward
formulation it replaced, bit for bit where the speed-up kept every bit, and to the rounding
level where the compiled passes compute with their own transcendentals, sums in another order,
or exact interpolation weights (issue 18's second step; the flights' statistics over 10 seeds
are in docs/performance.md)."""

from functools import partial

import cv2
import numpy as np
import pytest

from aerotact.estimation.kalman import KalmanFilter
from aerotact.sensors.ft import FtConfig, FtSensor
from aerotact.sensors.gelsight import GelContact, GelSightConfig, GelSightModel, make_texture, sample_patch
from aerotact.sensors.gelsight.contact import GelContactModel
from aerotact.types import BaseWrench


def _normal_fields_full_frame(model: GelContactModel, t, force, centre_mm, d_m, a_m, p0):
    """The whole-view formulation of GelContactModel._normal_fields (before the crop)."""
    cfg = model.config
    R, a, d, ell = cfg.gel_radius_mm, a_m * 1e3, d_m * 1e3, cfg.decay_length_mm
    r = np.hypot(model.x_mm - centre_mm[0], model.y_mm - centre_mm[1])
    inside = r < a
    r_out = np.maximum(r, a)
    w_out = ((2 * a * a - r_out**2) * np.arcsin(np.minimum(a / r_out, 1.0))
             + a * np.sqrt(np.maximum(r_out**2 - a * a, 0.0))) / (np.pi * R)
    w_out *= np.exp(-(((r_out - a) / ell) ** 2))
    height = np.where(inside, d - r**2 / (2 * R), w_out).astype(np.float32)
    p_hertz = p0 * np.sqrt(np.clip(1.0 - (r / a) ** 2, 0.0, None))
    mask = inside.copy()
    if t is not None and inside.any():
        t32 = t.astype(np.float32)
        t_in = t32[inside]
        t_max = float(t_in.max())
        span = float(t_max - t_in.min())
        if span > 0.0:
            gy, gx = np.gradient(t32, cfg.pixel_pitch_mm)
            slope = float(np.percentile(np.hypot(gx, gy)[inside], 90.0))
            p_full = 0.5 * cfg.effective_modulus_pa * max(slope, 1e-6)
            level = t_max - np.clip(p_hertz / p_full, 0.0, 1.0).astype(np.float32) * span
            touched = np.maximum(t32, level)
            table_l = np.linspace(t_max - span, t_max, 33, dtype=np.float32)
            table_mean = np.maximum(t_in[None, ::7], table_l[:, None]).mean(axis=1)
            imprint = touched - np.interp(level, table_l, table_mean).astype(np.float32)
            sigma_px = cfg.imprint_blur_mm / cfg.pixel_pitch_mm
            if sigma_px > 0.05:
                imprint = cv2.GaussianBlur(imprint, (0, 0), sigma_px)
            height = np.where(inside, np.maximum(height + imprint, 0.0), height).astype(np.float32)
            mask = inside & (t32 >= level - 1e-4)
    pressure = np.where(mask, p_hertz, 0.0)
    total = float(pressure.sum()) * (cfg.pixel_pitch_mm * 1e-3) ** 2
    if total > 0.0:
        pressure *= force / total
    return height, pressure.astype(np.float32), mask


@pytest.mark.parametrize("cfg_kw", [{}, {"imprint_blur_mm": 0.3}, {"imprint_blur_mm": 0.0},
                                    {"width_px": 160, "height_px": 120, "pixel_pitch_mm": 0.11}])
def test_contact_fields_on_the_disc_box_equal_the_full_frame(cfg_kw):
    cfg = GelSightConfig(**cfg_kw)
    model = GelContactModel(cfg)
    fused = GelContactModel(cfg)
    model.fused = False  # the NumPy passes on the box: the full frame's bits
    rng = np.random.default_rng(0)
    tile = make_texture("diamond_vinyl", np.random.default_rng(3), 40.0, cfg.pixel_pitch_mm)
    for i in range(12):
        tex = None if i % 3 == 0 else sample_patch(tile, cfg.pixel_pitch_mm, tuple(rng.uniform(0, 40, 2)),
                                                   float(rng.uniform(-3, 3)), cfg.shape, cfg.pixel_pitch_mm)
        force = float(rng.choice([0.05, 2.0, 5.0, 15.0, 60.0]))
        # centres near the middle, near an edge, and off the view (the disc partly outside)
        centre = (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2))) if i % 4 else (9.5, -7.0)
        d_m = model.indentation_m(force)
        a_m = float(np.sqrt(cfg.gel_radius_mm * 1e-3 * d_m))
        p0 = 3.0 * force / (2.0 * np.pi * a_m**2)
        got = model._normal_fields(tex, force, centre, d_m, a_m, p0)
        want = _normal_fields_full_frame(model, tex, force, centre, d_m, a_m, p0)
        for g, w in zip(got, want):
            assert g.dtype == w.dtype and g.shape == w.shape
            np.testing.assert_array_equal(g, w)
        # the compiled height map (own arcsin and exp): the same to the rounding level, the same
        # pressure and mask (the texture is read as it is: no carry in this call)
        h, p, mask = fused._normal_fields(tex, force, centre, d_m, a_m, p0)
        np.testing.assert_allclose(h, want[0], rtol=0, atol=4e-6 * float(np.abs(want[0]).max()))
        np.testing.assert_array_equal(mask, want[2])
        np.testing.assert_allclose(p, want[1], rtol=1e-6, atol=0)


def test_marker_coverage_equals_one_scatter_max():
    m = GelSightModel(GelSightConfig(marker_spacing_mm=0.8, marker_radius_mm=0.3), seed=2)  # kernels overlap
    r = m.renderer
    h, w = m.config.shape
    rng = np.random.default_rng(0)
    for markers in (m.markers.reference_px,
                    m.markers.reference_px + rng.normal(0, 3, m.markers.reference_px.shape),
                    np.array([[-4.0, 10.0], [w + 2.0, 5.0], [30.0, h - 1.0], [-40.0, -40.0]])):
        ph, half = 8, r._kernel_half
        q = np.round(markers * ph).astype(np.int64)
        base = q // ph
        frac = q - base * ph
        keep = (base[:, 0] > -half - 1) & (base[:, 0] < w + half) & (base[:, 1] > -half - 1) & (base[:, 1] < h + half)
        idx = np.flatnonzero(keep)
        grid = np.arange(2 * half + 1) - half
        vals = r._kernels[idx % r._kernels.shape[0], frac[idx, 1], frac[idx, 0]]
        cols = base[idx, 0:1] + np.tile(grid, len(grid))[None, :]
        rows = base[idx, 1:2] + np.repeat(grid, len(grid))[None, :]
        inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
        want = np.zeros(h * w, np.float32)
        np.maximum.at(want, (rows * w + cols)[inside], vals[inside])
        np.testing.assert_array_equal(r._marker_coverage(markers), want.reshape(h, w))


def test_no_contact_frames_from_the_cache_equal_a_fresh_render():
    m = GelSightModel(seed=5)
    r = m.renderer
    state = m.gel_state(None)
    for markers in (m.markers.reference_px, m.markers.reference_px + 0.5, m.markers.reference_px):
        for seed in (1, 2):
            want = r.finish(r.background.copy(), markers, np.random.default_rng(seed))
            np.testing.assert_array_equal(r.render(state, markers, np.random.default_rng(seed)), want)
    # a contact frame in between does not disturb it
    m.frame(GelContact(5.0), np.random.default_rng(0))
    want = r.finish(r.background.copy(), m.markers.reference_px, None)
    np.testing.assert_array_equal(r.render(state, m.markers.reference_px, None), want)


def test_kalman_update_equals_the_numpy_solve_formulation():
    rng = np.random.default_rng(1)
    for n in (1, 3, 6):
        kf = KalmanFilter(np.zeros(n), np.eye(n))
        kf.compiled = False  # NumPy's products: bit for bit
        fast = KalmanFilter(np.zeros(n), np.eye(n))  # the compiled loop: to the rounding level
        x, P = np.zeros(n), np.eye(n)
        for _ in range(50):
            m = int(rng.integers(1, n + 1))
            H, R, z = rng.normal(size=(m, n)), np.diag(rng.uniform(0.1, 2.0, m)), rng.normal(size=m)
            inn = kf.update(z, H, R)
            inn_fast = fast.update(z, H, R)
            y = z - H @ x
            PHt = P @ H.T
            S = H @ PHt + R
            K = np.linalg.solve(S.T, PHt.T).T
            x = x + K @ y
            A = np.eye(n) - K @ H
            P = A @ P @ A.T + K @ R @ K.T
            np.testing.assert_array_equal(kf.x, x)
            np.testing.assert_array_equal(kf.P, P)
            assert inn.nis == float(y @ np.linalg.solve(S, y))
            np.testing.assert_allclose(fast.x, x, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(fast.P, P, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(inn_fast.S, S, rtol=1e-12)
            assert inn_fast.nis == pytest.approx(inn.nis, rel=1e-9)
            fast.x, fast.P = x.copy(), P.copy()  # the next step from the same state
    for compiled in (True, False):
        kf = KalmanFilter(np.zeros(2), np.zeros((2, 2)))
        kf.compiled = compiled
        with pytest.raises(np.linalg.LinAlgError):
            kf.update([1.0, 1.0], np.eye(2), np.zeros((2, 2)))


@pytest.mark.parametrize("compiled", [False, True])
def test_ft_noise_drawn_in_blocks_equals_one_draw_per_sample(compiled):
    c = FtConfig()
    ft = FtSensor(c, 0.315, 480.0, 6, 1 / 1200, np.random.default_rng(7))
    ft.compiled = compiled
    # the Python path bit for bit; the compiled one sums the vibration over the rotors in its
    # own order (rounding level, docs/performance.md)
    check = np.testing.assert_array_equal if not compiled else partial(np.testing.assert_allclose, rtol=0,
                                                                       atol=1e-13)
    rng = np.random.default_rng(7)
    d = rng.normal(size=(6, 3))
    dirs = d / np.linalg.norm(d, axis=1, keepdims=True)
    phase = rng.uniform(0, 2 * np.pi, 6)
    bias = np.zeros(6)
    sq = np.sqrt(1 / 1200)
    w = np.full(6, 500.0)
    truth = BaseWrench(0.0, np.array([0.1, 0.2, -3.0]), np.array([0.01, 0.0, 0.02]))
    for _ in range(FtSensor._BLOCK + 5):  # across a block boundary
        got = ft.read(truth, w)
        phase = (phase + w * (1 / 1200)) % (2 * np.pi)
        f_vib = 0.315 * ((c.vibration_m_s2 * (w / 480.0) ** 2 * np.sin(phase)) @ dirs)
        n = rng.normal(size=12)
        bias[:3] += c.bias_walk_n_sqrt_s * sq * n[6:9]
        bias[3:] += c.bias_walk_nm_sqrt_s * sq * n[9:12]
        check(got.force, truth.force + f_vib + c.force_noise_n * n[:3] + bias[:3])
        np.testing.assert_array_equal(got.torque, truth.torque + c.torque_noise_nm * n[3:6] + bias[3:])


# ---------------------------------------------------------------- compiled passes (issue 18)

def _random_contacts(cfg, n, seed):
    """Contacts of every kind: flat and textured, light to near the limit, sheared and twisted,
    centred, near an edge, half off the view and beyond it."""
    rng = np.random.default_rng(seed)
    tile = make_texture("diamond_vinyl", np.random.default_rng(seed + 1), 40.0, cfg.pixel_pitch_mm)
    for i in range(n):
        tex = None if i % 3 == 0 else sample_patch(tile, cfg.pixel_pitch_mm, tuple(rng.uniform(0, 40, 2)),
                                                   float(rng.uniform(-3, 3)), cfg.shape, cfg.pixel_pitch_mm)
        half = 0.5 * np.array(cfg.view_size_mm)
        centre = [(0.0, 0.0), tuple(rng.uniform(-2, 2, 2)), (half[0] - 0.3, -half[1] + 0.2),
                  (half[0] + 1.0, 0.5)][i % 4]
        yield GelContact(normal_force_n=float(rng.choice([0.02, 0.5, 2.0, 5.0, 15.0, 40.0])),
                         shear_force_n=tuple(rng.normal(0, 1.0, 2)), torque_nm=float(rng.normal(0, 0.003)),
                         centre_mm=tuple(map(float, centre)), texture_mm=tex)


@pytest.mark.parametrize("cfg_kw", [{}, {"imprint_blur_mm": 0.0},
                                    {"width_px": 160, "height_px": 120, "pixel_pitch_mm": 0.11}])
def test_compiled_gel_passes_equal_the_numpy_passes(cfg_kw):
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here: only the NumPy passes run")
    m = GelSightModel(GelSightConfig(**cfg_kw), seed=3)
    cm, r = m.contact_model, m.renderer
    for c in _random_contacts(m.config, 16, seed=len(cfg_kw)):
        cm.fused = r.fused = True
        s1 = cm.compute(c)
        img1, _ = m.frame(c, np.random.default_rng(4))
        cm.fused = r.fused = False
        s0 = cm.compute(c)
        img0, _ = m.frame(c, np.random.default_rng(4))
        for f in ("height_mm", "pressure_pa", "contact_mask"):
            assert getattr(s1, f).dtype == getattr(s0, f).dtype
        h_max = float(np.abs(s0.height_mm).max())
        diff = np.abs(img1.astype(int) - img0.astype(int))
        if c.texture_mm is None:
            # own arcsin/exp, the shading's products in another order: rounding
            np.testing.assert_allclose(s1.height_mm, s0.height_mm, rtol=0, atol=4e-6 * h_max)
            np.testing.assert_array_equal(s1.contact_mask, s0.contact_mask)
            np.testing.assert_allclose(s1.pressure_pa, s0.pressure_pa, rtol=1e-5, atol=0)
            assert diff.max() <= 1
        else:
            # and the relief carried by exact bilinear weights (OpenCV's: 1/32 px): a few mask
            # pixels at the relief's edges flip
            assert np.abs(s1.height_mm - s0.height_mm).max() <= 0.02 * h_max
            assert np.count_nonzero(s1.contact_mask != s0.contact_mask) <= 0.01 * s0.contact_mask.sum() + 1
            assert diff.max() <= 4 and diff.mean() < 0.15
    # shading boxes the contacts above do not make: a bump in a corner (the box clipped by the
    # view, one-sided differences at its edges) and a bump two pixels wide
    h, w = m.config.shape
    for rows, cols in ((slice(0, 7), slice(w - 5, w)), (slice(h // 2, h // 2 + 1), slice(9, 11))):
        bump = np.zeros((h, w), np.float32)
        bump[rows, cols] = np.random.default_rng(5).uniform(0.0, 0.2, bump[rows, cols].shape)
        a = r.background.copy()
        b = a.copy()
        r.fused = True
        r._add_contact_shading(a, bump)
        r.fused = False
        r._add_contact_shading(b, bump)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-3)  # DN
    r.fused = cm.fused = True


def test_compiled_radius_is_numpys_hypot_bit_for_bit():
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(0)
    x = rng.uniform(-30, 30, (64, 128)).astype(np.float32)
    y = rng.normal(0, 1e-3, (64, 128)).astype(np.float32) * rng.choice([1, 1e3, 1e-6], (64, 128)).astype(np.float32)
    for cx, cy in ((0.0, 0.0), (0.3, -1.7), (29.9, 1e-5), (-1e-7, 4.0)):
        f = np.float32
        r, *_ = kernels.hertz_height_parts(x, y, f(cx), f(cy), f(1.0), f(1.0), f(3.0))
        np.testing.assert_array_equal(r.view(np.uint32), np.hypot(x - cx, y - cy).view(np.uint32))
        r, _ = kernels.hertz_height(x, y, cx, cy, 1.0, 0.05, 20.0, 3.0)
        np.testing.assert_array_equal(r.view(np.uint32), np.hypot(x - cx, y - cy).view(np.uint32))


def test_compiled_arcsin_and_exp_within_a_few_ulp():
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(2)
    q = np.concatenate([[0.0, 1e-30, 0.5, np.nextafter(np.float32(0.5), np.float32(1)), 1.0],
                        rng.uniform(0, 1, 20000)]).astype(np.float32)
    e = np.concatenate([[0.0, -1e-7, -87.0, -90.0], -rng.exponential(10.0, 20000)]).astype(np.float32)
    asin = np.array([kernels._asin01(v) for v in q[:2000]] + [kernels._asin01(v) for v in q[2000:4000]], np.float32)
    exact = np.arcsin(q[:4000].astype(np.float64))
    assert (np.abs(asin - exact) / np.spacing(np.float32(exact).clip(1e-38))).max() <= 3.0
    ex = np.array([kernels._exp_neg(v, kernels._POW2_NEG) for v in e[:4000]], np.float32)
    exact = np.exp(e[:4000].astype(np.float64))
    normal = exact >= 2.0**-126
    assert (np.abs(ex - exact)[normal] / np.spacing(np.float32(exact[normal]))).max() <= 1.5
    assert (ex[~normal] <= 2.0**-126).all()


def test_texture_patch_blocks_equal_sample_patch_to_interpolation_rounding():
    from aerotact.sensors.gelsight.textures import TexturePatch

    cfg = GelSightConfig()
    tile = make_texture("diamond_vinyl", np.random.default_rng(3), 40.0, cfg.pixel_pitch_mm)
    rng = np.random.default_rng(4)
    for _ in range(6):
        args = (tile, cfg.pixel_pitch_mm, tuple(rng.uniform(-50, 50, 2)), float(rng.uniform(-4, 4)), cfg.shape,
                cfg.pixel_pitch_mm)
        full = sample_patch(*args)
        tp = TexturePatch(*args)
        assert tp.shape == cfg.shape
        np.testing.assert_array_equal(tp.full(), full)
        # OpenCV rounds its weights to 1/32 px: within a 1/64-px shift of the relief's slope
        for r0, r1, c0, c1 in ((0, 240, 0, 320), (100, 140, 3, 90), (239, 240, 319, 320)):
            got = tp.block(r0, r1, c0, c1)
            assert got.shape == (r1 - r0, c1 - c0)
            assert np.abs(got - full[r0:r1, c0:c1]).max() <= 0.01 * float(np.ptp(tile))
    # a flight's contact on a TexturePatch and on its whole patch: the same state
    m = GelContactModel(cfg)
    for force in (0.5, 5.0, 30.0):
        tp = TexturePatch(tile, cfg.pixel_pitch_mm, (12.0, 9.0), 0.3, cfg.shape, cfg.pixel_pitch_mm)
        kw = {"shear_force_n": (0.4, -0.2), "torque_nm": 0.002, "centre_mm": (9.0, -6.5)}  # near a corner
        a = m.compute(GelContact(force, texture_mm=tp, **kw))
        b = m.compute(GelContact(force, texture_mm=tp.full(), **kw))
        np.testing.assert_allclose(a.height_mm, b.height_mm, rtol=0, atol=0.02 * float(np.abs(b.height_mm).max()))
        assert np.count_nonzero(a.contact_mask != b.contact_mask) <= 0.01 * b.contact_mask.sum() + 1


def test_supervisor_push_window_holds_the_last_pairs_in_order():
    from collections import deque

    from aerotact.onboard.supervisor import Supervisor, SupervisorConfig

    cfg = SupervisorConfig(jump_window_s=0.02, jump_base_s=0.05, jump_n=1e9)  # never a fault
    sup = Supervisor(cfg, "fused", 20.0, 4.5, True, 1 / 300)
    want: deque = deque(maxlen=sup._hist_n)
    rng = np.random.default_rng(2)
    for k in range(5 * sup._hist_n + 3):
        a, b = rng.normal(5, 1, 2)
        sup._agreement(k / 300, {"ft": float(a), "tactile": float(b)})
        want.append((a, b))
        if len(want) == want.maxlen:
            np.testing.assert_array_equal(sup._hist[sup._h0 - sup._hist_n: sup._h0], np.asarray(want))


@pytest.mark.parametrize("compiled", [False, True])
def test_ft_reads_with_changing_rotor_speeds_equal_the_per_sample_formula(compiled):
    c = FtConfig()
    ft = FtSensor(c, 0.315, 480.0, 6, 1 / 1200, np.random.default_rng(3))
    ft.compiled = compiled
    check = np.testing.assert_array_equal if not compiled else partial(np.testing.assert_allclose, rtol=0,
                                                                       atol=1e-13)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(6, 3))
    dirs = d / np.linalg.norm(d, axis=1, keepdims=True)
    phase = rng.uniform(0, 2 * np.pi, 6)
    bias = np.zeros(6)
    sq = np.sqrt(1 / 1200)
    truth = BaseWrench(0.0, np.array([0.1, 0.2, -3.0]), np.array([0.01, 0.0, 0.02]))
    w = np.full(6, 470.0)
    for k in range(2 * FtSensor._BLOCK + 9):
        if k % 4 == 0:
            w = w + np.linspace(-3.0, 3.0, 6)  # a new command period: new speeds (a new array)
        elif k % 7 == 0:
            w[2] += 1.0  # the same array changed in place
        got = ft.read(truth, w)
        phase = (phase + w * (1 / 1200)) % (2 * np.pi)
        f_vib = 0.315 * ((c.vibration_m_s2 * (w / 480.0) ** 2 * np.sin(phase)) @ dirs)
        n = rng.normal(size=12)
        bias[:3] += c.bias_walk_n_sqrt_s * sq * n[6:9]
        bias[3:] += c.bias_walk_nm_sqrt_s * sq * n[9:12]
        check(got.force, truth.force + f_vib + c.force_noise_n * n[:3] + bias[:3])
        np.testing.assert_array_equal(got.torque, truth.torque + c.torque_noise_nm * n[3:6] + bias[3:])
        np.testing.assert_array_equal(ft.bias, bias)


def test_compiled_camera_pass_equals_noise_and_convert_scale_abs_bit_for_bit():
    m = GelSightModel(seed=3)
    r = m.renderer
    rng = np.random.default_rng(0)
    for k in range(6):
        img = (r.background * rng.uniform(0.5, 1.5) + rng.normal(0, 30, r.background.shape)).astype(np.float32)
        img[0, 0] = (-3.5, 300.0, 2.5)  # negative, saturating, a tie (to even)
        keep = img.copy()
        r.fused = True
        a = r.camera(img, np.random.default_rng(k))
        np.testing.assert_array_equal(img, keep)  # input left as it is
        r.fused = False
        np.testing.assert_array_equal(a, r.camera(img.copy(), np.random.default_rng(k)))
    r.fused = True


def test_compiled_relief_imprint_equals_the_numpy_passes_bit_for_bit():
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(6)
    cfg = GelSightConfig()
    tile = make_texture("diamond_vinyl", np.random.default_rng(7), 40.0, cfg.pixel_pitch_mm)
    for span_scale in (1.0, 1e-6, 0.0):
        t32 = sample_patch(tile, cfg.pixel_pitch_mm, (11.0, 7.0), 0.2, cfg.shape, cfg.pixel_pitch_mm)[40:150, 60:200]
        t32 = (t32.min() + span_scale * (t32 - t32.min())).astype(np.float32)
        p_hertz = (rng.uniform(0, 2e5, t32.shape) * (rng.uniform(size=t32.shape) > 0.2)).astype(np.float32)
        t_max, span, p_full = float(t32.max()), float(np.ptp(t32)), 1.3e5
        table_l = np.linspace(t_max - span, t_max, 33, dtype=np.float32)
        table_mean = np.maximum(t32.reshape(-1)[None, ::7], table_l[:, None]).mean(axis=1)
        level = t_max - np.clip(p_hertz / p_full, 0.0, 1.0).astype(np.float32) * span
        imprint = np.maximum(t32, level) - np.interp(level, table_l, table_mean).astype(np.float32)
        f = np.float32
        got_level, got_imprint = kernels.relief_imprint(t32, p_hertz, f(p_full), f(t_max), f(span),
                                                        table_l.astype(np.float64), table_mean.astype(np.float64))
        np.testing.assert_array_equal(got_level.view(np.uint32), level.view(np.uint32))
        np.testing.assert_array_equal(got_imprint.view(np.uint32), imprint.view(np.uint32))


def test_compiled_displacement_field_equals_numpy_to_the_rounding_level():
    """The gel's in-plane displacement at points inside and outside the contact, with shear
    (stick and gross slip), twist and none: the compiled call against the NumPy passes."""
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here")
    cm = GelContactModel(GelSightConfig())
    rng = np.random.default_rng(9)
    pts = np.concatenate([rng.uniform(-10, 10, (400, 2)), [[0.0, 0.0]]])
    n_shear = n_twist = 0
    for c in _random_contacts(cm.config, 80, seed=9):
        force = float(c.normal_force_n)
        if force <= 0:
            continue
        d_m = cm.indentation_m(force)
        a_m = float(np.sqrt(cm.config.gel_radius_mm * 1e-3 * d_m))
        disp, _, _ = cm._displacement(c, c.centre_mm, force, a_m, 3.0 * force / (2.0 * np.pi * a_m**2))
        n_shear += disp.q0_pa > 0
        n_twist += disp.twist_rad != 0
        here = pts + np.asarray(c.centre_mm)
        got, want = disp(here), disp.numpy_call(here)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    assert n_shear > 20 and n_twist > 20


def test_contact_centre_displacement_and_percentile_equal_numpy_bit_for_bit():
    from aerotact.sensors.gelsight.contact import _percentile

    cm = GelContactModel(GelSightConfig())
    rng = np.random.default_rng(8)
    for c in _random_contacts(cm.config, 60, seed=8):
        force = float(c.normal_force_n)
        d_m = cm.indentation_m(force)
        a_m = float(np.sqrt(cm.config.gel_radius_mm * 1e-3 * d_m))
        p0 = 3.0 * force / (2.0 * np.pi * a_m**2)
        disp, _, _ = cm._displacement(c, c.centre_mm, force, a_m, p0)
        np.testing.assert_array_equal(np.array(disp.at_centre_mm()), disp(np.array([c.centre_mm]))[0])
        np.testing.assert_array_equal(np.array(disp.at_centre_mm()), disp.numpy_call(np.array([c.centre_mm]))[0])
    for n in (1, 2, 7, 10, 11, 1000, 20001):
        for scale in (1.0, 1e-3):
            x = (rng.exponential(scale, n)).astype(np.float32)
            x[: n // 3] = x[0]  # ties
            for q in (90.0, 0.0, 50.0, 99.9, 100.0):
                assert _percentile(x.copy(), q) == float(np.percentile(x, q))


def test_compiled_box_passes_equal_numpy_bit_for_bit():
    from aerotact.sensors.gelsight import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(9)
    # NumPy's pairwise float32 sums: runs, whole boxes, rows
    for n in (0, 1, 7, 8, 9, 127, 128, 129, 136, 1000, 8191, 8193, 40000):
        x = (rng.uniform(-1, 1, n) * 1e4).astype(np.float32)
        want = np.add.reduce(x) if n else np.float32(0.0)
        assert np.float32(0.0) + np.float32(kernels._pairwise_sum(x, 0, n)) == want
        y = x.reshape(8, -1) if n % 8 == 0 and n else x.reshape(1, -1)
        assert np.array_equal([kernels._pairwise_sum(row, 0, y.shape[1]) for row in y], y.sum(axis=1))
    # the mean table (linspace, then the means of max(t[::7], L)), the relief under a disc
    for n, span in ((1, 0.0), (6, 1e-7), (700, 0.05), (20000, 0.2)):
        t_in = (rng.uniform(0, 1, n) * span).astype(np.float32)
        t_max = float(t_in.max())
        sp = float(t_max - t_in.min())
        table_l = np.linspace(t_max - sp, t_max, 33, dtype=np.float32)
        table_mean = np.maximum(t_in[None, ::7], table_l[:, None]).mean(axis=1)
        got_l, got_m = kernels.relief_table(t_in, t_max - sp, t_max)
        np.testing.assert_array_equal(got_l, table_l.astype(np.float64))
        np.testing.assert_array_equal(got_m, table_mean.astype(np.float64))
    t = rng.uniform(0, 0.1, (31, 47)).astype(np.float32)
    r = rng.uniform(0, 2, (40, 60)).astype(np.float32)
    inside, p_hertz = kernels.disc_box(r, 4, 35, 9, 56, np.float32(1.2), np.float32(3e4))
    np.testing.assert_array_equal(inside, r[4:35, 9:56] < 1.2)
    np.testing.assert_array_equal(p_hertz, 3e4 * np.sqrt(np.clip(1.0 - (r[4:35, 9:56] / 1.2) ** 2, 0.0, None)))
    t_in, slopes, t_hi, t_lo = kernels.relief_inside(t, inside, np.float32(0.05), np.float32(0.1))
    gy, gx = np.gradient(t, 0.05)
    np.testing.assert_array_equal(t_in, t[inside])
    np.testing.assert_array_equal(slopes, np.hypot(gx[inside], gy[inside]))
    assert (t_hi, t_lo) == (t[inside].max(), t[inside].min())
    # the end of the box: imprinted height, mask, pressure and its sum, as the NumPy steps
    height = rng.uniform(0, 0.5, (40, 60)).astype(np.float32)
    level = rng.uniform(0, 0.1, t.shape).astype(np.float32)
    imprint = rng.normal(0, 0.3, t.shape).astype(np.float32)
    for textured in (True, False):
        h = height.copy()
        mask, p_box, total = kernels.contact_fields(h, 4, 9, inside, p_hertz, t, level, imprint, textured)
        hb = height[4:35, 9:56]
        want_h = np.where(inside, np.maximum(hb + imprint, 0.0), hb) if textured else hb
        want_mask = inside & (t >= level - 1e-4) if textured else inside
        want_p = np.where(want_mask, p_hertz, 0.0).astype(np.float32)
        np.testing.assert_array_equal(h[4:35, 9:56], want_h)
        np.testing.assert_array_equal(mask, want_mask)
        np.testing.assert_array_equal(p_box, want_p)
        assert np.float32(total) == want_p.sum()


def test_compiled_shading_box_equals_the_numpy_box():
    m = GelSightModel(seed=1)
    r = m.renderer
    h, w = m.config.shape
    rng = np.random.default_rng(10)
    for k in range(8):
        height = np.zeros((h, w), np.float32)
        if k:  # nothing; then bumps anywhere, at the edges, one pixel
            r0, c0 = int(rng.integers(0, h)), int(rng.integers(0, w))
            height[r0 : r0 + int(rng.integers(1, 60)), c0 : c0 + int(rng.integers(1, 80))] = 2e-3
            height[int(rng.integers(0, h)), int(rng.integers(0, w))] = 1e-3  # not above the threshold
            if k % 2:
                height[rng.integers(0, h, 3), rng.integers(0, w, 3)] = 5e-3
        r.fused = True
        got = r._shading_box(height)
        r.fused = False
        want = r._shading_box(height)
        assert (got is None and want is None) or tuple(map(int, got)) == tuple(map(int, want))
    r.fused = True


# ---------------------------------------------------------------- per-tick sensors in floats (issue 18)

@pytest.mark.parametrize("noise", [{}, {"pos_noise_m": 0.0}, {"att_noise_deg": 0.0},
                                   {"pos_noise_m": 0.0, "att_noise_deg": 0.0}])
def test_mocap_noise_drawn_in_blocks_equals_one_draw_per_capture(noise):
    import math

    from aerotact.clock import Clock
    from aerotact.sensors.mocap import MocapConfig, MotionCapture
    from aerotact.so3 import expm_so3
    from aerotact.types import VehicleState

    cfg = MocapConfig(**noise)
    mc = MotionCapture(cfg, Clock(1200), np.random.default_rng(9))
    ref, rng = np.random.default_rng(9), np.random.default_rng(1)
    sp, sr = cfg.pos_noise_m, math.radians(cfg.att_noise_deg)
    for k in range(MotionCapture._BLOCK * 2 + 7):  # across block boundaries
        tr = VehicleState(k / 240, rng.normal(size=3), expm_so3(rng.normal(size=3)), rng.normal(size=3),
                          rng.normal(size=3))
        mc.capture(tr)
        got = mc.available(1e9)[0]
        p = tr.p + ref.normal(0.0, sp, 3) if sp > 0 else tr.p.copy()
        R = tr.R @ expm_so3(ref.normal(0.0, sr, 3)) if sr > 0 else tr.R
        assert got.p.tobytes() == p.tobytes() and got.R.tobytes() == R.tobytes()


@pytest.mark.parametrize("noise", [{}, {"pos_noise_m": 0.0}, {"att_noise_deg": 0.0},
                                   {"pos_noise_m": 0.0, "att_noise_deg": 0.0}])
@pytest.mark.parametrize("compiled", [True, False])
def test_mocap_pose_capture_equals_the_capture_of_the_state(noise, compiled):
    """capture_pose (MuJoCo's position and quaternion) against capture (the true state built from
    them, as World.vehicle_state builds it), bit for bit, across noise blocks."""
    from aerotact.clock import Clock
    from aerotact.sensors import mocap as mocap_mod
    from aerotact.sensors.mocap import MocapConfig, MotionCapture
    from aerotact.so3 import quat_to_R
    from aerotact.types import VehicleState

    if compiled and mocap_mod._pose_c is None:
        pytest.skip("numba does not load")
    cfg = MocapConfig(**noise)
    a, b = (MotionCapture(cfg, Clock(1200), np.random.default_rng(5)) for _ in range(2))
    a.compiled = compiled
    rng = np.random.default_rng(6)
    for k in range(MotionCapture._BLOCK * 2 + 7):
        qpos = rng.normal(size=7)
        qpos[3:7] /= np.linalg.norm(qpos[3:7])
        t = k / 240
        a.capture_pose(t, qpos[0:3], qpos[3:7])
        b.capture(VehicleState(t, qpos[0:3].copy(), quat_to_R(qpos[3:7]), np.zeros(3), np.zeros(3)))
        got, want = a.available(1e9)[0], b.available(1e9)[0]
        assert (got.t_capture, got.t_available) == (want.t_capture, want.t_available)
        assert got.p.tobytes() == want.p.tobytes() and got.R.tobytes() == want.R.tobytes(), k


def test_imu_noise_drawn_in_blocks_equals_one_draw_per_reading():
    from aerotact.sensors.imu import Imu, ImuConfig
    from aerotact.types import ImuSample

    c = ImuConfig()
    imu, ref, rng = Imu(c, np.random.default_rng(4)), np.random.default_rng(4), np.random.default_rng(2)
    for k in range(Imu._BLOCK * 2 + 5):
        ideal = ImuSample(k / 300, rng.normal(size=3), rng.normal(size=3))
        got = imu.read(ideal)
        n = ref.normal(0.0, 1.0, 6)
        assert got.gyro.tobytes() == (ideal.gyro + c.gyro_noise_rad_s * n[:3]).tobytes()
        assert got.accel.tobytes() == (ideal.accel + c.accel_noise_m_s2 * n[3:]).tobytes()


def test_python_float_remainder_is_numpys_for_the_ft_phase():
    import math

    rng = np.random.default_rng(0)
    a = np.concatenate([rng.uniform(-20.0, 40.0, 100_000), [0.0, -0.0, 2 * math.pi, -2 * math.pi, 1e-320]])
    d = rng.uniform(0.0, 0.5, a.size)
    want = (a + d) % (2 * math.pi)
    got = np.array([(x + y) % (2 * math.pi) for x, y in zip(a.tolist(), d.tolist())])
    assert got.tobytes() == want.tobytes()


def test_compiled_geometric_controller_equals_the_python_path_to_rounding():
    from aerotact.control.dynamics import RigidBodyModel
    from aerotact.control.geometric import GeometricController, MotionControlConfig
    from aerotact.so3 import expm_so3
    from aerotact.types import Setpoint, VehicleState

    body = RigidBodyModel(4.2, np.diag([0.08, 0.09, 0.15]) + 0.004, 9.81)
    cfg = MotionControlConfig()
    a, b = GeometricController(body, cfg, 1 / 300), GeometricController(body, cfg, 1 / 300)
    if not a.compiled:
        pytest.skip("numba does not load here")
    b.compiled = False
    rng = np.random.default_rng(5)
    branches = {"int_p": 0, "xy_bound": 0, "z_bound": 0}
    for k in range(600):
        # small errors (the integrators run), large ones (the bounds), NaN-free
        scale = 0.02 if k % 3 else 2.0
        st = VehicleState(k / 300, rng.normal(0, scale, 3), expm_so3(rng.normal(0, 0.2, 3)), rng.normal(0, scale, 3),
                          rng.normal(0, 0.5, 3))
        sp = Setpoint(k / 300, rng.normal(0, 0.01, 3), rng.normal(0, 0.01, 3), rng.normal(0, 0.5, 3),
                      expm_so3(rng.normal(0, 0.2, 3)), rng.normal(0, 0.3, 3))
        integrate = k % 7 != 0
        ta, tb = a.update(st, sp, integrate), b.update(st, sp, integrate)
        np.testing.assert_allclose(ta, tb, rtol=1e-12, atol=1e-12)
        for name in ("int_p", "int_R", "e_p", "e_R", "a_des"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-14, err_msg=name)
        e = st.p - sp.p
        branches["int_p"] += bool(integrate and e @ e < cfg.int_zone_m ** 2)
        fb = a.a_des - sp.a
        branches["xy_bound"] += bool(abs(np.hypot(fb[0], fb[1]) - cfg.acc_limit_xy_m_s2) < 1e-9)
        branches["z_bound"] += bool(abs(abs(fb[2]) - cfg.acc_limit_z_m_s2) < 1e-9)
    assert all(n > 10 for n in branches.values()), branches
    a.reset()
    assert not a.int_p.any() and not a.int_R.any()


def test_compiled_state_prediction_and_correction_equal_the_python_path_to_rounding():
    from aerotact.estimation.state import EstimatorConfig, StateEstimator
    from aerotact.so3 import expm_so3
    from aerotact.types import ImuSample, MocapSample, VehicleState

    x0 = VehicleState(0.0, np.array([0.1, -0.2, 1.0]), expm_so3(np.array([0.05, -0.02, 0.3])), np.zeros(3), np.zeros(3))
    a, b = (StateEstimator(EstimatorConfig(), 1 / 300, 0.001, 9.81, x0) for _ in range(2))
    if not a.compiled:
        pytest.skip("numba does not load here")
    b.compiled = False
    rng = np.random.default_rng(2)
    for k in range(1, 900):
        # zero rotation rates too (the small-angle branch of the exponential)
        gyro = np.zeros(3) if k % 50 == 0 else rng.normal(0, 0.5, 3)
        imu = ImuSample(k / 300, gyro, rng.normal([0, 0, 9.81], 0.3))
        fix = MocapSample(k / 300 - 0.004, k / 300, x0.p + rng.normal(0, 1e-3, 3), x0.R) if k % 4 == 0 else None
        for est in (a, b):
            est.predict(imu)
            if fix is not None:
                est.correct(fix)
        np.testing.assert_allclose(a.p, b.p, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(a.v, b.v, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(a.R, b.R, rtol=0, atol=1e-12)
        assert a.innovation_m == pytest.approx(b.innovation_m, rel=1e-12, abs=1e-15)
    assert a.t == b.t and np.array_equal(a.P, b.P) and a._n_corr == b._n_corr > 200


def test_compiled_agreement_window_means_equal_numpys_bit_for_bit():
    from aerotact.onboard.supervisor import _window_means_c

    if _window_means_c is None:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(0)
    for _ in range(400):
        m = int(rng.integers(4, 600))
        h = rng.normal(5, 3, (2 * m, 2)) * 10 ** rng.uniform(-3, 3)
        lo = int(rng.integers(0, m))
        hi = lo + m
        mid = hi - int(rng.integers(1, m))
        now0, now1, b0, b1 = _window_means_c(h, lo, mid, hi)
        w = h[lo:hi]
        assert [now0, now1] == w[mid - lo:].mean(axis=0).tolist()
        assert [b0, b1] == w[:mid - lo].mean(axis=0).tolist()


def test_compiled_rotation_exponential_is_so3s_bit_for_bit():
    from aerotact.so3 import expm_so3_xyz, expm_so3_xyz_c

    if expm_so3_xyz_c is None:
        pytest.skip("numba does not load here")
    rng = np.random.default_rng(4)
    for w in [np.zeros(3), np.full(3, 1e-10), *rng.normal(0, 1, (200, 3)), *rng.normal(0, 1e-6, (50, 3))]:
        assert expm_so3_xyz_c(*w.tolist()).tobytes() == expm_so3_xyz(*w.tolist()).tobytes()
