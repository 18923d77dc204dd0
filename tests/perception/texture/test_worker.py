"""The threaded and batched recogniser (TextureWorker): the recogniser's estimates, bit for bit
and in order, later by the frames the docs say; bad frames refused at once, the network's errors
at collection."""

import numpy as np
import pytest

from aerotact.perception.texture import TextureRecognizer, TextureWorker, export_onnx, load_model
from tests.perception.texture.synthetic import SyntheticFrames


def _sequence():
    """Frames of a contact: no contact, a texture, no contact again (class 0 is none)."""
    src = SyntheticFrames(6, 3)
    idx = [*range(0, 4), *range(18, 24), *range(24, 30), *range(4, 6)]
    return src, [src.frame(i) for i in idx]


def _same(got, want, exact=True):
    assert len(got) == len(want)
    same = np.testing.assert_array_equal if exact else lambda a, b: np.testing.assert_allclose(a, b, 0, 1e-6)
    for a, b in zip(got, want):
        assert a.t_s == b.t_s and a.texture == b.texture and a.in_contact == b.in_contact
        same(a.probs, b.probs)
        same(a.belief, b.belief)
        assert (a.event is None) == (b.event is None) and (a.event is None or a.event.kind == b.event.kind)


def _model(tiny_model, kind):
    clf, _, d, _ = tiny_model
    if kind == "pt":
        return lambda: clf
    path = d / "worker.onnx"
    if not path.is_file():
        export_onnx(clf, path)
    return lambda: load_model(path, 1)


# (batch, threaded): when each frame's estimate comes, counted in the frames submitted after it
LATE = {(1, True): lambda i: [1], (4, True): lambda i: [4 + 3 - i % 4], (3, False): lambda i: [2 - i % 3],
        (1, False): lambda i: [0]}


@pytest.mark.parametrize("batch, threaded", list(LATE))
@pytest.mark.parametrize("kind", ["pt", "onnx"])
def test_worker_gives_the_recognizers_estimates_bit_for_bit(tiny_model, kind, batch, threaded):
    model = _model(tiny_model, kind)
    src, frames = _sequence()
    sync = TextureRecognizer(model(), reference=src.reference(0))
    want = [sync.update(f, k / 30) for k, f in enumerate(frames)]
    w = TextureWorker(TextureRecognizer(model(), reference=src.reference(0)), batch=batch, threaded=threaded)
    got, came = [], []  # the estimates in the order they came, and the frame each came with
    for k, f in enumerate(frames):
        buf = f.copy()
        out = w.submit(buf, k / 30)
        buf[:] = 0  # the caller reuses its buffer: the worker kept a copy
        got += out
        came += [k] * len(out)
    last = w.close()
    assert w.collect() == [] and w.close() == []
    # every estimate, in frame order (the last ones from close()); PyTorch's convolutions pick their
    # algorithm by the batch, so a batched eager network agrees at rounding level only
    _same(got + last, want, exact=kind == "onnx" or batch == 1)
    for i, k in enumerate(came):  # as late as the docs say
        assert k - i in LATE[batch, threaded](i), (i, k)
    assert any(e.in_contact for e in want) and not all(e.in_contact for e in want)  # it has a contact


def test_onnx_likelihoods_do_not_depend_on_the_batch(tiny_model):
    """What the worker's bit-for-bit claim rests on: onnxruntime's likelihoods of a frame are the
    same alone and in any batch (fp32 here; the int8 graph too, docs/performance.md)."""
    m = _model(tiny_model, "onnx")()
    src, frames = _sequence()
    m.set_reference(src.reference(0))
    x = np.stack(frames[:7])
    one = np.concatenate([m.predict_proba(f) for f in x])
    for b in (2, 3, 7):
        np.testing.assert_array_equal(np.concatenate([m.predict_proba(x[i:i + b]) for i in range(0, 7, b)]), one)


def test_worker_batch_must_be_a_positive_integer(tiny_model):
    clf, _, _, _ = tiny_model
    for bad in (0, -1, 2.0, True):
        with pytest.raises(ValueError, match=f"batch={bad!r} must be an integer >= 1"):
            TextureWorker(TextureRecognizer(clf), batch=bad)


def test_worker_refusals(tiny_model):
    clf, _, _, _ = tiny_model
    src, frames = _sequence()
    for batch in (1, 3):
        w = TextureWorker(TextureRecognizer(clf, reference=src.reference(0)), batch=batch)
        with pytest.raises(ValueError, match="one frame"):
            w.submit(frames[0][..., 0])  # grey: refused before anything is kept
        assert w.collect() == []
        assert w.submit(frames[0], 0.0) == []
        with pytest.raises(RuntimeError, match="kept or in flight"):
            w.set_reference(src.reference(0))
        w.reset()  # drops the frame in flight or kept
        assert w.collect() == [] and w.close() == []
        with pytest.raises(ValueError, match="100x100"):  # another size: refused before it is kept
            w.submit(frames[1][:100, :100].copy(), 0.0)
        with pytest.raises(ValueError, match="uint8"):
            w.submit(frames[1].astype(np.float32), 0.0)
        assert w.collect() == [] and w.close() == []


class _FailingModel:
    """A network that fails on its second frame (as a broken runtime would)."""

    classes = ("none", "flat")
    referenced = False
    frame_shape = (240, 320)

    def __init__(self):
        self.calls = 0

    def predict_proba(self, frames):
        self.calls += 1
        if self.calls == 2:
            raise RuntimeError("onnxruntime: out of memory")
        return np.tile(np.array([[0.9, 0.1]], np.float32), (len(frames), 1))


def test_worker_network_error_names_the_frame_and_reset_clears_it():
    frame = np.zeros((240, 320, 3), np.uint8)
    w = TextureWorker(TextureRecognizer(_FailingModel()))
    assert w.submit(frame, 0.0) == []
    assert [e.t_s for e in w.submit(frame, 0.1)] == [0.0]  # the first frame's; the second fails on the thread
    with pytest.raises(RuntimeError, match="out of memory") as err:
        w.submit(frame, 0.2)
    if hasattr(err.value, "add_note"):
        assert "frame of t = 0.1 s) (on the recogniser's thread)" in " ".join(getattr(err.value, "__notes__", []))
    assert w.collect() == []  # the failed frame is gone, not raised again
    w.submit(frame, 0.3)
    w.reset()  # drops the frame in flight
    assert w.close() == []


def test_batched_network_error_names_its_frames():
    frame = np.zeros((240, 320, 3), np.uint8)
    w = TextureWorker(TextureRecognizer(_FailingModel()), batch=2, threaded=False)
    assert w.submit(frame, 0.0) == []
    assert [e.t_s for e in w.submit(frame, 0.1)] == [0.0, 0.1]
    assert w.submit(frame, 0.2) == []
    with pytest.raises(RuntimeError, match="out of memory") as err:
        w.submit(frame, 0.3)
    if hasattr(err.value, "add_note"):
        assert "2 frames of t = 0.2 to 0.3 s)" in " ".join(getattr(err.value, "__notes__", []))
    assert w.submit(frame, 0.4) == [] and [e.t_s for e in w.close()] == [0.4]  # a partial batch at the end
    # threaded: the batch in flight fails at close(); the frame kept behind it is dropped with it
    w = TextureWorker(TextureRecognizer(_FailingModel()), batch=2)
    assert w.submit(frame, 0.0) == [] and w.submit(frame, 0.1) == []  # started (call 1)
    assert [e.t_s for e in w.submit(frame, 0.2) + w.submit(frame, 0.3)] == [0.0, 0.1]  # call 2 fails
    assert w.submit(frame, 0.4) == []
    with pytest.raises(RuntimeError, match="out of memory"):
        w.close()
    assert w.close() == []
