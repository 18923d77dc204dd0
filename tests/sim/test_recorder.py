import numpy as np
import pytest

from aerotact.sim.recorder import Recorder


def test_append_row_equals_append_channel_by_channel():
    fields = {"a": 3, "b": 1, "c": 2}
    r1, r2 = Recorder(fields, 4), Recorder(fields, 4)
    rng = np.random.default_rng(0)
    for t in (0.0, 0.01, 0.02):
        a, b, c = rng.normal(size=3), float(rng.normal()), rng.normal(size=2)
        r1.append(t, a=a, b=b, c=c)
        r2.append_row([t, *a.tolist(), b, *c.tolist()])
    r1.append(0.03, a=np.array([np.nan, -0.0, 1.0]))  # channels not given stay NaN
    r2.append_row([0.03, np.nan, -0.0, 1.0, None, None, None])
    d1, d2 = r1.arrays(), r2.arrays()
    assert d1.keys() == d2.keys()
    for k in d1:
        assert d1[k].shape == d2[k].shape and d1[k].tobytes() == d2[k].tobytes() and d1[k].flags.c_contiguous
    with pytest.raises(ValueError):
        Recorder(fields, 4).append_row([0.0, 1.0])
    with pytest.raises(IndexError):
        r2.append_row([0.0] * 7)
