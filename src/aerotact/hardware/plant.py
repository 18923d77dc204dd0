"""``HardwarePlant``: the onboard stack's plant made of three devices, with a safety layer.

In (to the stack, each message on the stack's clock, seconds since the flight's t = 0):

- ``StateEstimate`` from the autopilot (``PX4Link``: ``ODOMETRY``, else ``ATTITUDE_QUATERNION``
  + ``LOCAL_POSITION_NED``), for ``onboard.state_source: autopilot``;
- ``ImuSample`` from the autopilot's ``HIGHRES_IMU`` (FRD -> FLU): the stack compensates the
  F/T for the rod's inertia with it and its supervisor checks the vehicle's force balance;
- ``BaseWrench`` per Net F/T record (``NetFTClient``); a record whose status word is nonzero
  is the sensor saying its reading is bad: it is dropped and logged, not handed on;
- ``TactileFrame`` per camera frame (``CameraSource``: a GelSight Mini, or the frame stream).

Out: the stack's ``AttitudeThrustCommand`` as ``SET_ATTITUDE_TARGET`` (``PX4Link.send_command``,
``onboard.output: attitude_thrust``); a thrust beyond what the rotors make is scaled down along
its direction and logged (never a raised exception in flight).

Safety layer:

- :meth:`HardwarePlant.start` returns only when every stream is alive (a heartbeat, a state
  estimate, an IMU sample, an F/T record, a tactile frame); the caller arms afterwards
  (:meth:`engage`: setpoints stream first, then arm and OFFBOARD, as PX4 requires). Which
  stream is dead is named in the error.
- In flight, a stale stream (F/T, tactile, state, IMU) reaches the supervisor as the age of its
  last message: it degrades or retreats (``onboard.supervisor``). What the plant itself finds
  (the autopilot leaving OFFBOARD, the link going silent, a camera or F/T fault) is a
  :class:`Fault` in :attr:`faults` and, for the first two, an outside finding handed to the
  stack (``OnboardStack.fault``): the supervisor's retreat. After the retreat the autopilot's
  own failsafe (offboard loss -> land) takes over when the setpoints stop.

Time. Two pacings:

- ``realtime`` (a real vehicle): the link's clock is ``time.monotonic``; ticks come at the
  controller rate of the wall clock.
- ``lockstep`` (hardware-in-the-loop against emulators that step in simulation time): the
  autopilot's stamps are simulation time; each tick waits for the autopilot's state of that
  tick (its ``ODOMETRY``), so the flight is as fast as both processes compute and means the
  same on a loaded machine. A silence longer than ``silence_s`` of wall time is the link
  going silent; the plant then ticks on the wall clock.

No ground truth: :meth:`truth` and :meth:`frame_truth` return None, :meth:`crash` "" (on
hardware the supervisor and the autopilot's failsafe judge the flight).
"""

from __future__ import annotations

import logging
import math
import select
import time
from dataclasses import dataclass

import numpy as np

from aerotact.clock import Clock
from aerotact.hardware.mavlink import autopilot_time
from aerotact.types import BaseWrench, ImuSample, PlantStart, StateEstimate, TactileFrame

__all__ = ["HardwarePlant", "Fault", "StreamsDead", "PACINGS"]

log = logging.getLogger(__name__)

PACINGS = ("lockstep", "realtime")


class StreamsDead(RuntimeError):
    """A stream the flight needs did not come alive before arming."""


@dataclass(frozen=True)
class Fault:
    """One finding of the plant: ``t`` stack time [s], ``stream`` (``ft``, ``tactile``,
    ``state``, ``offboard``), ``kind`` (``status``, ``gap``, ``short``, ``garbled``,
    ``wrong_header``, ``frame_size``, ``unplugged``, ``silent``, ``mode``...), ``what``."""

    t: float
    stream: str
    kind: str
    what: str


class HardwarePlant:
    """The devices as a plant (see module docstring).

    Parameters
    ----------
    camera : aerotact.hardware.camera.CameraSource
    netft : aerotact.hardware.netft.NetFTClient
        Started (streaming) by :meth:`start`.
    link : aerotact.hardware.mavlink.PX4Link
        Built with ``clock=plant.link_clock`` and, for ``lockstep``, ``start=False``.
    rate_hz : int
        The stack's controller rate (``onboard.rate_hz``): one tick per command.
    pacing : str
        ``lockstep`` or ``realtime``.
    R_E_ft : (3, 3) ndarray, optional
        The F/T sensor's own axes into the stack's F/T frame (E axes), when mounted turned.
    silence_s : float
        Wall time without an autopilot state after which the link is silent [s].
    state_max_age_s : float
        Oldest state estimate handed on [s] (link clock).
    """

    def __init__(self, camera, netft, link, rate_hz: int, pacing: str = "realtime", R_E_ft=None,
                 silence_s: float = 1.0, state_max_age_s: float = 0.1):
        if pacing not in PACINGS:
            raise ValueError(f"pacing {pacing!r} is not known; allowed: {', '.join(PACINGS)}")
        self.camera, self.netft, self.link = camera, netft, link
        self.clock = Clock(int(rate_hz))
        self.command_divisor = 1
        self.T = 1.0 / rate_hz
        self.pacing = pacing
        self.R_E_ft = None if R_E_ft is None else np.asarray(R_E_ft, float)
        self.silence_s = float(silence_s)
        self.state_max_age_s = float(state_max_age_s)
        self.faults: list[Fault] = []
        self.findings: list[tuple[str, str]] = []   # (stream, what) for the stack, taken by pop_findings
        self._L = 0.0                # link time [s]: monotonic (realtime) or the autopilot's sim time (lockstep)
        self._t_zero = math.nan      # link time of the stack's t = 0
        self._t = 0.0                # stack time of the present tick
        self._wall_next = math.nan
        self._last_state_t = -math.inf
        self._last_imu_t = -math.inf
        self._last_ft_t = -math.inf
        self._last_frame_t = -math.inf
        self._engaged = False
        self._offboard_seen = False   # a heartbeat said OFFBOARD (the ack comes first)
        self._silent = False
        self._wall_state = time.monotonic()
        self._seen_faults: dict[str, int] = {}
        self.counts = {"states": 0, "imu": 0, "ft_records": 0, "ft_dropped_status": 0, "frames": 0,
                       "setpoints": 0, "saturated_setpoints": 0}
        self.latency: dict[str, list[float]] = {"ft_age_s": [], "state_age_s": [], "frame_age_s": []}
        # wall times (time.monotonic) by message key, to join with the sender's: the transport's delay
        self.sp_wall: dict[int, float] = {}     # SET_ATTITUDE_TARGET time_boot_ms -> sent
        self.ft_wall: dict[int, float] = {}     # rdt_sequence -> received
        self.state_wall: dict[int, float] = {}  # ODOMETRY time_usec -> received
        self.frame_wall: dict[int, float] = {}  # frame index -> received

    # ------------------------------------------------------------------ time

    def link_clock(self) -> float:
        """The link's time [s]: pass as ``PX4Link(clock=plant.link_clock)``."""
        return time.monotonic() if self.pacing == "realtime" else self._L

    @property
    def time(self) -> float:
        """Stack time of the present tick [s]."""
        return self._t

    def _stack_t(self, link_t: float) -> float:
        return link_t - self._t_zero

    # ------------------------------------------------------------------ start, arm

    def _service(self) -> None:
        if self.pacing == "lockstep":
            self.link.service(self._L)

    def _autopilot_t(self) -> float:
        """Stamp of the newest ODOMETRY (else ATTITUDE_QUATERNION) [s] (the autopilot's clock),
        -inf before any."""
        got = self.link.latest("ODOMETRY") or self.link.latest("ATTITUDE_QUATERNION")
        return -math.inf if got is None else autopilot_time(got[1])

    def _follow_autopilot_clock(self) -> None:
        """Lock-step, before the stack's setpoints drive it: the emulator runs on its own, so the
        link's time follows the newest autopilot stamp."""
        if self.pacing == "lockstep":
            t = self._autopilot_t()
            if math.isfinite(t):
                self._L = max(self._L, t)

    def _wait_lockstep(self, timeout_s: float) -> bool:
        """Poll the link until a new autopilot state arrives (the emulator stepped one tick on
        the setpoint just sent), and take its stamp as the link's time; False after
        ``timeout_s`` of wall time."""
        deadline = time.monotonic() + timeout_s
        last = self._autopilot_t()
        while True:
            self.link.service(self._L)
            now = self._autopilot_t()
            if now > last + 1e-7:
                self._L = now
                self.state_wall[int(round(now * 1e6))] = time.monotonic()
                self._wall_state = time.monotonic()
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self._wait_readable(min(left, 0.05))

    def _wait_readable(self, timeout_s: float) -> None:
        """Block until the link's socket has data (or ``timeout_s``): no sleep granularity in the
        lock-step hand-over, which on a loaded machine is most of its cost."""
        port = getattr(self.link._transport, "port", None)
        try:
            select.select([port.fileno()], [], [], timeout_s)
        except (AttributeError, OSError, ValueError):  # a link without a socket (serial): poll
            time.sleep(min(timeout_s, 0.0005))

    def start(self, timeout_s: float = 10.0, tactile_reference: np.ndarray | None = None) -> PlantStart:
        """Wait until every stream is alive; the stack's start (the state now, and the gel's
        no-contact frame: ``tactile_reference`` or the first camera frame).

        Raises
        ------
        StreamsDead
            Naming each stream that sent nothing within ``timeout_s`` [s] of wall time.
        """
        self.netft.start()
        deadline = time.monotonic() + timeout_s
        alive = {"heartbeat": False, "state": False, "imu": False, "ft": False, "tactile": False}
        ref = tactile_reference
        while not all(alive.values()) and time.monotonic() < deadline:
            self._follow_autopilot_clock()
            self._service()
            alive["heartbeat"] = self.link.status().connected
            alive["state"] = self.link.state_estimate(max_age_s=math.inf) is not None
            alive["imu"] = self.link.latest("HIGHRES_IMU") is not None
            if self.netft.read_new(timeout_s=0.0):
                alive["ft"] = True
            frame = self.camera.read(timeout_s=0.01)
            if frame is not None:
                alive["tactile"] = True
                if ref is None:
                    ref = frame.image
            time.sleep(0.005)
        dead = [k for k, v in alive.items() if not v]
        if dead:
            raise StreamsDead(f"not arming: no {', '.join(dead)} within {timeout_s:g} s (camera {self.camera.spec}, "
                              f"Net F/T {self.netft.host}:{self.netft.port}, MAVLink {self.link.url})")
        st = self.link.state_estimate(max_age_s=math.inf).state
        self._t_zero = self._L if self.pacing == "lockstep" else time.monotonic()
        from dataclasses import replace

        return PlantStart(replace(st, t=0.0), ref)

    def idle_while(self, fn):
        """``fn()`` on a thread of its own while this thread keeps taking every stream (the
        frame stream's sender drops a reader that falls half a second behind, and a UDP
        socket's buffer drops what overflows it); ``fn``'s result, or its exception raised
        here. For the work between :meth:`start` and :meth:`engage` (building the stack, its
        models loaded, and its warm-up)."""
        import threading

        out: dict = {}

        def run() -> None:
            try:
                out["value"] = fn()
            except BaseException as exc:  # raised again in the caller's thread
                out["error"] = exc

        th = threading.Thread(target=run, name="aerotact-idle-work", daemon=True)
        th.start()
        while th.is_alive():
            self._follow_autopilot_clock()
            self._service()
            self.netft.read_new(timeout_s=0.0)
            self.camera.read(timeout_s=0.0)
            th.join(0.005)
        if "error" in out:
            raise out["error"]
        return out["value"]

    def engage(self, idle_setpoint, prestream_s: float, timeout_s: float = 5.0) -> None:
        """Stream ``idle_setpoint`` (an ``AttitudeThrustCommand`` that holds the vehicle on the
        ground), switch to OFFBOARD and arm. In lock-step each setpoint advances the emulator one
        tick. Raises RuntimeError naming what the autopilot refused."""
        n = max(1, int(math.ceil(prestream_s / self.T)) + 2)
        for _ in range(n):
            self._tick_idle(idle_setpoint)
        # OFFBOARD first (PX4 takes it disarmed, with a setpoint stream), then arm: the vehicle
        # never runs the autopilot's own hold on the ground
        from aerotact.hardware.mavlink_codec import mavlink2 as M

        self.link.request_offboard()
        self._idle_until(idle_setpoint, lambda st: st.mode == "OFFBOARD", timeout_s, "switch to OFFBOARD",
                         M.MAV_CMD_DO_SET_MODE)
        self.link.request_arm(True)
        self._idle_until(idle_setpoint, lambda st: st.armed, timeout_s, "arm", M.MAV_CMD_COMPONENT_ARM_DISARM)
        self._engaged = True
        # the flight's t = 0 is now: what came before belongs to the ground
        self._t_zero = self._L if self.pacing == "lockstep" else time.monotonic()
        self._last_state_t = self._last_imu_t = self._last_ft_t = self._last_frame_t = -math.inf
        self._wall_next = time.monotonic()
        self._wall_state = time.monotonic()

    def _idle_until(self, sp, cond, timeout_s: float, what: str, command: int) -> None:
        """Stream ``sp`` until the autopilot accepts ``command`` (its COMMAND_ACK; the heartbeat
        that shows it comes at 1 Hz) or its heartbeat shows ``cond``; RuntimeError naming a
        refusal or the timeout."""
        for _ in range(int(timeout_s / self.T)):
            self._tick_idle(sp)
            ack = self.link.ack(command)
            if cond(self.link.status()) or ack == 0:  # MAV_RESULT_ACCEPTED
                return
            if ack not in (None, 5):  # 5: MAV_RESULT_IN_PROGRESS
                break
        st = self.link.status()
        raise RuntimeError(f"the autopilot did not {what} within {timeout_s:g} s (MAV_RESULT {self.link.ack(command)}, "
                           f"mode {st.mode or 'unknown'}, armed {st.armed}, MAVLink {self.link.url})")

    def _tick_idle(self, sp) -> None:
        from dataclasses import replace

        self._follow_autopilot_clock()
        self.link.send_command(replace(sp, t=self._L), saturate=True)
        self._advance_link()
        self.netft.read_new(timeout_s=0.0)
        self.camera.read(timeout_s=0.0)

    # ------------------------------------------------------------------ Plant protocol

    def sense(self, k: int, t: float) -> list:
        """The messages that arrived by this tick, on the stack's clock (``t`` = stack time)."""
        self._t = t
        out: list = []
        self._read_state(t, out)
        self._read_ft(t, out)
        self._read_camera(t, out)
        self._check_link(t)
        return out

    def _read_state(self, t: float, out: list) -> None:
        se = self.link.state_estimate(max_age_s=self.state_max_age_s)
        if se is not None:
            # lock-step: the autopilot's stamps are the simulation's time, the link's own clock
            ts = self._stack_t(self._autopilot_t() if self.pacing == "lockstep" else se.state.t)
            if ts > self._last_state_t:
                from dataclasses import replace

                self._last_state_t = ts
                out.append(StateEstimate(t, replace(se.state, t=ts)))
                self.counts["states"] += 1
                self.latency["state_age_s"].append(t - ts)
        got = self.link.latest("HIGHRES_IMU")
        if got is not None:
            m = got[1]
            ti = self._stack_t(m.time_usec * 1e-6 + (0.0 if self.pacing == "lockstep" else self._imu_offset(got)))
            if ti > self._last_imu_t:
                from aerotact.hardware.frames import frd_to_flu

                self._last_imu_t = ti
                out.append(ImuSample(ti, frd_to_flu([m.xgyro, m.ygyro, m.zgyro]), frd_to_flu([m.xacc, m.yacc, m.zacc])))
                self.counts["imu"] += 1

    def _imu_offset(self, got) -> float:
        """Realtime: the autopilot's clock onto the link's, by the receive time of this message
        (an upper bound of the offset; the IMU's own delay is a few ms)."""
        t_recv, m = got
        return t_recv - m.time_usec * 1e-6

    def _read_ft(self, t: float, out: list) -> None:
        recs = self.netft.read_new(timeout_s=0.0)
        self._ft_faults(t)
        for r in recs:
            self.ft_wall[r.rdt_sequence] = r.t_host_s
        good = [r for r in recs if not r.status]
        self.counts["ft_dropped_status"] += len(recs) - len(good)
        self.counts["ft_records"] += len(good)
        if not good:
            return
        from aerotact.hardware.netft import to_ft_sample

        # RDT records carry no time: in lock-step they are this period's samples, evenly spaced
        # up to this tick; on hardware each is stamped when it was taken off the socket
        n = len(good)
        for i, r in enumerate(good):
            if self.pacing == "lockstep":
                tf = t - self.T + (i + 1) * self.T / n
            else:
                tf = r.t_host_s - self._t_zero
            tf = max(tf, self._last_ft_t + 1e-9)
            self._last_ft_t = tf
            out.append(to_ft_sample(r, tf, self.R_E_ft))
        self.latency["ft_age_s"].append(t - self._last_ft_t)

    def _ft_faults(self, t: float) -> None:
        st = self.netft.stats()
        for kind in ("lost", "status_errors", "short", "garbled", "wrong_header"):
            n = st[kind]
            if n > self._seen_faults.get(f"ft.{kind}", 0):
                self._seen_faults[f"ft.{kind}"] = n
                self._fault(t, "ft", {"lost": "gap", "status_errors": "status"}.get(kind, kind),
                            f"Net F/T {st['last_fault']} ({kind} {n} so far)")

    def _read_camera(self, t: float, out: list) -> None:
        cam = self.camera
        while True:
            f = cam.read(timeout_s=0.0)
            if f is None:
                break
            tc = f.t_capture_s - self._t_zero  # the sender's capture stamp, on the link's clock
            if tc <= self._last_frame_t or tc > t + 1e-9:
                self._fault(t, "tactile", "order", f"camera frame {f.index} captured at {tc:.4f} s is not after the "
                            f"last ({self._last_frame_t:.4f} s) or is from the future; skipped")
                continue
            self._last_frame_t = tc
            out.append(TactileFrame(f.index, tc, t, f.image))
            self.counts["frames"] += 1
            self.frame_wall[f.index] = f.t_received_s
            self.latency["frame_age_s"].append(t - tc)
        for kind, n in cam.faults.items():
            if n > self._seen_faults.get(f"cam.{kind}", 0):
                self._seen_faults[f"cam.{kind}"] = n
                self._fault(t, "tactile", kind, f"camera {cam.spec}: {cam.last_fault}")

    def _check_link(self, t: float) -> None:
        if not self._engaged:
            return
        st = self.link.status()
        self._offboard_seen = self._offboard_seen or st.mode == "OFFBOARD"
        if self._offboard_seen and st.connected and st.mode != "OFFBOARD" and \
                not any(f.stream == "offboard" for f in self.faults):
            self._fault(t, "offboard", "mode", f"the autopilot left OFFBOARD (mode {st.mode or 'unknown'}): its "
                        "failsafe flies the vehicle", finding=True)
        silent = (time.monotonic() - self._wall_state > self.silence_s) if self.pacing == "lockstep" \
            else not self.link.link_alive()
        if silent and not self._silent:
            self._silent = True
            self._fault(t, "state", "silent", f"MAVLink link {self.link.url} silent (no autopilot state for "
                        f"{time.monotonic() - self._wall_state:.2f} s of wall time)", finding=True)

    def _fault(self, t: float, stream: str, kind: str, what: str, finding: bool = False) -> None:
        self.faults.append(Fault(round(t, 6), stream, kind, what))
        log.warning("hardware plant t=%.3f s: %s", t, what)
        if finding:
            self.findings.append((stream, what))

    def pop_findings(self) -> list[tuple[str, str]]:
        """What the stack must act on (offboard lost, link silent) since the last call."""
        out, self.findings = self.findings, []
        return out

    def apply(self, cmd) -> None:
        """Send the stack's ``AttitudeThrustCommand`` (its time on the link's clock)."""
        from dataclasses import replace

        t_send = time.monotonic()  # before the send: the receiver may run before this process resumes
        sp = self.link.send_command(replace(cmd, t=cmd.t + self._t_zero), saturate=True)
        self.sp_wall[int((self.link_clock() - self.link._t0) * 1000) & 0xFFFFFFFF] = t_send
        self.counts["setpoints"] += 1
        self.counts["saturated_setpoints"] += int(sp.saturated)

    def advance(self) -> None:
        """Wait for the next tick: the autopilot's state of it (lock-step), or the wall clock."""
        self._advance_link()

    def _advance_link(self) -> None:
        if self.pacing == "lockstep" and not self._silent:
            if self._wait_lockstep(self.silence_s):
                return
            self._silent_wall()
            return
        if self.pacing == "lockstep":  # silent: tick on the wall clock, on the link's time
            self._L += self.T
        self._wall_next = (time.monotonic() if math.isnan(self._wall_next) else self._wall_next) + self.T
        delay = self._wall_next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if self.pacing == "realtime":
            self._L = time.monotonic()
        self._service()

    def _silent_wall(self) -> None:
        # the lock-step wait ran out: the link is silent from here on; tick on the wall clock
        self._silent = True
        self._fault(self._t, "state", "silent", f"MAVLink link {self.link.url} silent (no autopilot state for "
                    f"{self.silence_s:g} s of wall time)", finding=True)
        self._wall_next = time.monotonic()

    def stop_setpoints(self) -> None:
        """Stop streaming setpoints: the autopilot's offboard-loss failsafe takes over."""
        self.link.stop_setpoints()

    def truth(self):
        """None: hardware has no ground truth."""
        return None

    def frame_truth(self, index: int):
        return None

    def crash(self, p_ref, max_err_m: float, max_tilt_deg: float) -> str:
        return ""

    @property
    def frames_dropped(self) -> int:
        return int(self.camera.dropped)

    def close(self) -> None:
        for dev in (self.netft, self.camera, self.link):
            try:
                dev.close()
            except Exception as exc:  # closing what may already be gone; the flight's result stands
                log.debug("closing %s: %s", type(dev).__name__, exc)
