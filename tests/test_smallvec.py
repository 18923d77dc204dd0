"""The per-tick path's small-vector helpers give NumPy's answers (the same bits)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aerotact.smallvec import all_finite, floats, min_max, norm

_any = st.floats(allow_nan=True, allow_infinity=True, width=64)
_finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e150, max_value=1e150, width=64)


@given(arrays(np.float64, st.integers(1, 30), elements=_any))
def test_all_finite_is_numpys(a):
    assert all_finite(a) is bool(np.isfinite(a).all())


@given(arrays(np.float64, st.integers(1, 8), elements=_finite))
def test_norm_same_bits_as_numpy(v):
    assert norm(v) == float(np.linalg.norm(v))


@given(arrays(np.float64, st.integers(1, 8), elements=_any))
def test_min_max_is_numpys(a):
    lo, hi = min_max(a)
    assert type(lo) is float and type(hi) is float
    for got, want in ((lo, float(a.min())), (hi, float(a.max()))):
        assert got == want or (math.isnan(got) and math.isnan(want))


def test_min_max_nan_anywhere_is_nan():
    # Python's min([1, nan]) is 1: the NumPy path must take over
    for a in ([1.0, math.nan, 3.0], [math.nan, 1.0], [1.0, 2.0, math.nan]):
        lo, hi = min_max(np.array(a))
        assert math.isnan(lo) and math.isnan(hi)
    assert min_max(np.array([1.0, math.inf, -math.inf])) == (-math.inf, math.inf)
    # finite entries whose sum overflows still give the exact extremes
    assert min_max(np.array([1e308, 1e308, -5.0])) == (-5.0, 1e308)


def test_floats():
    a = np.array([0.1, -2.0, 3e-300])
    assert floats(a, 3) == [0.1, -2.0, 3e-300] and all(type(x) is float for x in floats(a, 3))
    assert floats([1, 2, 3], 3) == [1.0, 2.0, 3.0] and all(type(x) is float for x in floats([1, 2, 3], 3))
    assert floats(np.array([1, 2], dtype=np.int64), 2) == [1.0, 2.0]
    assert floats(np.array([0.5, 1.5], dtype=np.float32), 2) == [0.5, 1.5]
