"""The onboard stack's own compiled call against its NumPy reference, bit for bit."""

import numpy as np
import pytest

from aerotact.estimation.fusion import ContactForceFilter, FusionConfig
from aerotact.onboard import stack as stack_mod

pytestmark = pytest.mark.skipif(stack_mod._normal_pushes_c is None, reason="numba does not load")


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def test_normal_and_pushes_equal_numpys_products():
    rng = np.random.default_rng(3)
    for trial in range(300):
        R, R_B_E, R_wall = _rotation(rng), _rotation(rng), _rotation(rng)
        n_W = R_wall[:, 2]  # a strided column, as a plan's normal is; the kernel takes it contiguous
        F_ft, F_tac = rng.normal(0.0, 5.0, 3), rng.normal(0.0, 5.0, 3)
        if trial % 7 == 0:
            F_tac = np.full(3, np.nan)  # no tactile estimate yet
        n = int(rng.choice([3, 6, 9]))
        x = rng.normal(0.0, 3.0, n)
        i_ft, i_tac = [(-1, -1), (3, -1), (-1, 3), (3, 6)][{3: 0, 6: trial % 2 + 1, 9: 3}[n]]
        want = stack_mod._normal_pushes(R, R_B_E, n_W, F_ft, F_tac, x, i_ft, i_tac)
        got = stack_mod._normal_pushes_c(R, R_B_E, np.ascontiguousarray(n_W), F_ft, F_tac, x, i_ft, i_tac)
        np.testing.assert_array_equal(got[0], want[0])
        assert [np.float64(v).tobytes() for v in got[1:]] == [np.float64(v).tobytes() for v in want[1:]], trial


def test_bias_index_points_at_the_filters_bias_states():
    for states in ("none", "ft", "tactile", "both"):
        cfg = FusionConfig(bias_states=states, sigma_ft_n=0.2, sigma_tac_n=(0.5, 0.5, 0.5), q_ft_bias_n_sqrt_s=0.05)
        f = ContactForceFilter(cfg)
        f.kf.x = np.arange(1.0, len(f.kf.x) + 1.0)
        i_ft, i_tac = f.bias_index
        np.testing.assert_array_equal(f.bias_ft, f.kf.x[i_ft:i_ft + 3] if i_ft >= 0 else np.zeros(3))
        np.testing.assert_array_equal(f.bias_tac, f.kf.x[i_tac:i_tac + 3] if i_tac >= 0 else np.zeros(3))
        n_E = np.array([0.6, 0.0, -0.8])
        want = f.bias_pushes(n_E)
        got = stack_mod._normal_pushes(np.eye(3), np.eye(3), n_E, n_E, n_E, f.kf.x, i_ft, i_tac)[4:]
        assert got == want
