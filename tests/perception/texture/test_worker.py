"""The threaded recogniser (TextureWorker): the recogniser's estimates, bit for bit and in
order, one frame behind; bad frames refused at once, the network's errors at collection."""

import numpy as np
import pytest

from aerotact.perception.texture import TextureRecognizer, TextureWorker, export_onnx, load_model
from tests.perception.texture.synthetic import SyntheticFrames


def _sequence():
    """Frames of a contact: no contact, a texture, no contact again (class 0 is none)."""
    src = SyntheticFrames(6, 3)
    idx = [*range(0, 4), *range(18, 24), *range(24, 30), *range(4, 6)]
    return src, [src.frame(i) for i in idx]


@pytest.mark.parametrize("kind", ["pt", "onnx"])
def test_worker_gives_the_recognizers_estimates_bit_for_bit(tiny_model, kind):
    clf, _, d, _ = tiny_model
    if kind == "onnx":
        path = d / "worker.onnx"
        if not path.is_file():
            export_onnx(clf, path)
        model = lambda: load_model(path, 1)  # noqa: E731
    else:
        model = lambda: clf  # noqa: E731
    src, frames = _sequence()
    sync = TextureRecognizer(model(), reference=src.reference(0))
    want = [sync.update(f, k / 30) for k, f in enumerate(frames)]
    w = TextureWorker(TextureRecognizer(model(), reference=src.reference(0)))
    got = [w.submit(f, k / 30) for k, f in enumerate(frames)]
    assert got[0] is None  # one frame behind
    got = got[1:] + [w.close()]
    assert w.collect() is None
    assert len(got) == len(want)
    for a, b in zip(got, want):
        assert a.t_s == b.t_s and a.texture == b.texture and a.in_contact == b.in_contact
        np.testing.assert_array_equal(a.probs, b.probs)
        np.testing.assert_array_equal(a.belief, b.belief)
        assert (a.event is None) == (b.event is None) and (a.event is None or a.event.kind == b.event.kind)
    assert any(e.in_contact for e in want) and not all(e.in_contact for e in want)  # it has a contact


def test_worker_refusals(tiny_model):
    clf, _, _, _ = tiny_model
    src, frames = _sequence()
    w = TextureWorker(TextureRecognizer(clf, reference=src.reference(0)))
    with pytest.raises(ValueError, match="one frame"):
        w.submit(frames[0][..., 0])  # grey: refused before anything is in flight
    assert w.collect() is None
    w.submit(frames[0], 0.0)
    with pytest.raises(RuntimeError, match="in flight"):
        w.set_reference(src.reference(0))
    w.reset()  # drops the frame in flight
    assert w.collect() is None
    with pytest.raises(ValueError, match="100x100"):  # another size: refused before it is started
        w.submit(frames[1][:100, :100].copy(), 0.0)
    with pytest.raises(ValueError, match="uint8"):
        w.submit(frames[1].astype(np.float32), 0.0)
    assert w.collect() is None
    w.close()


class _FailingModel:
    """A network that fails on its second frame (as a broken runtime would)."""

    classes = ("none", "flat")
    referenced = False
    frame_shape = (240, 320)

    def __init__(self):
        self.calls = 0

    def predict_proba(self, frame):
        self.calls += 1
        if self.calls == 2:
            raise RuntimeError("onnxruntime: out of memory")
        return np.array([[0.9, 0.1]], np.float32)


def test_worker_network_error_names_the_frame_and_reset_clears_it():
    frame = np.zeros((240, 320, 3), np.uint8)
    w = TextureWorker(TextureRecognizer(_FailingModel()))
    assert w.submit(frame, 0.0) is None
    assert w.submit(frame, 0.1).t_s == 0.0  # the first frame's estimate; the second one fails on the thread
    with pytest.raises(RuntimeError, match="out of memory") as err:
        w.submit(frame, 0.2)
    if hasattr(err.value, "add_note"):
        assert "t = 0.1 s" in " ".join(getattr(err.value, "__notes__", []))
    assert w.collect() is None  # the failed frame is gone, not raised again
    w.submit(frame, 0.3)
    w.reset()  # drops the frame in flight
    assert w.close() is None
