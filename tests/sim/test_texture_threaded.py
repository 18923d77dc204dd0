"""A push flight with the texture recogniser on its own thread (onboard.texture.threaded, the
default), or batched (onboard.texture.batch), records what the synchronous one records, bit for
bit: every channel, every frame's estimate, the log's texture messages at their frames' times."""

import numpy as np
import pytest
import torch

from aerotact.config import build_config
from aerotact.perception.texture import TextureClassifier, TextureRecognizer, build_resnet18, export_onnx, load_model
from aerotact.sim import fly

# to 1.5 s into the contact (it starts at 17 s)
SHORT = {"onboard": {"mission": {"force_time_s": 1.0, "hover_s": 0.5}}, "sim": {"seed": 2, "duration_s": 18.5}}


def test_threaded_and_batched_recognisers_fly_bit_for_bit(knn, tmp_path):
    torch.manual_seed(0)
    clf = TextureClassifier(build_resnet18(), input_size=(32, 40))  # untrained: the weights do not matter here
    export_onnx(clf, tmp_path / "tex.onnx")
    models = {"pt": lambda: clf, "onnx": lambda: load_model(tmp_path / "tex.onnx", 1)}
    runs = {}
    # PyTorch's eager convolutions depend on the batch at rounding level, onnxruntime's do not: the
    # batched flight runs the ONNX export, against the ONNX model frame by frame
    for kind, threaded, batch in (("pt", False, 1), ("pt", True, 1), ("onnx", False, 1), ("onnx", True, 3)):
        cfg = build_config(SHORT, {"onboard": {"texture": {"threaded": threaded, "batch": batch}}})
        runs[kind, threaded, batch] = fly("push", cfg, estimator=knn,
                                          texture=TextureRecognizer(models[kind](), num_threads=1))
    for a, b in ((runs["pt", False, 1], runs["pt", True, 1]), (runs["onnx", False, 1], runs["onnx", True, 3]),
                 (runs["pt", False, 1], runs["onnx", True, 3])):
        assert a.data.keys() == b.data.keys()
        for k in a.data:
            np.testing.assert_array_equal(a.data[k], b.data[k], err_msg=k)
    for a, b in ((runs["pt", False, 1], runs["pt", True, 1]), (runs["onnx", False, 1], runs["onnx", True, 3])):
        fa, fb = a.frames, b.frames
        assert fa.keys() == fb.keys() and len(fa["t"]) > 500 and fa["truth_contact"].sum() > 20
        for k in fa:
            if k != "snapshots":
                np.testing.assert_array_equal(np.asarray(fa[k]), np.asarray(fb[k]), err_msg=k)
        # every frame has its estimate, the last ones from the stack's finish()
        assert len(fb["label"]) == len(fb["t"]) == len(fb["probs"])


class _Stop(Exception):
    pass


def test_a_flight_that_raises_stops_the_recognisers_thread(knn):
    import threading

    torch.manual_seed(0)
    clf = TextureClassifier(build_resnet18(), input_size=(32, 40))
    cfg = build_config(SHORT, {"onboard": {"texture": {"threaded": True}}, "sim": {"duration_s": 2.0}})

    def stop(t, _):
        if t >= 1.0:  # (called once a simulated second) frames have been submitted (30 Hz): the thread runs
            assert any(th.name.startswith("texture") for th in threading.enumerate())
            raise _Stop

    before = {th.ident for th in threading.enumerate()}
    with pytest.raises(_Stop):
        fly("push", cfg, estimator=knn, texture=TextureRecognizer(clf, num_threads=1), progress=stop)
    left = [th.name for th in threading.enumerate() if th.ident not in before]
    assert left == []
