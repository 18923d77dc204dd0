"""The stack's warm-up before a flight on a vehicle: it makes the kernels ready on a copy, and
the flight after it is the one without it, bit for bit."""

import numpy as np
import pytest

from aerotact import jit
from aerotact.config import build_config
from aerotact.onboard.build import build_stack, warm_up
from aerotact.sim.plant import SimPlant
from aerotact.types import BaseWrench, ImuSample, MocapSample

from ..sim.golden_flights import golden_knn as _knn  # a fresh small kNN per call

P0 = np.array([0.0, 0.0, 0.3])


def _fly(stack, start, n: int = 120) -> list:
    """``n`` ticks of a vehicle at rest with F/T and tactile frames (the reference, then the
    image moved by 2 px: markers that moved); each tick's command and pushes."""
    from aerotact.types import TactileFrame

    st, ref = start.state, start.tactile_reference
    moved = np.roll(ref, 2, axis=1)
    out = []
    for k in range(1, n + 1):
        t = k * stack.dt
        stack.receive(ImuSample(t, np.zeros(3), st.R.T @ np.array([0.0, 0.0, 9.81])))
        stack.receive(MocapSample(t, t, st.p.copy(), st.R.copy()))
        stack.receive(BaseWrench(t, np.array([0.01 * np.sin(k), 0.2, 0.01 * k]), np.zeros(3)))
        if k % 10 == 0:
            stack.receive(TactileFrame(k // 10, t, t, ref if k < n // 2 else moved))
        cmd = stack.step(t)
        tel = stack.telemetry
        out.append((cmd.thrusts.tobytes(), tel.F_tac_E.tobytes(), tel.F_ft_E.tobytes(), tel.phase))
    return out


def test_the_warm_up_leaves_the_stack_and_its_flight_as_they_were():
    cfg = build_config({})
    plant = SimPlant(cfg, 0, P0, np.eye(3), airborne=False, contact_sensors=True)
    start = plant.start()
    warmed, plain = build_stack(cfg, start, estimator=_knn()), build_stack(cfg, start, estimator=_knn())
    added = warm_up(warmed, start)
    assert isinstance(added, dict) and all(v > 0 for v in added.values())
    assert warmed.telemetry is None and not warmed.supervisor.events  # the copy flew, not the stack
    a, b = _fly(warmed, start), _fly(plain, start)
    assert a == b
    assert any(np.isfinite(np.frombuffer(r[1])).all() for r in a)  # the tactile estimate ran


def test_the_warm_up_makes_the_texture_networks_input_kernel_ready():
    """(In this process the kernel may have run before: the count says it is ready, not who made it.)"""
    import torch

    from aerotact.perception.texture import TextureClassifier, TextureRecognizer, build_resnet18

    torch.manual_seed(0)
    cfg = build_config({})
    start = SimPlant(cfg, 0, P0, np.eye(3), airborne=False, contact_sensors=True).start()
    rec = TextureRecognizer(TextureClassifier(build_resnet18(), input_size=(32, 40)), num_threads=1)
    stack = build_stack(cfg, start, estimator=_knn(), texture=rec)
    warm_up(stack, start, seconds=0.1)
    name = "aerotact.perception.texture.model._lut_channels_first"
    assert not jit.AVAILABLE or jit.signature_counts()[name] >= 1
    before = jit.signature_counts()
    rec.model.preprocess(start.tactile_reference)
    assert jit.compiled_since(before) == {}


def test_signature_counts_follow_the_first_call_of_each_type():
    import aerotact.perception.markers.lk as lk

    name = "aerotact.perception.markers.lk._frame_range"
    before = jit.signature_counts()
    assert name in before and all(isinstance(v, int) for v in before.values())
    img = np.arange(36, dtype=np.uint8).reshape(3, 4, 3)
    lk.frame_range(img)
    after = jit.signature_counts()
    assert after[name] >= max(1, before[name])
    lk.frame_range(img.astype(np.uint16))  # another type: another specialisation
    assert jit.signature_counts()[name] == after[name] + 1


class _Recogniser:
    """A texture recogniser the warm-up must neither copy nor run (a network in PyTorch, on
    its own thread)."""

    referenced = False

    def __init__(self):
        self.frames = 0

    def reset(self):
        pass

    def update(self, image, t):
        self.frames += 1
        return None

    def __deepcopy__(self, memo):
        raise AssertionError("the warm-up copied the texture recogniser")


@pytest.mark.parametrize("threaded", [False, True])
def test_the_warm_up_leaves_the_texture_recogniser_alone(threaded):
    cfg = build_config({"onboard": {"texture": {"threaded": threaded}}})
    start = SimPlant(cfg, 0, P0, np.eye(3), airborne=False, contact_sensors=True).start()
    rec = _Recogniser()
    stack = build_stack(cfg, start, estimator=_knn(), texture=rec)
    worker = stack.tactile.worker
    try:
        warm_up(stack, start, seconds=0.2)
        assert rec.frames == 0 and stack.tactile.recognizer is rec and stack.tactile.worker is worker
    finally:
        stack.finish()
