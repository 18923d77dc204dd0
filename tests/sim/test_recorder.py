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


def test_frame_log_pairs_late_texture_estimates_with_their_frames():
    """A threaded recogniser's estimates come a frame late: the k-th is the k-th frame's, and a
    snapshot's label is its own frame's, whenever it arrives."""
    from types import SimpleNamespace as NS

    from aerotact.sim.recorder import FrameLog

    fld = NS(reference_px=np.zeros((39, 2)), position_px=np.zeros((39, 2)))
    truth = NS(force_S=np.array([0.0, 0.0, -1.0]), texture="flat", texture_id=1, in_contact=True)

    def frame(k):
        return NS(t_capture=k / 30, image=np.full((24, 32, 3), k, np.uint8))

    def est(k):
        return NS(t_s=k / 30, probs=np.full(2, k, np.float32), belief=np.full(2, k, float), texture=f"label{k}",
                  texture_id=k, in_contact=bool(k % 2))

    logs = {}
    for lag in (0, 1):
        fl = FrameLog(snapshot_every=2)
        for k in range(5):
            fl.add(frame(k), truth, np.zeros(3), fld)
            if k - lag >= 0:
                fl.add_texture(est(k - lag))
        for k in range(5 - lag, 5):  # what the stack's finish() hands over
            fl.add_texture(est(k))
        logs[lag] = fl.arrays()
    a, b = logs[0], logs[1]
    assert a["label"].tolist() == b["label"].tolist() == [0, 1, 2, 3, 4]
    for k in ("t", "probs", "belief", "rec_contact"):
        np.testing.assert_array_equal(a[k], b[k])
    assert [s["label"] for s in a["snapshots"]] == [s["label"] for s in b["snapshots"]] == ["label0", "label2",
                                                                                           "label4"]
