"""The benchmark groups: each times one block of the system on realistic inputs.

Every group is a function ``(fixtures, ctx) -> None`` that writes into ``ctx.result``:
``stages`` (per-call :class:`~aerotact.app.bench.timing.Timing`), ``flights`` (real-time factor,
simulated and wall seconds), ``throughput`` and ``comparisons`` (two stages timed side by
side in the same run, with the ratio of their medians). ``GROUPS`` maps the names accepted
by ``aerotact bench --only`` to these functions, in run order.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aerotact import jit
from aerotact.app.bench.fixtures import TEXTURE_SIZES, Fixtures
from aerotact.app.bench.timing import Timing, pinned, time_call, time_side_by_side

__all__ = ["BenchContext", "GROUPS"]


@dataclass
class BenchContext:
    """Settings of one run and the result being filled.

    Attributes
    ----------
    repeat : int
        Timed samples per stage; flights are flown ``min(repeat, 3)`` times.
    cpu : int or None
        CPU the single-core parts run on (None: not pinned).
    progress : callable(str)
    result : dict
        ``stages``, ``flights``, ``throughput``, ``comparisons``, ``notes``.
    """

    repeat: int = 20
    cpu: int | None = None
    progress: Callable[[str], None] = lambda _msg: None
    result: dict = field(default_factory=lambda: {
        "stages": {}, "flights": {}, "throughput": {}, "comparisons": {}, "notes": {}})

    @property
    def flight_repeat(self) -> int:
        return max(1, min(self.repeat, 3))

    def stage(self, name: str, t: Timing) -> None:
        self.result["stages"][name] = t.as_dict()

    def compare(self, name: str, numerator: str, denominator: str) -> None:
        """Record ``median(numerator) / median(denominator)`` of two stages timed side by side."""
        s = self.result["stages"]
        self.result["comparisons"][name] = {
            "numerator": numerator,
            "denominator": denominator,
            "ratio": s[numerator]["median_ms"] / s[denominator]["median_ms"],
        }


# ---------------------------------------------------------------------- tactile rendering


def bench_render(fx: Fixtures, ctx: BenchContext) -> None:
    """Contact mechanics, fast render, whole simulated frame (in contact, and untouched);
    taxim beside fast when installed (render only, the same gel states and markers)."""
    from aerotact.sensors.gelsight import GelSightModel
    from aerotact.sensors.gelsight.markers import displaced_markers_px

    m = fx.sensor
    cfg = m.config
    contacts = fx.contacts
    n = len(contacts)
    states = [m.gel_state(c) for c in contacts]
    markers = [displaced_markers_px(m.markers, s, cfg) for s in states]
    rng = np.random.default_rng(0)
    with pinned(ctx.cpu):
        ctx.stage("contact_mechanics", time_call(lambda i: m.gel_state(contacts[i % n]), ctx.repeat))
        ctx.stage("frame_fast", time_call(lambda i: m.frame(contacts[i % n], rng), ctx.repeat))
        # about half the frames of a push flight: the gel untouched, the markers at rest
        ctx.stage("frame_fast_no_contact", time_call(lambda i: m.frame(None, rng), ctx.repeat))
        fns = {"render_fast": lambda i: m.renderer.render(states[i % n], markers[i % n], rng)}
        try:
            taxim = GelSightModel(cfg, seed=0, renderer="taxim")
        except ImportError as exc:
            ctx.result["notes"]["render_taxim"] = f"not timed: {exc}"
            taxim = None
        if taxim is not None:
            t_states = [taxim.gel_state(c) for c in contacts]
            fns["render_taxim"] = lambda i: taxim.renderer.render(t_states[i % n], markers[i % n], rng)
        ctx.progress("render: fast" + (" and taxim side by side" if taxim else ""))
        for name, t in time_side_by_side(fns, ctx.repeat, inner=1).items():
            ctx.stage(name, t)
    if taxim is not None:
        ctx.compare("render_taxim_over_fast", "render_taxim", "render_fast")


# ---------------------------------------------------------------------- tracking and force


def bench_tracking(fx: Fixtures, ctx: BenchContext) -> None:
    """Marker tracking (blob map + pyramidal LK + checks) on the push frames."""
    frames = fx.frames
    tr = fx.tracker()
    n = len(frames)
    with pinned(ctx.cpu):
        ctx.stage("tracking", time_call(lambda i: tr.update(frames[i % n]), ctx.repeat, inner=n))


def bench_force(fx: Fixtures, ctx: BenchContext) -> None:
    """Each estimator alone (one feature vector) and tracking + feature + estimator per frame."""
    models = fx.force_models
    frames, feats = fx.frames, fx.features
    n = len(frames)
    with pinned(ctx.cpu):
        for name, est in models.items():
            ctx.progress(f"force: {name}")
            ctx.stage(f"force_{name}", time_call(lambda i, e=est: e.predict(feats[i % n]), ctx.repeat))
            tr = fx.tracker()

            def pipeline(i, e=est, tr=tr):
                fld = tr.update(frames[i % n])
                return e.predict(fld.feature())

            ctx.stage(f"tracking_force_{name}", time_call(pipeline, ctx.repeat, inner=n))


# ---------------------------------------------------------------------- texture


def _usable_cpus() -> int:
    """CPUs this process may run on (its affinity where the OS has one, else the machine's)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def bench_texture(fx: Fixtures, ctx: BenchContext) -> None:
    """ResNet18 texture inference per frame (resize + normalise + network + softmax): torch
    eager, onnxruntime fp32, int8 (``quantize_onnx``) and int8 after onnxruntime's
    quantisation pre-processing, at each input size, on one thread and on all CPUs."""
    from aerotact.perception.texture import OnnxTextureModel

    frames = fx.frames
    n = len(frames)
    ncpu = _usable_cpus()
    threads = [1] + ([ncpu] if ncpu > 1 else [])
    for hw in TEXTURE_SIZES:
        tag = f"{hw[0]}x{hw[1]}"
        models = fx.texture_models(hw)
        for k in threads:
            sfx = "" if k == 1 else f"_{k}t"
            ctx.progress(f"texture {tag}, {k} thread(s): eager vs onnxruntime side by side")
            fns = {
                f"texture_eager_{tag}{sfx}": models["eager"],
                f"texture_onnx_{tag}{sfx}": OnnxTextureModel(models["onnx"], num_threads=k),
                f"texture_onnx_int8_{tag}{sfx}": OnnxTextureModel(models["onnx_int8"], num_threads=k),
            }
            for mdl in fns.values():
                # the in-loop path: each frame against the sensor's reference, kept resized
                if mdl.referenced:
                    mdl.set_reference(fx.reference_frame)
            calls = {name: (lambda i, mdl=mdl: mdl.predict_proba(frames[i % n])) for name, mdl in fns.items()}
            # one thread: pinned to the flight CPU; all threads: the whole machine
            with pinned(ctx.cpu if k == 1 else None, threads=k):
                for name, t in time_side_by_side(calls, ctx.repeat, inner=1).items():
                    ctx.stage(name, t)
            ctx.compare(f"texture_eager_over_onnx_{tag}{sfx}", f"texture_eager_{tag}{sfx}", f"texture_onnx_{tag}{sfx}")
            ctx.compare(f"texture_onnx_over_int8_{tag}{sfx}", f"texture_onnx_{tag}{sfx}",
                        f"texture_onnx_int8_{tag}{sfx}")
    ctx.result["notes"]["texture"] = "; ".join(
        f"{k}: {v}" for k, v in fx.notes.items() if k.startswith("texture_"))


def bench_train(fx: Fixtures, ctx: BenchContext) -> None:
    """The demo's largest stage, the texture training, by its step: ResNet18 on 32 frames at the
    quick demo's 48 x 64 (forward, loss, backward, fused AdamW; the augmentation and the input
    left out), on two threads as the demo trains, with the smallest maps as im2col
    (``train_step_48x64``, ``TrainConfig.small_map_gemm``) and with oneDNN throughout
    (``train_step_48x64_onednn``), side by side; and one 40 mm texture panel's build (727 x 727
    px, ``make_texture``, one thread), 72 of which the demo's texture data need."""
    import torch

    from aerotact.perception.texture import build_resnet18
    from aerotact.perception.texture.train import _adamw, _small_maps_as_gemm
    from aerotact.sensors.gelsight import GelSightConfig, make_texture

    ncpu = _usable_cpus()
    threads = min(2, ncpu)
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(32, 3, 48, 64, generator=gen)
    y = torch.randint(0, 7, (32,), generator=gen)

    def stepper(gemm: bool):
        torch.manual_seed(0)
        net = build_resnet18().train()
        opt = _adamw(net.parameters(), 1e-3, 1e-4)

        def step(_i: int) -> None:
            with _small_maps_as_gemm(net, gemm):
                opt.zero_grad(set_to_none=True)
                torch.nn.functional.cross_entropy(net(x), y).backward()
                opt.step()
        return step

    ctx.progress(f"texture training step at 48 x 64, {threads} thread(s): im2col on small maps vs oneDNN")
    with pinned(None, threads=threads):
        calls = {"train_step_48x64": stepper(True), "train_step_48x64_onednn": stepper(False)}
        for name, t in time_side_by_side(calls, max(2, min(ctx.repeat, 10)), inner=1, warmup=2).items():
            ctx.stage(name, t)
    ctx.compare("train_step_48x64_over_onednn", "train_step_48x64", "train_step_48x64_onednn")
    ctx.result["notes"]["train"] = (f"{threads} thread(s), random frames; the demo's epoch is 44 such steps, its "
                                    "augmentation and a validation pass over 280 frames")
    pitch = GelSightConfig().pixel_pitch_mm
    ctx.progress("texture panel tile, 40 mm at the sensor's pitch")
    with pinned(ctx.cpu):
        t = time_call(lambda i: make_texture("wood_grain", np.random.default_rng(i), 40.0, pitch),
                      max(2, min(ctx.repeat, 5)), inner=1, warmup=1)
    ctx.stage("texture_tile_727", t)


# ---------------------------------------------------------------------- estimation, control


def bench_kf(fx: Fixtures, ctx: BenchContext) -> None:
    """Kalman updates: the generic filter (3 and 6 states) and the contact-force fusion as the
    push flight drives it (F/T at 300 Hz, a tactile frame one frame late at 30 Hz)."""
    from aerotact.estimation.fusion import ContactForceFilter, FusionConfig
    from aerotact.estimation.kalman import KalmanFilter

    rng = np.random.default_rng(0)
    zs = rng.normal(5.0, 0.5, (64, 6))
    with pinned(ctx.cpu):
        for n in (3, 6):
            kf = KalmanFilter(np.zeros(n), np.eye(n))
            H, R, Q = np.eye(n)[:3], 0.36 * np.eye(3), 1e-3 * np.eye(n)
            F = np.eye(n)

            def step(i, kf=kf, H=H, R=R, F=F, Q=Q):
                kf.predict(F, Q)
                kf.update(zs[i % 64, :3], H, R)

            ctx.stage(f"kf_predict_update_n{n}", time_call(step, ctx.repeat))
        # the noise the push flight derives for the default sensors and a paper-sized kNN
        noise = {"sigma_ft_n": 0.63, "sigma_tac_n": (0.7, 0.7, 2.1), "q_ft_bias_n_sqrt_s": 0.05}
        for name, cfg in (("fusion", FusionConfig.paper(**noise)), ("fusion_bias", FusionConfig(**noise))):
            f = ContactForceFilter(cfg)
            ft_s, tac_s = [], []
            dt = 1.0 / 300.0
            n_ticks = 300 * max(2, ctx.repeat // 5)
            for k in range(n_ticks):
                t = k * dt
                z = zs[k % 64, :3]
                if k % 10 == 0 and k >= 10:
                    t0 = time.perf_counter()
                    f.update_tactile(t - 10 * dt, t, z + 0.3, None)
                    tac_s.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                f.update_ft(t, z)
                ft_s.append(time.perf_counter() - t0)
            from aerotact.app.bench.timing import summarize

            ctx.stage(f"kf_{name}_ft_update", summarize(ft_s[100:]))
            ctx.stage(f"kf_{name}_tactile_update", summarize(tac_s[10:]))


def _vehicle():
    from aerotact.control.dynamics import RigidBodyModel
    from aerotact.control.geometric import GeometricController, MotionControlConfig
    from aerotact.so3 import rpy_to_R
    from aerotact.types import Setpoint, VehicleState
    from aerotact.vehicle import Allocator, VehicleModel

    vm = VehicleModel.from_config()
    alloc = Allocator(vm)
    body = RigidBodyModel(vm.mass_kg, vm.inertia_kgm2)
    ctrl = GeometricController(body, MotionControlConfig(), 1.0 / 300.0)
    st = VehicleState(0.0, np.array([0.01, 0, 1.5]), rpy_to_R(0.01, 0.02, 0.1), np.zeros(3), np.zeros(3))
    sp = Setpoint(0.0, np.array([0, 0, 1.5]), np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    return vm, alloc, body, ctrl, st, sp


def bench_controller(fx: Fixtures, ctx: BenchContext) -> None:
    """Geometric motion control, and the whole hybrid chain (motion + engaged force branch +
    feedback linearisation + allocation) as the push flight runs it at the controller rate."""
    from aerotact.control.force import ForceControlConfig, ForceLaw
    from aerotact.control.hybrid import HybridController

    vm, alloc, body, ctrl, st, sp = _vehicle()
    chain = HybridController(body, ctrl, ForceLaw(ForceControlConfig()), alloc, vm.R_B_E, np.eye(3)[:, [1, 2, 0]][:, 2],
                             1.0 / 300.0)
    chain.engage(st)
    with pinned(ctx.cpu):
        ctx.stage("controller_step", time_call(lambda i: ctrl.update(st, sp), ctx.repeat))
        ctx.stage("controller_hybrid_chain", time_call(lambda i: chain.update(st, sp, 4.5), ctx.repeat))


def bench_allocation(fx: Fixtures, ctx: BenchContext) -> None:
    """Wrench -> rotor thrusts: inside the attainable set, and saturated (clipped QP)."""
    vm, alloc, *_ = _vehicle()
    w_ok = vm.B @ alloc.hover_thrusts()
    w_sat = np.array([0.0, 40.0, vm.mass_kg * 9.81, 0.3, -0.2, 0.1])
    with pinned(ctx.cpu):
        ctx.stage("allocation_exact", time_call(lambda i: alloc.allocate(w_ok), ctx.repeat))
        ctx.stage("allocation_saturated", time_call(lambda i: alloc.allocate(w_sat), ctx.repeat))


def bench_physics(fx: Fixtures, ctx: BenchContext) -> None:
    """One MuJoCo step at hover, and the per-tick F/T read (true base wrench + sensor model)."""
    from aerotact.sensors.ft import FtConfig, FtSensor
    from aerotact.vehicle import Allocator
    from aerotact.world import World

    world = World()
    alloc = Allocator(world.vehicle)
    world.set_thrusts(alloc.hover_thrusts())
    omega = alloc.speeds(alloc.hover_thrusts())
    ft = FtSensor(FtConfig(), 0.315, float(np.mean(omega)), 6, world.dt, np.random.default_rng(0))
    with pinned(ctx.cpu):
        ctx.stage("physics_step", time_call(lambda i: world.step(), ctx.repeat))
        ctx.stage("ft_read", time_call(lambda i: ft.read(world.base_wrench(), omega), ctx.repeat))


# ---------------------------------------------------------------------- flights


def _flight_entry(rtfs, sims, walls, cpus=None, **extra) -> dict:
    """Medians over the flights; with ``cpus`` (the process's CPU seconds of each flight) also
    the real-time factor on CPU time, ``sim / cpu``: the flight's own cost, which the other
    jobs of a shared machine change far less than its wall time."""
    out = {"real_time_factor": statistics.median(rtfs), "sim_s": statistics.median(sims),
           "wall_s": statistics.median(walls), "n": len(rtfs), **extra}
    if cpus:
        out["cpu_s"] = statistics.median(cpus)
        out["real_time_factor_cpu"] = statistics.median(s / c for s, c in zip(sims, cpus))
    return out


def timed_flights(ctx: BenchContext, entry: str, label: str, fly_one: Callable[[int], tuple]) -> list[tuple]:
    """``ctx.flight_repeat`` results of ``fly_one(r)``, r = 0, 1, ... A flight during which this
    process compiled or loaded compiled kernels (``jit.compiled_since``: numba reads its cache at
    a kernel's first call, and compiles where there is none) is flown again with the same ``r``
    and not counted, once, with a note under ``entry + "_kernels"``: the first flight of a kind
    in a process would otherwise time that stall (a tenth of a second to seconds) as the loop's
    cost. Each result is ``(FlightResult, sim_s, cpu_s)``."""
    out: list[tuple] = []
    retried = False
    r = 0
    while len(out) < ctx.flight_repeat:
        ctx.progress(f"flight {label} {r + 1}/{ctx.flight_repeat}")
        before = jit.signature_counts()
        got = fly_one(r)
        added = jit.compiled_since(before)
        if added and not retried:
            retried = True
            ctx.result["notes"][f"{entry}_kernels"] = (
                f"flight {r + 1} compiled or loaded {sum(added.values())} kernels (numba); flown again, not counted")
            continue
        out.append(got)
        r += 1
    return out


def bench_hover(fx: Fixtures, ctx: BenchContext) -> None:
    """Physics + control alone: the hover scenario (1200 Hz physics, 300 Hz control), one core."""
    from aerotact.config import build_config
    from aerotact.sim import fly

    def one(r: int) -> tuple:
        c0 = time.process_time()
        res = fly("hover", build_config({"sim": {"duration_s": 20.0, "seed": r}}))
        return res, 20.0, time.process_time() - c0

    with pinned(ctx.cpu):
        runs = timed_flights(ctx, "hover", "hover", one)
    ctx.result["flights"]["hover"] = _flight_entry(*_columns(runs), cpu=ctx.cpu, threads=1)


def _columns(runs: list[tuple]) -> tuple[list, list, list, list]:
    """``timed_flights``' results as the RTF, sim s, wall s and CPU s of each flight."""
    return ([res.metrics["real_time_factor"] for res, _, _ in runs], [sim for _, sim, _ in runs],
            [res.wall_s for res, _, _ in runs], [cpu for _, _, cpu in runs])


def _fly_push_once(fx: Fixtures, seed: int, texture_model: str = "", threaded: bool = False, lab: bool = False,
                   batch: int = 1):
    from aerotact.config import build_config
    from aerotact.sim import fly
    from aerotact.sim.realism import EXPERIMENT_LAYER

    from aerotact.onboard.config import TextureConfig

    tex = {"model": texture_model}
    if "threaded" in TextureConfig.model_fields:  # (a tree before it, in benchmarks/ab.py: synchronous)
        tex["threaded"] = threaded
    if batch != 1:
        tex["batch"] = batch
    cfg = build_config(*([EXPERIMENT_LAYER] if lab else []),
                       {"onboard": {"force_source": "fused", "texture": tex}, "sim": {"seed": seed}})
    c0 = time.process_time()
    res = fly("push", cfg, estimator=fx.push_estimator)
    res.metrics["cpu_s"] = time.process_time() - c0  # building the plant and stack included
    return res, float(res.data["t"][-1])


def bench_push(fx: Fixtures, ctx: BenchContext) -> None:
    """The push mission in full-image mode: every camera frame (30 Hz) rendered, tracked and
    turned into a force (knn), contact detection from the marker field, fused with the F/T;
    one core."""
    _push(fx, ctx, "push")


def bench_push_lab(fx: Fixtures, ctx: BenchContext) -> None:
    """``push`` on the lab plant (``sim.realism.EXPERIMENT_LAYER``: model error, Dryden air,
    rotor and wall aerodynamics, timing jitter), as the experiments, the demo and the sweeps
    fly it; one core. No budget of its own: the plant's share of a flight's cost."""
    _push(fx, ctx, "push_lab", lab=True)


def _push(fx: Fixtures, ctx: BenchContext, entry: str, lab: bool = False) -> None:
    est = fx.push_estimator  # build before pinning: not part of the flight

    def one(r: int) -> tuple:
        res, sim_s = _fly_push_once(fx, seed=r, lab=lab)
        return res, sim_s, res.metrics["cpu_s"]

    with pinned(ctx.cpu):
        runs = timed_flights(ctx, entry, "push on the lab plant" if lab else "push", one)
    extra = {"realism": "lab"} if lab else {}
    ctx.result["flights"][entry] = _flight_entry(
        *_columns(runs), cpu=ctx.cpu, threads=1, force_estimator=est.name, **extra,
        mission_done=runs[-1][0].mission.get("phase") == "DONE")


def _push_texture(fx: Fixtures, ctx: BenchContext, kind: str, entry: str, two_cores: bool = False,
                  batch: int = 1) -> None:
    """One core (``ctx.cpu``): the recogniser synchronous (``onboard.texture.threaded`` off), the
    flight's whole cost on that core, as the budgets were first measured. ``two_cores``: the
    network on its own thread (the default of the stack), the loop and that thread free to use
    the two highest CPUs this process may use (every CPU it may use with ``--no-pin``).
    ``batch``: frames per network call (``onboard.texture.batch``)."""
    models = fx.texture_models((120, 160))
    est = fx.push_estimator
    allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    where = ctx.cpu
    if two_cores:
        if allowed is not None and len(allowed) < 2:
            ctx.result["notes"][entry] = f"skipped: needs two CPUs, this process may use {allowed}"
            return
        where = None if ctx.cpu is None or allowed is None else allowed[-2:]

    def one(r: int) -> tuple:
        res, sim_s = _fly_push_once(fx, seed=r, texture_model=str(models[kind]), threaded=two_cores, batch=batch)
        return res, sim_s, res.metrics["cpu_s"]

    with pinned(where):
        runs = timed_flights(ctx, entry, f"push with texture CNN ({kind}{', two cores' if two_cores else ''})", one)
    res = runs[-1][0]
    ctx.result["flights"][entry] = _flight_entry(
        *_columns(runs), cpu=where, threads=1, force_estimator=est.name,
        texture_model=f"{kind}_120x160", texture_threaded=getattr(res.config.onboard.texture, "threaded", False),
        texture_batch=getattr(res.config.onboard.texture, "batch", 1), estimated=False)


def bench_push_texture(fx: Fixtures, ctx: BenchContext) -> None:
    """The push flight with the texture CNN (paper input 120 x 160, onnxruntime fp32, one
    thread) on every frame (``onboard.texture.model``)."""
    _push_texture(fx, ctx, "onnx", "push_texture")


def bench_push_texture_2c(fx: Fixtures, ctx: BenchContext) -> None:
    """``push_texture`` and ``push_texture_int8`` on two cores (``*_2c``): the texture network
    on its own thread (``onboard.texture.threaded``, the default) beside the flight loop, each
    at one BLAS/OpenMP/onnxruntime thread, the OS placing the two on the two CPUs (the CPU-time
    RTF counts both threads)."""
    _push_texture(fx, ctx, "onnx", "push_texture_2c", two_cores=True)
    _push_texture(fx, ctx, "onnx_int8", "push_texture_int8_2c", two_cores=True)


def bench_push_texture_int8(fx: Fixtures, ctx: BenchContext) -> None:
    """As ``push_texture`` with the int8 model (``texture.quantize_onnx``: onnxruntime's
    pre-processing, then static QDQ; 99.50 % against 99.52 % fp32 on the paper test split,
    docs/performance.md), the one a vehicle would run; and ``push_texture_int8_batch4``, its
    network on four frames a call (``onboard.texture.batch`` 4: the same estimates, each up to 3
    frames later)."""
    _push_texture(fx, ctx, "onnx_int8", "push_texture_int8")
    _push_texture(fx, ctx, "onnx_int8", "push_texture_int8_batch4", batch=4)


def bench_jit(fx: Fixtures, ctx: BenchContext) -> None:
    """What the compiled GelSight passes (numba, ``sensors/gelsight/kernels.py``) cost a fresh
    process before its first frame: loading them from numba's cache (``jit_load_s``), and
    compiling them where there is no cache (``jit_compile_s``, in a throwaway cache folder).
    Each in a new interpreter: the first frame of a new sensor, in contact with a textured wall
    (every kernel runs)."""
    import subprocess
    import sys
    import tempfile

    code = ("import time, numpy as np; "
            "from aerotact.sensors.gelsight import GelSightModel, GelContact, kernels, make_texture, sample_patch; "
            "m = GelSightModel(seed=0); c = m.config; "
            "tile = make_texture('diamond_vinyl', np.random.default_rng(1), 40.0, c.pixel_pitch_mm); "
            "tex = sample_patch(tile, c.pixel_pitch_mm, (20.0, 18.0), 0.3, c.shape, c.pixel_pitch_mm); "
            "t1, c1 = time.perf_counter(), time.process_time(); "
            "m.frame(GelContact(5.0, (0.5, 0.2), 0.001, texture_mm=tex), np.random.default_rng(0)); "
            "print(time.perf_counter() - t1, time.process_time() - c1, kernels.AVAILABLE)")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, env_extra in (("jit_load_s", {}), ("jit_compile_s", {"NUMBA_CACHE_DIR": tmp})):
            env = dict(os.environ, OMP_NUM_THREADS="1", **env_extra)
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)
            if r.returncode != 0:
                ctx.result["notes"][name] = f"not measured: {r.stderr.strip().splitlines()[-1:]}"
                continue
            first_s, cpu_s, available = r.stdout.split()
            out[name] = {"value": float(first_s), "unit": "s", "cpu_s": float(cpu_s), "compiled": available == "True",
                         "note": "first contact frame of a new process (its NumPy passes included)"}
    ctx.result["throughput"].update(out)


# ---------------------------------------------------------------------- throughput


def bench_calibration(fx: Fixtures, ctx: BenchContext) -> None:
    """Calibration-data generation (``aerotact.datasets.force``, one process): presses per
    second, each rendered twice (half and full load) and tracked."""
    _ = fx.calibration  # generated once per run; timed when generated
    ctx.result["throughput"]["calibration_samples_per_s"] = {
        "value": fx.n_presses / fx.calibration_s, "samples": fx.n_presses, "wall_s": fx.calibration_s,
        "workers": 1, "note": "includes building the simulated sensor once (~1 s)"}


GROUPS: dict[str, Callable[[Fixtures, BenchContext], None]] = {
    "allocation": bench_allocation,
    "controller": bench_controller,
    "physics": bench_physics,
    "kf": bench_kf,
    "render": bench_render,
    "tracking": bench_tracking,
    "calibration": bench_calibration,
    "force": bench_force,
    "texture": bench_texture,
    "train": bench_train,
    "hover": bench_hover,
    "push": bench_push,
    "push_lab": bench_push_lab,
    "push_texture": bench_push_texture,
    "push_texture_int8": bench_push_texture_int8,
    "push_texture_2c": bench_push_texture_2c,
    "jit": bench_jit,
}
