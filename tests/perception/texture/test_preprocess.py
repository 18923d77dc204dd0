"""The network input, compiled (a look-up a pixel, perception.texture.model) against NumPy's
formula: the same bits, for one reference, one per frame, strided views and no frames."""

import numpy as np
import pytest

from aerotact.jit import AVAILABLE
from aerotact.perception.texture import model as tm

STD, MEAN = (0.213, 0.25, 0.3071), (0.41, 0.5, 0.6)


def _numpy_difference(small, ref, std):
    s = np.asarray(std, np.float32) * 255.0
    r = ref.astype(np.float32)
    x = (small.astype(np.float32) - (r[None] if r.ndim == 3 else r)) / s
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


def _numpy_normalise(small, mean, std):
    x = (small.astype(np.float32) - np.asarray(mean, np.float32) * 255.0) / (np.asarray(std, np.float32) * 255.0)
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


@pytest.mark.skipif(not AVAILABLE, reason="numba does not load here: the NumPy passes run")
@pytest.mark.parametrize("n", [0, 1, 5])
def test_compiled_input_is_numpys_bit_for_bit(n):
    assert tm._lut_channels_first_c is not None
    rng = np.random.default_rng(n)
    xb = rng.integers(0, 256, (n, 24, 32, 6), np.uint8)  # frames and their references side by side (training)
    xb[..., 3:][xb[..., 3:] > 250] = 0  # differences of -255 and +255 occur
    xb[:, :2, :2, :3], xb[:, :2, :2, 3:] = 255, 0
    xb[:, 2:4, :2, :3], xb[:, 2:4, :2, 3:] = 0, 255
    small, refs = xb[..., :3], xb[..., 3:]  # strided views
    one = rng.integers(0, 256, (24, 32, 3), np.uint8)
    for got, want in ((tm.difference_input(small, refs, STD), _numpy_difference(small, refs, STD)),
                      (tm.difference_input(small, one, STD), _numpy_difference(small, one, STD)),
                      (tm.difference_input(small.copy(), one[None], STD), _numpy_difference(small, one[None], STD)),
                      (tm.normalise(small, MEAN, STD), _numpy_normalise(small, MEAN, STD))):
        assert got.dtype == np.float32 and got.shape == (n, 3, 24, 32) and got.flags.c_contiguous
        np.testing.assert_array_equal(got, want)
    if n:
        d = small.astype(int) - refs
        assert d.min() == -255 and d.max() == 255  # both ends of the table were read


def test_numpy_input_where_the_kernel_does_not_apply():
    """Other dtypes (a float frame in a test) take NumPy's formula, as before."""
    small = np.random.default_rng(0).random((2, 8, 8, 3)).astype(np.float32) * 255
    ref = np.zeros((8, 8, 3), np.float32)
    np.testing.assert_array_equal(tm.difference_input(small, ref, STD), _numpy_difference(small, ref, STD))
    np.testing.assert_array_equal(tm.normalise(small, MEAN, STD), _numpy_normalise(small, MEAN, STD))
