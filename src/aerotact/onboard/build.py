"""Build the onboard stack from the configuration tree: load its models, fill in the derived
settings (``onboard.derive``), plan the mission. The stack's model of its vehicle comes from
``config.vehicle``; nothing of the plant is handed over but the ``PlantStart`` message."""

from __future__ import annotations

import copy
import logging
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from aerotact.control.trajectory import Trajectory
from aerotact.onboard.config import TextureConfig
from aerotact.onboard.derive import mission_plan, resolve_onboard
from aerotact.onboard.stack import OnboardStack
from aerotact.types import BaseWrench, ImuSample, MocapSample, PlantStart, Setpoint, StateEstimate, TactileFrame
from aerotact.vehicle.params import VehicleModel

__all__ = ["build_stack", "load_force_estimator", "load_texture_recognizer", "warm_up"]

log = logging.getLogger(__name__)


def load_force_estimator(path: str | Path):
    """The tactile force model at ``path``; a missing file names the commands that make one."""
    from aerotact.perception.force import load_model

    p = Path(path) if path else None
    if p is None or not p.is_file():
        raise FileNotFoundError(
            f"tactile force model {str(p)!r} not found (onboard.tactile.force_model); `make demo` builds the default "
            "one, or make one with `aerotact dataset force --out force.h5 && aerotact train force --data force.h5 "
            "--model knn --out knn.force`"
        )
    est, _ = load_model(p)
    return est


def load_texture_recognizer(path: str | Path, config: TextureConfig | None = None):
    """The texture model at ``path`` (``.onnx`` or ``.pt``) with the temporal belief, on one
    thread (the flight loop is single-threaded); a missing file names the commands that make one."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(
            f"texture model {str(p)!r} not found (onboard.texture.model); make one with `aerotact dataset texture "
            "--per-class 200 --out tex.h5 && aerotact train texture --data tex.h5 --preset quick --out tex.pt` "
            "(writes tex.onnx)"
        )
    from aerotact.perception.texture import TextureRecognizer

    c = config or TextureConfig()
    return TextureRecognizer(p, memory=c.memory, contact=c.contact, num_threads=1)


def build_stack(config, start: PlantStart, *, reference: Trajectory | None = None, estimator=None,
                texture=None) -> OnboardStack:
    """The onboard stack of ``config`` (an ``aerotact.config.Config``).

    Parameters
    ----------
    config : Config
    start : PlantStart
    reference : Trajectory, optional
        A reference flight; None: the contact mission of ``config.onboard.mission``.
    estimator : ForceEstimator, optional
        Instead of loading ``onboard.tactile.force_model``.
    texture : TextureRecognizer, optional
        Instead of loading ``onboard.texture.model`` (empty: no texture recognition).
    """
    vehicle = VehicleModel.from_config(config.vehicle)
    if reference is not None:
        return OnboardStack(resolve_onboard(config), vehicle, start, reference=reference)
    ob = config.onboard
    if estimator is None:
        estimator = load_force_estimator(ob.tactile.force_model)
    if texture is None and ob.texture.model:
        texture = load_texture_recognizer(ob.texture.model, ob.texture)
    return OnboardStack(resolve_onboard(config, estimator.test_rmse_xyz_n), vehicle, start,
                        plan=mission_plan(config), force_estimator=estimator, texture=texture)


def warm_up(stack: OnboardStack, start: PlantStart, seconds: float = 1.0) -> dict[str, int]:
    """Compile (or load from numba's cache) the kernels ``stack`` runs, before it flies.

    A kernel compiles on its first call: on a fresh install the stack's first ticks after
    arming would stall for seconds (the autopilot's offboard-loss failsafe fires after 0.5-1 s
    without a setpoint), and even loading the machine code from the cache takes milliseconds
    a kernel. So a flight on a vehicle runs ``seconds`` of ticks first on a copy of the stack,
    standing at ``start`` on the ground: the messages of every stream the stack takes
    (IMU at rest, mocap or the autopilot's estimate, F/T samples, ``start``'s tactile reference
    frame at 30 Hz, each a frame late, as a camera's are). The copy shares nothing with
    ``stack`` (its models are copied; no texture network: that runs in onnxruntime or PyTorch,
    not numba; the network's input, compiled, is made from the reference frame once), so the
    flight is the same as without it.

    Returns ``{"module.function": specialisations added}`` of the kernels it made ready.
    """
    from aerotact import jit

    before = jit.signature_counts()
    t0 = time.perf_counter()
    tac = stack.tactile
    skip = {} if tac is None else {id(tac.recognizer): None, id(tac.worker): None}
    dry = copy.deepcopy(stack, skip)
    if tac is not None:
        dry.tactile.recognizer = dry.tactile.worker = None
    st = start.state
    g = float(stack.config.gravity_m_s2)
    accel_B = st.R.T @ np.array([0.0, 0.0, g])  # the specific force at rest: +g up
    ref = start.tactile_reference
    dt = stack.dt
    n = max(1, int(round(seconds / dt)))
    frame_every = max(1, int(round(1.0 / (30.0 * dt))))
    autopilot = stack.config.state_source == "autopilot"
    for k in range(1, n + 1):
        t = k * dt
        dry.receive(ImuSample(t, np.zeros(3), accel_B.copy()))
        if autopilot:
            dry.receive(StateEstimate(t, replace(st, t=t)))
        else:
            dry.receive(MocapSample(t, t, st.p.copy(), st.R.copy()))
        if stack.ft is not None:
            dry.receive(BaseWrench(t, np.zeros(3), np.zeros(3)))
            if ref is not None and k % frame_every == 0:  # captured a frame period before it arrives
                dry.receive(TactileFrame(k // frame_every, t - (frame_every - 1) * dt, t, ref))
        dry.step(t)
    _warm_branches(dry, copy.deepcopy(stack.supervisor), start, (n + 1) * dt)
    rec = None if tac is None else tac.recognizer
    if ref is not None and hasattr(getattr(rec, "model", None), "preprocess"):
        rec.model.preprocess(ref)  # its input kernel (a look-up a pixel); nothing kept
    added = jit.compiled_since(before)
    log.info("onboard stack warmed up in %.2f s: %d kernel specialisations made ready", time.perf_counter() - t0,
             sum(added.values()))
    return added


def _warm_branches(dry: OnboardStack, sup, start: PlantStart, t: float) -> None:
    """The calls a stack standing on the ground does not make, on the copy ``dry``: a holding
    setpoint (the trajectory's are read-only arrays, a numba type of their own), force control,
    and, on ``sup`` (a copy of the supervisor before any tick: the dry run's constant readings
    made it find the F/T stuck and the camera frozen), the F/T-tactile agreement window (in force
    control only)."""
    st = start.state
    xs = replace(st, t=t)
    z = np.zeros(3)
    hold = [st.p.copy(), z, st.R.copy()]
    for a in hold:
        a.flags.writeable = False
    sp = Setpoint(t, hold[0], hold[1], hold[1], hold[2], hold[1])
    dry.control.update(xs, sp, 0.0)
    if dry.n_W is None:
        return
    dry.control.engage(xs)
    dry.control.update(xs, sp, 1.0)
    state_stream = "autopilot" if dry.config.state_source == "autopilot" else "mocap"
    ages = {s: 0.0 for s in ("imu", "ft", "tactile", state_stream)}
    pushes = {"ft": 1.0, "tactile": 1.0, "fused": 1.0}
    c = sup.config
    f0 = np.zeros(3)  # (writeable, as the stack's forces are)
    for k in range(int(round((c.jump_window_s + c.jump_base_s) / dry.dt)) + 2):
        sup.check(t + k * dry.dt, ages, 0.0, None, f0, f0, pushes, True, False)
