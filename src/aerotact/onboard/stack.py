"""``OnboardStack``: everything the vehicle's computer runs, in the paper's Fig. 2 order.

    IMU + mocap (or an autopilot's estimate) -> state estimate
    GelSight frames -> tactile pipeline: markers -> force, contact event, texture belief
    F/T samples     -> mean of the period -> compensation (rod weight, inertia) -> tare
    F/T + tactile   -> fusion (Kalman filter, tactile fused at its capture time)
    mission + supervisor -> setpoint and the switch lambda
    hybrid motion-force control -> allocation -> command

It knows the world only through the messages of ``aerotact.types``, handed in with
:meth:`OnboardStack.receive` as they arrive (any order between streams; each stream in time
order), and it answers each controller tick, :meth:`OnboardStack.step`, with one command.
No ground truth, no simulator object and no plant object crosses that boundary.

Message order. Each stream's messages must arrive newer than the last one received; one that
is not (a stale or duplicated message) raises :class:`StaleMessageError` naming the stream,
its time and the last one's. Within that rule a tactile frame may arrive late (one frame, the
camera's latency): it is fused at its capture time (``estimation.fusion``). Of several
motion-capture fixes received between two ticks the newest is fused; of several IMU samples
the newest is used.

A reference flight (hover, waypoints, ...) has no wall: the stack then runs the state
estimate, the reference and the motion controller only, and needs no F/T or tactile messages.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from aerotact import jit
from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.force import ForceLaw
from aerotact.control.geometric import GeometricController
from aerotact.control.hybrid import HybridController
from aerotact.control.mission import Phase, PushMission
from aerotact.control.trajectory import Trajectory
from aerotact.estimation.contact_force import FtCompensator, FtTare, tactile_to_E
from aerotact.estimation.fusion import ContactForceFilter
from aerotact.estimation.state import StateEstimator
from aerotact.onboard.config import OnboardConfig
from aerotact.onboard.derive import MissionPlan, is_resolved
from aerotact.onboard.tactile import TactilePipeline
from aerotact.onboard.supervisor import Supervisor
from aerotact.onboard.telemetry import TactileResult, Telemetry
from aerotact.smallvec import all_finite
from aerotact.types import (
    AttitudeThrustCommand,
    BaseWrench,
    Command,
    ImuSample,
    MocapSample,
    PlantStart,
    RotorThrustCommand,
    StateEstimate,
    TactileFrame,
    VehicleState,
    WrenchCommand,
)
from aerotact.vehicle.allocation import Allocator
from aerotact.vehicle.params import VehicleModel

__all__ = ["OnboardStack", "StaleMessageError", "ReferenceMission"]

_NAN3 = np.full(3, np.nan)
_ZERO6 = np.zeros(6)


class StaleMessageError(ValueError):
    """A message is not newer than the last one of its stream."""


class ReferenceMission:
    """A reference flight: the mission is a trajectory to follow, without contact."""

    force_control = False
    phase = -1
    abort_reason = ""

    def __init__(self, reference: Trajectory):
        self.traj = reference

    def update(self, t: float, state: VehicleState, in_contact: bool, push_n: float):
        return self.traj.sample(t)

    def describe(self) -> dict:
        return {}


class OnboardStack:
    """The onboard stack (see module docstring).

    Parameters
    ----------
    config : OnboardConfig
        Resolved (``aerotact.onboard.derive.resolve_onboard``: no derived field left null).
    vehicle : VehicleModel
        The stack's model of its vehicle (allocation, dynamics, rod, sensor mounting).
    start : PlantStart
        Pose at t = 0 and the tactile reference frame.
    plan : MissionPlan, optional
        The contact mission: where to push (the paper's flight, or a tour of several contacts).
    reference : Trajectory, optional
        Or a reference flight. Exactly one of ``plan`` and ``reference``.
    force_estimator : ForceEstimator
        Tactile force model (with ``plan``).
    texture : TextureRecognizer, optional
        Texture recognition on every frame (with ``plan``; it does not steer the flight). With
        ``onboard.texture.threaded`` or ``onboard.texture.batch`` a frame's estimate comes with a
        later frame's result (``TactileResult.textures``) and the last ones from :meth:`finish`.
    """

    def __init__(self, config: OnboardConfig, vehicle: VehicleModel, start: PlantStart, *,
                 plan: MissionPlan | None = None, reference: Trajectory | None = None,
                 force_estimator=None, texture=None):
        if (plan is None) == (reference is None):
            raise ValueError("give the stack exactly one of plan (a contact mission) and reference (a trajectory)")
        if not is_resolved(config):
            raise ValueError("the onboard config has derived fields left null; build it with "
                             "aerotact.onboard.derive.resolve_onboard(config, ...)")
        c = config
        self.config = c
        self.vehicle = vehicle
        self.dt = 1.0 / c.rate_hz
        self.R_B_E = vehicle.R_B_E
        self.plan = plan
        self.n_W = None if plan is None else plan.n_W
        self._n_W_c = None if plan is None else np.ascontiguousarray(plan.n_W, dtype=float)  # (the kernel's)
        # state estimate: mocap + IMU (or the autopilot's)
        self.estimator = StateEstimator(c.estimator, self.dt, c.estimator.mocap_pos_noise_m, c.gravity_m_s2,
                                        start.state)
        if plan is None:
            self.tactile = self.ft = self.tare = self.fusion = None
            self.mission = ReferenceMission(reference)
        else:
            if force_estimator is None:
                raise ValueError("a contact mission needs a tactile force estimator (onboard.tactile.force_model)")
            if start.tactile_reference is None:
                raise ValueError("a contact mission needs the GelSight's no-contact reference frame (PlantStart)")
            # tactile pipeline: markers -> force, contact, texture
            self.tactile = TactilePipeline(start.tactile_reference, force_estimator, c.tactile, texture,
                                           threaded=c.texture.threaded, batch=c.texture.batch)
            # F/T compensation + tare: every source that uses the F/T uses it re-tared against the
            # free flight before each contact (the tactile contact event, the same for all sources)
            self.ft = FtCompensator(*vehicle.rod_assembly(), self.R_B_E)
            self.tare = FtTare(c.ft.window_s, c.ft.guard_s, c.ft.drift_n_sqrt_s)
            # fusion of the F/T and tactile contact force
            src = c.force_source
            self.fusion = ContactForceFilter(c.fusion, use_ft=src in ("ft", "fused"),
                                             use_tactile=src in ("tactile", "fused"))
            # mission + supervisor
            self.mission = self._push_mission(c, vehicle, start, plan)
        self.supervisor = Supervisor(c.supervisor, c.force_source, c.mission.max_force_n, vehicle.mass_kg,
                                     contact=plan is not None, dt=self.dt, max_push_hold_s=c.mission.max_force_hold_s)
        # hybrid motion-force control -> allocation
        body = RigidBodyModel(vehicle.mass_kg, vehicle.inertia_kgm2, c.gravity_m_s2)
        self.control = HybridController(body, GeometricController(body, c.motion, self.dt), ForceLaw(c.force),
                                        Allocator(vehicle), self.R_B_E, self.n_W, self.dt)
        self._t = -math.inf
        self._t0 = math.nan
        self._stepped = False
        self._fix_fused = False
        self._applied_force_B = np.zeros(3)
        self._imu: ImuSample | None = None
        self._mocap: MocapSample | None = None
        self._autopilot: StateEstimate | None = None
        self._frames: list[TactileFrame] = []
        self._ft_sum = [0.0, 0.0, 0.0]  # this period's F/T forces summed, Python floats [N]
        self._ft_n = 0
        self._last = {"imu": -math.inf, "mocap": -math.inf, "autopilot": -math.inf, "ft": -math.inf,
                      "tactile": -math.inf}
        self.F_ft_E = _NAN3
        self.F_tac_E = _NAN3
        self.telemetry: Telemetry | None = None
        self.missing = {"imu": 0, "ft": 0, "autopilot": 0}
        # the tick's normal and pushes by one compiled call where numba loads; False: NumPy's
        # products in Python (the reference, the same numbers)
        self.compiled = _normal_pushes_c is not None

    @staticmethod
    def _push_mission(c: OnboardConfig, vehicle: VehicleModel, start: PlantStart, plan: MissionPlan) -> PushMission:
        """The push mission from the start pose to the plan's contacts; refused when the wall
        cannot be reached."""
        z0 = vehicle.ground_height_m
        mission = PushMission(c.mission, c.trajectory, start.state.p, plan.contact_points_W, plan.R_world_wall,
                              vehicle.tip_pos_m, z0)
        for hp in mission.hover_points:
            if hp[2] < z0 + 0.2 or float(np.linalg.norm(hp[:2])) > 10.0:
                raise ValueError(f"the wall cannot be reached: hover point {np.round(hp, 2).tolist()} "
                                 "(needs to be above the floor and within 10 m)")
        return mission

    # ------------------------------------------------------------------ in

    def receive(self, msg) -> None:
        """Take one message from the plant (see the module docstring for the order rules)."""
        if isinstance(msg, BaseWrench):
            self._check("ft", msg.t)
            if self.ft is not None:
                f = msg.force
                v = f.tolist() if isinstance(f, np.ndarray) else [float(x) for x in f]
                self.supervisor.ft_sample(f, v)
                # the period's sum in Python floats (the same additions as a (3,) array's +=)
                s = self._ft_sum
                self._ft_sum = [s[0] + v[0], s[1] + v[1], s[2] + v[2]]
                self._ft_n += 1
        elif isinstance(msg, ImuSample):
            self._check("imu", msg.t)
            self._imu = msg
        elif isinstance(msg, MocapSample):
            self._check("mocap", msg.t_capture)
            self._mocap = msg
        elif isinstance(msg, TactileFrame):
            self._check("tactile", msg.t_capture)
            if self.tactile is not None:
                self._frames.append(msg)
        elif isinstance(msg, StateEstimate):
            self._check("autopilot", msg.state.t)
            self._autopilot = msg
        else:
            raise TypeError(f"the stack takes BaseWrench (F/T), ImuSample, MocapSample, TactileFrame and "
                            f"StateEstimate messages, not {type(msg).__name__}")

    def fault(self, t: float, stream: str, what: str) -> None:
        """A finding of the plant's safety layer (``hardware.plant``: offboard lost, the
        autopilot's link silent): the supervisor logs it and the mission retreats at the next
        :meth:`step`."""
        self.supervisor.outside_fault(t, stream, what)

    def _check(self, stream: str, t: float) -> None:
        last = self._last[stream]
        if not t > last:
            raise StaleMessageError(f"{stream} message at t={t!r} s is not newer than the last one received "
                                    f"(t={last!r} s): each stream must arrive in time order")
        self._last[stream] = t

    # ------------------------------------------------------------------ tick

    def step(self, t: float) -> Command:
        """One controller tick at time ``t`` [s]: process what arrived, return the command."""
        if not t > self._t:
            raise StaleMessageError(f"step at t={t!r} s is not after the last step (t={self._t!r} s)")
        self._t = t
        if math.isnan(self._t0):
            self._t0 = t
        imu = self._imu
        # state estimate
        xs = self._state(t, imu)
        frames: tuple[TactileResult, ...] = ()
        n_E = biases = None
        in_contact = False
        push_used = 0.0
        if self.plan is not None:
            frames = self._contact_force(t, imu)
            # the fused estimate and each source's push, once a tick (the supervisor, the
            # controller and the telemetry read the same numbers)
            F_fused = self.fusion.estimate()
            n_E, pushes, biases = self._normal_pushes(xs.R)
            # the supervisor checks every stream and may degrade the force source
            sup = self._supervise(t, imu, n_E, pushes)
            source = sup.source
            F_used = self.F_ft_E if source == "ft" else self.F_tac_E if source == "tactile" else F_fused
            in_contact = sup.contact_state(t, self.tactile.in_contact, pushes["ft"], self.mission.force_control)
            # push along the wall normal = - F_c . n (F_c acts on the pad, out of the wall); no
            # measurement yet outside force control reads as no push, inside it is a fault
            push_used = pushes[source] if all_finite(F_used) else (0.0 if not self.mission.force_control else math.nan)
            if sup.abort_reason and not self.mission.abort_reason:
                self.mission.abort(t, sup.abort_reason)
        else:
            F_fused = pushes = None
            self._supervise(t, imu, n_E, None)
        # mission
        sp = self.mission.update(t, xs, in_contact, push_used)
        # the switch lambda: force control while the mission asks for it and the contact holds;
        # a contact lost in force control releases the push at once (the mission holds where the
        # vehicle is, and retreats when it does not come back; a touch that rebounded at once
        # approaches again)
        force = self.mission.force_control and in_contact
        if self.mission.force_control and not in_contact and self.control.engaged:
            self.mission.hold_at(xs.p, t)
        if force and not self.control.engaged:
            self.control.engage(xs)
        elif not force and self.control.engaged:
            self.control.release()
        # hybrid motion-force control -> allocation
        res = self.control.update(xs, sp, push_used if math.isfinite(push_used) else 0.0)
        self._applied_force_B = res.wrench[:3]
        self._stepped = True
        self.telemetry = self._telemetry(t, xs, sp, biases, push_used, res, frames, F_fused, pushes)
        return self._command(t, sp, res)

    def _normal_pushes(self, R: np.ndarray) -> tuple[np.ndarray, dict[str, float], tuple[float, float]]:
        """The wall's normal in E at the attitude ``R`` (``R_W_B``), ``n_E = (R R_B_E)^T n_W``,
        and along it each force source's push ``-F . n_E`` (``{"ft", "tactile", "fused"}``) and
        the fusion's two biases as pushes (F/T, tactile) [N]: NumPy's products, by one compiled
        call where numba loads (the same numbers: tests/onboard/test_stack_kernels.py)."""
        fu = self.fusion
        i_ft, i_tac = fu.bias_index
        if _normal_pushes_c is not None and self.compiled:
            fn, n_W = _normal_pushes_c, self._n_W_c
        else:
            fn, n_W = _normal_pushes, self.n_W
        n_E, p_ft, p_tac, p_fused, b_ft, b_tac = fn(R, self.R_B_E, n_W, self.F_ft_E, self.F_tac_E, fu.kf.x, i_ft,
                                                    i_tac)
        return n_E, {"ft": p_ft, "tactile": p_tac, "fused": p_fused}, (b_ft, b_tac)

    def _supervise(self, t: float, imu: ImuSample | None, n_E: np.ndarray | None,
                   pushes: dict[str, float] | None) -> Supervisor:
        """Hand this tick's evidence to the supervisor: stream ages, the mocap innovation, the
        force balance of the vehicle, each source's push (``pushes``, [N]; None without a
        contact mission)."""
        sup = self.supervisor
        t0 = self._t0
        unused = "mocap" if self.config.state_source == "autopilot" else "autopilot"
        ages = {s: t - max(last, t0) for s, last in self._last.items() if s != unused}
        innovation = self.estimator.innovation_m if self._fix_fused else 0.0
        if self.plan is None:
            sup.check(t, ages, innovation, None, self._applied_force_B, _ZERO6[:3], {}, False, False)
            return sup
        # the measured contact force on the pad: the F/T's (whatever steers the push: it is the
        # more accurate), the tactile estimate when the F/T is not trusted
        F_c = self.F_tac_E if "ft" in sup.unhealthy or not all_finite(self.F_ft_E) else self.F_ft_E
        F_c_B = self.R_B_E @ F_c if all_finite(F_c) else _ZERO6[:3]
        phase = self.mission.phase
        airborne = phase in (Phase.APPROACH, Phase.FORCE, Phase.TRANSIT)
        sup.check(t, ages, innovation, None if imu is None else imu.accel, self._applied_force_B, F_c_B, pushes,
                  self.mission.force_control, airborne)
        return sup

    def _state(self, t: float, imu: ImuSample | None) -> VehicleState:
        if self.config.state_source == "autopilot":
            if self._autopilot is None:
                self.missing["autopilot"] += 1
                return self.estimator.state()
            return self._autopilot.state
        if self._stepped:
            if imu is not None and imu.t > self.estimator.t:
                self.estimator.predict(imu)
            else:
                self.missing["imu"] += 1
        self._fix_fused = self._mocap is not None
        if self._fix_fused:
            self.estimator.correct(self._mocap)
            self._mocap = None
        return self.estimator.state()

    def _contact_force(self, t: float, imu: ImuSample | None) -> tuple[TactileResult, ...]:
        """F/T compensation, the tactile frames that arrived, tare and fusion; sets ``F_ft_E`` and
        ``F_tac_E``."""
        # F/T: the mean of this period's samples, compensated for the rod's weight and inertia
        n = self._ft_n
        if n and imu is not None:
            s0, s1, s2 = self._ft_sum
            F_ft_raw = self.ft.contact_force_of([s0 / n, s1 / n, s2 / n], imu)
        else:
            self.missing["ft"] += 1
            F_ft_raw = _NAN3
        self._ft_sum = [0.0, 0.0, 0.0]
        self._ft_n = 0
        # tactile frames: track -> estimate -> contact -> fuse at capture time
        results = []
        for frame in self._frames:
            r, std_S = self.tactile.process(frame)
            self.supervisor.tactile_frame(frame.image, r.field.frame_valid)
            if r.contact_started:
                # A contact begins: re-zero the F/T on the free flight before it, and restart the
                # filter's bias priors (the F/T's from that tare). No new tare (a detector
                # flicker): the F/T zero and its drift estimate stay; the tactile offset restarts.
                new_tare = self.config.ft.retare and self.tare.freeze(t)
                self.fusion.start_contact(t, self.tare.std if new_tare else None)
            if std_S is not None:
                self.F_tac_E = tactile_to_E(r.force_S)
                std_E = np.abs(tactile_to_E(std_S))
                self.fusion.update_tactile(frame.t_capture, t, self.F_tac_E, std_E, in_contact=r.in_contact)
            else:
                self.fusion.update_tactile(frame.t_capture, t, None)
            results.append(r)
        self._frames = []
        # tare: a light touch is not free flight
        self.tare.update(t, F_ft_raw, self.tactile.touching)
        self.F_ft_E = F_ft_raw - self.tare.value
        self.fusion.update_ft(t, self.F_ft_E)
        return tuple(results)

    def _command(self, t: float, sp, res) -> Command:
        out = self.config.output
        if out == "thrusts":
            return RotorThrustCommand(t, res.thrusts)
        if out == "wrench":
            return WrenchCommand(t, self.control.tau_prime.copy())
        return AttitudeThrustCommand(t, sp.R.copy(), sp.omega.copy(), self.control.tau_prime[:3].copy())

    def _telemetry(self, t, xs, sp, biases, push_used, res, frames, F_fused, pushes) -> Telemetry:
        m, ctl = self.mission, self.control
        if self.fusion is not None:
            # pushes along the normal (this tick's, see step); a source with nothing yet (NaN)
            # reads NaN
            push_ft, push_tac, push_fused = pushes["ft"], pushes["tactile"], pushes["fused"]
            bias_ft, bias_tac = biases
            in_contact, touching = self.tactile.in_contact, self.tactile.touching
        else:
            F_fused, push_ft, push_tac, push_fused, bias_ft, bias_tac = _NAN3, math.nan, math.nan, math.nan, 0.0, 0.0
            in_contact = touching = False
        return Telemetry(
            t=t, state=xs, setpoint=sp, phase=int(m.phase), abort_reason=m.abort_reason, lam=ctl.lam,
            in_contact=in_contact, touching=touching, F_ft_E=self.F_ft_E, F_tac_E=self.F_tac_E, F_fused_E=F_fused,
            push_ft=push_ft, push_tac=push_tac, push_fused=push_fused, push_used=push_used,
            u=ctl.u if ctl.lam else 0.0, bias_ft=bias_ft, bias_tac=bias_tac, tau=ctl.tau, tau_prime=ctl.tau_prime,
            thrusts=res.thrusts, saturated=bool(res.saturated), frames=frames,
        )

    # ------------------------------------------------------------------ out

    @property
    def done(self) -> bool:
        """The mission is over (landed); never for a reference flight."""
        return self.mission.phase == Phase.DONE

    def finish(self) -> list:
        """At the end of a flight: the texture estimates still in flight or kept
        (``TextureEstimate``, in frame order: with ``onboard.texture.threaded`` or ``batch``), and
        the recogniser's thread stopped."""
        return self.tactile.finish() if self.tactile is not None else []

    def abandon(self) -> None:
        """After a flight's own error: :meth:`finish`, its estimates and any error of theirs
        dropped (a second error of the same broken flight; the flight's is the one to raise)."""
        try:
            self.finish()
        except Exception:
            pass

    def report(self) -> dict:
        """The mission's account and the blocks' counters, after a flight."""
        info = self.mission.describe()
        if self.plan is None:
            return info
        info.update({
            "n_W": self.plan.n_W.tolist(), "wall_p": self.plan.wall_p.tolist(),
            "wall_R": self.plan.R_world_wall.tolist(),
            "fusion_skipped": dict(self.fusion.skipped), "fusion_updates": dict(self.fusion.updates),
            "ft_tares": self.tare.tares, "fusion_bias_states": self.config.fusion.bias_states,
            "contact_events": [(e.t_s, e.kind) for e in self.tactile.detector.events],
            "missing": dict(self.missing),
            "supervisor_events": [asdict(e) for e in self.supervisor.events],
            "force_source_final": self.supervisor.source,
            "residual_peak_n": self.supervisor.residual_peak_n,
        })
        return info


def _normal_pushes(R, R_B_E, n_W, F_ft, F_tac, x, i_ft, i_tac):
    """:meth:`OnboardStack._normal_pushes`' numbers: ``n_E`` (3,), the pushes of the F/T, the
    tactile and the fused forces (``x[:3]``), and of the fusion's biases ``x[i:i + 3]`` (zeros
    where ``i`` < 0), as NumPy's products give them (the reference of the compiled call)."""
    n_E = (R @ R_B_E).T @ n_W
    z = np.zeros(3)
    b_ft = x[i_ft:i_ft + 3] if i_ft >= 0 else z
    b_tac = x[i_tac:i_tac + 3] if i_tac >= 0 else z
    return (n_E, -float(F_ft @ n_E), -float(F_tac @ n_E), -float(x[:3] @ n_E), -float(b_ft @ n_E),
            -float(b_tac @ n_E))


def _normal_pushes_kernel(R, R_B_E, n_W, F_ft, F_tac, x, i_ft, i_tac):  # pragma: no cover - compiled
    """:func:`_normal_pushes` compiled (numba's ``np.dot`` makes NumPy's BLAS calls: the same sums;
    ``n_W^T M`` is the ``M^T n_W`` of NumPy's transposed view, without a strided argument)."""
    n_E = np.dot(n_W, np.dot(R, R_B_E))
    z = np.zeros(3)
    b_ft = x[i_ft:i_ft + 3] if i_ft >= 0 else z
    b_tac = x[i_tac:i_tac + 3] if i_tac >= 0 else z
    return (n_E, -np.dot(F_ft, n_E), -np.dot(F_tac, n_E), -np.dot(x[:3], n_E), -np.dot(b_ft, n_E),
            -np.dot(b_tac, n_E))


_normal_pushes_c = jit.njit(_normal_pushes_kernel)
