"""``FlightLog``: write a flight as MCAP (Foxglove SDK) and/or stream it live over WebSocket.

Every message is stamped with the SIM time (``log_time`` = ``round(t * 1e9)`` ns, ``t`` the
float seconds since the start of the run) and, for Foxglove schemas, the same time in the
message's ``timestamp``. Each log has its own ``foxglove.Context``: two logs open at once, or
one flight after another, never see each other's channels (the SDK's global context is not
used).

A process killed without unwinding (SIGKILL) leaves a readable file: chunks are finished every
sim second and at each phase change, and each flush ends the file in a provisional end
(``aerotact.logs.durable``), so the ``mcap`` readers read it to its last flush;
``aerotact.logs.recover_log`` makes it complete (docs/logs.md, "A flight that is killed").

Cost (2-core project machine, under load; docs/logs.md): one 100 Hz record cycle of
``vehicle`` + ``forces`` (5 sources) + ``mode`` takes about 50 us of CPU (120-200 us inside a
push flight, whose other work evicts the logger from the caches), a flush (once per
sim second) 0.2 ms, ``texture`` 14 us, a 240 x 320 JPEG ``tactile_image`` 0.18 ms.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from json.encoder import encode_basestring_ascii
from pathlib import Path
from typing import Any, Union

import numpy as np

from aerotact.logs import topics as tp
from aerotact.metadata import run_metadata

__all__ = ["FlightLog", "StaticFrames", "ForceValue", "CHUNK_SIZE"]

# Largest uncompressed chunk [bytes]: a chunk also ends there between two flushes (a sim
# second of a push flight with 10 Hz images is some 0.3 MB).
CHUNK_SIZE = 4 * 2**20

# A force sample: a push along the wall normal [N] (scalar), a force F_E (3,) [N] in frame E,
# or both as ``(F_E, push)``. NaN/None components are logged as null.
ForceValue = Union[float, Sequence[float], np.ndarray, tuple]


@dataclass(frozen=True)
class StaticFrames:
    """Fixed frames of the manipulator in the body frame B (the static part of the TF tree).

    Attributes
    ----------
    ft_pos_m : (3,) ndarray
        F/T sensing point (rod base) in B [m].
    tip_pos_m : (3,) ndarray
        GelSight pad apex in B [m].
    R_B_E : (3, 3) ndarray
        End-effector frame E (also the F/T sensor's frame) in B.
    """

    ft_pos_m: np.ndarray
    tip_pos_m: np.ndarray
    R_B_E: np.ndarray

    @classmethod
    def from_vehicle(cls, vm: Any = None) -> StaticFrames:
        """From a ``aerotact.vehicle.params.VehicleModel`` (default: the default vehicle)."""
        if vm is None:
            from aerotact.vehicle.params import VehicleModel

            vm = VehicleModel.from_config()
        return cls(np.asarray(vm.ft_pos_m, float).copy(), np.asarray(vm.tip_pos_m, float).copy(),
                   np.asarray(vm.R_B_E, float).copy())


def _quat_xyzw(R_or_q: Any) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation given as a (3, 3) matrix or a (w, x, y, z) quaternion."""
    a = R_or_q if type(R_or_q) is np.ndarray and R_or_q.dtype == np.float64 else np.asarray(R_or_q, dtype=float)
    if a.shape == (4,):
        n = float(np.linalg.norm(a))
        if not (n > 0 and math.isfinite(n)):
            raise ValueError(f"quaternion {a.tolist()} must be finite and non-zero")
        w, x, y, z = a / n
    elif a.shape == (3, 3):
        from aerotact.so3 import R_to_quat

        w, x, y, z = R_to_quat(a)
    else:
        raise ValueError(f"rotation must be a (3, 3) matrix or a (w, x, y, z) quaternion, got shape {a.shape}")
    return float(x), float(y), float(z), float(w)


def _num(x: Any) -> float | None:
    """A finite float, or None (JSON null: strict JSON has no NaN, and Foxglove rejects it)."""
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _json_num(v: float | None) -> str:
    """``json.dumps`` of a finite float or None (``float.__repr__``, as the json module writes
    floats; "null" for None)."""
    return "null" if v is None else float.__repr__(v)


def _json_float(v: float) -> str:
    """``json.dumps`` of a float (NaN and the infinities as its encoder writes them)."""
    if math.isfinite(v):
        return float.__repr__(v)
    return "NaN" if v != v else ("Infinity" if v > 0 else "-Infinity")


def _json_str(v: Any) -> str:
    """``json.dumps`` of a string (ASCII, escaped as its encoder escapes), or of any other value."""
    return encode_basestring_ascii(v) if type(v) is str else json.dumps(v)


def _split_force(name: str, value: ForceValue) -> tuple[np.ndarray | None, float | None]:
    """Force vector (3,) and/or push scalar of one ``forces`` keyword."""
    if isinstance(value, tuple) and len(value) == 2:
        vec, push = value
        v = None if vec is None else np.asarray(vec, dtype=float)
        if v is not None and v.shape != (3,):
            raise ValueError(f"{name}: force vector must have shape (3,), got {v.shape}")
        return v, (None if push is None else float(push))
    if isinstance(value, float | int) or np.ndim(value) == 0:
        return None, float(value)
    v = np.asarray(value, dtype=float)
    if v.shape != (3,):
        raise ValueError(f"{name}: give a push [N] (scalar), F_E (3,) [N] or (F_E, push); got shape {v.shape}")
    return v, None


class FlightLog:
    """Flight log writer: an MCAP file, a live Foxglove WebSocket server, or both.

    Use as a context manager; leaving the ``with`` block (normally, on an exception or on
    Ctrl-C) closes the file, so what was logged stays readable::

        with FlightLog("runs/flight.mcap", frames=vm) as log:
            log.metadata("config", {"seed": "0"})
            for ...:
                log.vehicle(t, p, R_W_B, p_ref, R_ref)
                log.forces(t, ft=(F_ft_E, push_ft), fused=(F_fused_E, push_fused), truth=push_true)
                log.mode(t, mission.phase, branch.lam, detector.in_contact)

    Parameters
    ----------
    path : str or Path or None
        MCAP file to write (parent folders are created). ``None`` with ``live=True``: live only.
    live : bool
        Also serve the log over a Foxglove WebSocket on ``live_host:live_port``.
    live_port : int
        WebSocket port; 0 picks a free one (read it back from ``live_port``).
    image_hz : float or None
        Keep at most this many tactile images per second of sim time; None keeps every frame.
    frames : VehicleModel or StaticFrames or None
        Fixed manipulator frames for the TF tree; None: those of the default vehicle. Can be
        changed later with ``static_frames``.
    pace : float or None
        If set, hold every call back so that sim time advances at most ``pace`` times real
        time (1.0 = real time), for a human watching live. None: as fast as the caller.
    overwrite : bool
        Replace an existing file at ``path`` (otherwise FileExistsError).
    jpeg_quality : int
        JPEG quality of the tactile images, 1..100.
    flush_every_s : float or None
        Finish the current MCAP chunk every this many seconds of SIM time, and at the first
        record after a phase change (``mode``), so that a process killed without unwinding
        (SIGKILL) keeps everything up to the last flush; each flush ends the file in a
        provisional end (``aerotact.logs.durable``) that makes it a complete MCAP without a
        summary. None: at phase changes and on close only (a chunk still ends at
        ``CHUNK_SIZE``, and what was written since the last flush goes to the file, without a
        provisional end, once it reaches ``DurableFile.HOLD_BYTES``).
    live_host : str
        Interface of the live server; the loopback by default (nothing leaves the machine).
    progress_path : str or Path or None
        Keep the flight's running account in this JSON file, rewritten at the flushes (at each
        phase change, else at most once a wall second) and at close (``aerotact.logs.progress``:
        phases, message counts, the force error so far).
    """

    def __init__(
        self,
        path: str | Path | None,
        live: bool = False,
        live_port: int = 8765,
        image_hz: float | None = 10.0,
        *,
        frames: Any = None,
        pace: float | None = None,
        overwrite: bool = False,
        jpeg_quality: int = 90,
        flush_every_s: float | None = 1.0,
        live_host: str = "127.0.0.1",
        progress_path: str | Path | None = None,
    ) -> None:
        import cv2
        import foxglove
        from foxglove import channels as ch

        if path is None and not live:
            raise ValueError("FlightLog needs a path, live=True, or both (got path=None, live=False)")
        if image_hz is not None and not (image_hz > 0 and math.isfinite(image_hz)):
            raise ValueError(f"image_hz={image_hz} must be a positive number or None (every frame)")
        if pace is not None and not (pace > 0 and math.isfinite(pace)):
            raise ValueError(f"pace={pace} must be a positive multiple of real time or None")
        if not (isinstance(live_port, int) and 0 <= live_port <= 65535):
            raise ValueError(f"live_port={live_port!r} must be an integer in 0..65535 (0: any free port)")
        if not (1 <= int(jpeg_quality) <= 100):
            raise ValueError(f"jpeg_quality={jpeg_quality} must be in 1..100")
        if flush_every_s is not None and not (flush_every_s > 0 and math.isfinite(flush_every_s)):
            raise ValueError(f"flush_every_s={flush_every_s} must be a positive number of sim seconds or None")
        self.path = Path(path) if path is not None else None
        self.image_hz = image_hz
        self.pace = pace
        self._jpeg = [int(cv2.IMWRITE_JPEG_QUALITY), int(jpeg_quality)]
        self._flush_every_s = flush_every_s
        self._flush_after_t = math.inf if flush_every_s is None else flush_every_s
        self._phase: str | None = None
        self._t_last = 0.0  # the latest sim time logged [s]
        self._progress = None
        self._end_state = "closed"
        self._closed = False
        self._file = None
        self._writer = None
        self._server = None
        self._ctx = foxglove.Context()
        self._m = foxglove.messages
        self._levels = {k: getattr(self._m.LogLevel, k.capitalize()) for k in tp.LOG_LEVELS}
        self._next_image_t = -math.inf
        self._wall0: float | None = None
        self._t0 = 0.0
        self.counts: dict[str, int] = {}
        if self.path is not None:
            if self.path.is_dir():
                raise IsADirectoryError(f"log path {str(self.path)!r} is a folder; give a file name such as flight.mcap")
            if self.path.exists() and not overwrite:
                raise FileExistsError(f"log {str(self.path)!r} exists; pass overwrite=True to replace it")
        if progress_path is not None:
            from aerotact.logs.progress import Progress

            self._progress = Progress(Path(progress_path), self.path.name if self.path is not None else "(live only)")
        self._static: list = []
        self.static_frames(frames)  # validated before anything is opened
        # The server first: a busy port then fails before any file is created.
        if live:
            try:
                self._server = foxglove.start_server(
                    name="aerotact", host=live_host, port=live_port, context=self._ctx,
                    capabilities=[foxglove.Capability.Time],
                )
            except Exception as exc:  # the SDK raises its own error type for a busy port
                raise OSError(f"cannot start the live Foxglove server on {live_host}:{live_port} ({exc}); "
                              "choose another port (--live-port) or 0 for a free one") from exc
        if self.path is not None:
            from aerotact.logs.durable import DurableFile

            self.path.parent.mkdir(parents=True, exist_ok=True)
            # Single-threaded compression: the flight loop already owns the (shared) cores. Each
            # chunk is built in memory and written whole when finished (disable_seeking).
            opts = foxglove.mcap.MCAPWriteOptions(compression_threads=0, disable_seeking=True,
                                                  chunk_size=CHUNK_SIZE)
            try:
                self._file = DurableFile(self.path, overwrite)
                self._writer = foxglove.open_mcap(self._file, context=self._ctx, writer_options=opts)
            except BaseException:
                self._close_sinks()
                raise
        c = self._ctx
        self._ch_pose = ch.PoseInFrameChannel(tp.TOPIC_POSE, context=c)
        self._ch_set = ch.PoseInFrameChannel(tp.TOPIC_SETPOINT, context=c)
        self._ch_tf = ch.FrameTransformsChannel(tp.TOPIC_TF, context=c)
        self._ch_img = ch.CompressedImageChannel(tp.TOPIC_IMAGE, context=c)
        self._ch_log = ch.LogChannel(tp.TOPIC_EVENTS, context=c)
        self._ch_force = {k: foxglove.Channel(topic, schema=tp.SCHEMAS["force"], context=c,
                                              metadata={"source": k, "frame": "E", "unit": "N"})
                          for k, topic in tp.FORCE_TOPICS.items()}
        self._ch_mode = foxglove.Channel(tp.TOPIC_MODE, schema=tp.SCHEMAS["mode"], context=c)
        self._ch_tex = foxglove.Channel(tp.TOPIC_TEXTURE, schema=tp.SCHEMAS["texture"], context=c)
        self._all_channels = [self._ch_pose, self._ch_set, self._ch_tf, self._ch_img, self._ch_log,
                              *self._ch_force.values(), self._ch_mode, self._ch_tex]
        self.metadata(tp.META_NAME, self._meta_info())

    def __enter__(self) -> FlightLog:
        """The log itself; ``__exit__`` closes it (on an exception too, then re-raises)."""
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            self._end_state = f"interrupted by {exc_type.__name__}"
        self.close()
        return False  # re-raise (KeyboardInterrupt included) after the file is closed

    @property
    def live_port(self) -> int | None:
        """Port of the live server (useful with ``live_port=0``); None when not live."""
        return None if self._server is None else int(self._server.port)

    @property
    def live_url(self) -> str | None:
        """``ws://host:port`` to open in Foxglove (Open connection -> Foxglove WebSocket)."""
        return None if self._server is None else f"ws://localhost:{self._server.port}"

    @property
    def closed(self) -> bool:
        return self._closed

    def _ns(self, t: float) -> int:
        """Sim time [s] -> log time [ns]; paces the caller when ``pace`` is set."""
        if self._closed:
            raise ValueError(f"FlightLog {str(self.path)!r} is closed")
        t = float(t)
        if not (t >= 0.0 and math.isfinite(t)):
            raise ValueError(f"t={t} must be finite and >= 0 (sim seconds since the start of the run)")
        if self.pace is not None:
            now = time.perf_counter()
            if self._wall0 is None:
                self._wall0, self._t0 = now, t
            ahead = self._wall0 + (t - self._t0) / self.pace - now
            if ahead > 1e-3:  # finer sleeps cost more than they smooth
                time.sleep(ahead)
        if t > self._flush_after_t:
            self.flush()
            self._flush_after_t = math.inf if self._flush_every_s is None else t + self._flush_every_s
        if t > self._t_last:
            self._t_last = t
        return int(round(t * 1e9))

    def _stamp(self, ns: int):
        s, n = divmod(ns, 1_000_000_000)
        return self._m.Timestamp(s, n)

    def _count(self, topic: str) -> None:
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def static_frames(self, frames: Any = None, ft_pos_m=None, tip_pos_m=None, R_B_E=None) -> None:
        """Set the fixed frames of the TF tree: base_link -> ft_sensor -> gelsight.

        Parameters
        ----------
        frames : VehicleModel or StaticFrames or None
            Source of the offsets; None: the default vehicle (unless all three arrays are given).
        ft_pos_m, tip_pos_m : (3,) array, optional
            F/T point and pad apex in B [m] (override ``frames``).
        R_B_E : (3, 3) array, optional
            End-effector frame in B (override ``frames``).
        """
        m = self._m
        if ft_pos_m is not None and tip_pos_m is not None and R_B_E is not None:
            sf = StaticFrames(np.asarray(ft_pos_m, float), np.asarray(tip_pos_m, float), np.asarray(R_B_E, float))
        else:
            sf = frames if isinstance(frames, StaticFrames) else StaticFrames.from_vehicle(frames)
            if ft_pos_m is not None or tip_pos_m is not None or R_B_E is not None:
                sf = StaticFrames(np.asarray(sf.ft_pos_m if ft_pos_m is None else ft_pos_m, float),
                                  np.asarray(sf.tip_pos_m if tip_pos_m is None else tip_pos_m, float),
                                  np.asarray(sf.R_B_E if R_B_E is None else R_B_E, float))
        for name, v in (("ft_pos_m", sf.ft_pos_m), ("tip_pos_m", sf.tip_pos_m)):
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be a finite (3,) vector in B [m], got {v.tolist()}")
        if sf.R_B_E.shape != (3, 3) or not np.allclose(sf.R_B_E @ sf.R_B_E.T, np.eye(3), atol=1e-6):
            raise ValueError(f"R_B_E must be a (3, 3) rotation matrix, got {sf.R_B_E.tolist()}")
        self.frames = sf
        qx, qy, qz, qw = _quat_xyzw(sf.R_B_E)
        # The tip in the F/T frame: same axes (E), offset R_E_B (tip - ft).
        d_E = sf.R_B_E.T @ (sf.tip_pos_m - sf.ft_pos_m)
        self._static = [
            (tp.FRAME_BODY, tp.FRAME_FT, m.Vector3(x=float(sf.ft_pos_m[0]), y=float(sf.ft_pos_m[1]), z=float(sf.ft_pos_m[2])),
             m.Quaternion(x=qx, y=qy, z=qz, w=qw)),
            (tp.FRAME_FT, tp.FRAME_TIP, m.Vector3(x=float(d_E[0]), y=float(d_E[1]), z=float(d_E[2])),
             m.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        ]

    def _pose(self, ts, p, R):
        """(PoseInFrame, Vector3, Quaternion) of a world-frame pose."""
        m = self._m
        if type(p) is not np.ndarray or p.dtype != np.float64:
            p = np.asarray(p, dtype=float)
        if p.shape != (3,):
            raise ValueError(f"position must have shape (3,) [m, world], got {p.shape}")
        x, y, z, w = (0.0, 0.0, 0.0, 1.0) if R is None else _quat_xyzw(R)
        p0, p1, p2 = p.tolist()
        pos = m.Vector3(x=p0, y=p1, z=p2)
        q = m.Quaternion(x=x, y=y, z=z, w=w)
        return m.PoseInFrame(timestamp=ts, frame_id=tp.FRAME_WORLD, pose=m.Pose(position=pos, orientation=q)), pos, q

    def vehicle(self, t: float, p: np.ndarray, R_world_body: np.ndarray, p_ref: np.ndarray | None = None,
                R_ref: np.ndarray | None = None) -> None:
        """Vehicle pose, its setpoint and the TF tree.

        Parameters
        ----------
        t : float
            Sim time [s].
        p : (3,) array
            CoM position in W [m] -> ``/vehicle/pose`` and TF world -> base_link.
        R_world_body : (3, 3) array or (4,) quaternion (w, x, y, z)
            Attitude ``R_W_B``.
        p_ref : (3,) array, optional
            Setpoint position in W [m] -> ``/setpoint/pose`` (not logged when None).
        R_ref : (3, 3) array or (4,) quaternion, optional
            Setpoint attitude ``R_W_Bd``; identity when None.
        """
        m = self._m
        ns = self._ns(t)
        ts = self._stamp(ns)
        pose, pos, q = self._pose(ts, p, R_world_body)
        self._ch_pose.log(pose, log_time=ns)
        tfs = [m.FrameTransform(timestamp=ts, parent_frame_id=tp.FRAME_WORLD, child_frame_id=tp.FRAME_BODY,
                                translation=pos, rotation=q)]
        # The fixed frames ride along in every /tf message, so a viewer that seeks or joins
        # late still has the whole tree (3 transforms cost ~3 us more).
        tfs += [m.FrameTransform(timestamp=ts, parent_frame_id=a, child_frame_id=b, translation=tr, rotation=q)
                for a, b, tr, q in self._static]
        self._ch_tf.log(m.FrameTransforms(transforms=tfs), log_time=ns)
        self._count(tp.TOPIC_POSE)
        self._count(tp.TOPIC_TF)
        if p_ref is not None:
            self._ch_set.log(self._pose(ts, p_ref, R_ref)[0], log_time=ns)
            self._count(tp.TOPIC_SETPOINT)
        if self._server is not None:
            self._server.broadcast_time(ns)

    def force(self, t: float, source: str, F_E: np.ndarray | None = None, push: float | None = None) -> None:
        """One force sample on ``/force/<source>`` (see ``forces``)."""
        if source not in self._ch_force:
            raise ValueError(f"unknown force source {source!r}; allowed: {', '.join(self._ch_force)}")
        v = None
        if F_E is not None:
            v = np.asarray(F_E, dtype=float)
            if v.shape != (3,):
                raise ValueError(f"{source}: F_E must have shape (3,) [N, frame E], got {v.shape}")
        self._force(self._ns(t), source, v, push)

    def _force(self, ns: int, source: str, v: np.ndarray | None, push: float | None) -> None:
        """:meth:`force` at log time ``ns``, of a known ``source``, ``v`` a (3,) float array or None."""
        x = y = z = None
        if v is not None:
            x, y, z = (_num(c) for c in v.tolist())
        # the bytes json.dumps writes for {"t", "x", "y", "z", "push"}, without its encoder's
        # cost (five messages a record tick)
        body = (f'{{"t": {float.__repr__(ns * 1e-9)}, "x": {_json_num(x)}, "y": {_json_num(y)}, '
                f'"z": {_json_num(z)}, "push": {_json_num(_num(push))}}}')
        self._ch_force[source].log(body.encode(), log_time=ns)
        self._count(tp.FORCE_TOPICS[source])

    def forces(self, t: float, *, ft: ForceValue | None = None, tactile: ForceValue | None = None,
               fused: ForceValue | None = None, truth: ForceValue | None = None,
               used: ForceValue | None = None) -> None:
        """Contact-force estimates at one instant, one JSON message per source given.

        Each value is a push along the wall normal [N] (scalar), a force ``F_E`` (3,) [N] on
        the pad in frame E, or ``(F_E, push)``; NaN components are logged as null. Topics:
        ``ft`` -> /force/ft, ``tactile`` -> /force/tactile, ``fused`` -> /force/fused,
        ``truth`` -> /force/true (simulator ground truth), ``used`` -> /force/used (what the
        controller acted on). Fields: ``t`` [s], ``x, y, z`` [N] and ``push`` [N].
        """
        pushes = {} if self._progress is not None and self._progress.in_force else None
        ns = None
        for name, value in (("ft", ft), ("tactile", tactile), ("fused", fused), ("truth", truth), ("used", used)):
            if value is not None:
                vec, push = _split_force(name, value)
                if ns is None:
                    ns = self._ns(t)  # once: the same instant for every source
                self._force(ns, name, vec, push)
                if pushes is not None:
                    pushes[name] = push
        if pushes is not None:
            self._progress.pushes(pushes)

    def mode(self, t: float, phase: Any, lam: float, in_contact: bool, abort_reason: str = "",
             phase_id: int | None = None) -> None:
        """Controller mode on ``/controller/mode``.

        Parameters
        ----------
        phase : str or IntEnum
            Mission phase; an enum (``mission.phase``) also gives ``phase_id`` (plottable).
        lam : float
            Selection switch lambda (0: motion control, 1: force control along the normal).
        in_contact : bool
            Contact detected from the marker field.
        abort_reason : str
            Why the mission aborted ('' when it did not).
        phase_id : int, optional
            Numeric phase code; default the enum's value, or -1 for a plain string.
        """
        ns = self._ns(t)
        name = getattr(phase, "name", None)
        if name is not None:
            pid = int(phase) if phase_id is None else int(phase_id)
        else:
            name, pid = str(phase), (-1 if phase_id is None else int(phase_id))
        # the bytes json.dumps writes for this dict (ASCII, its separators)
        body = (f'{{"t": {float.__repr__(ns * 1e-9)}, "phase": {_json_str(name)}, "phase_id": {int.__repr__(pid)}, '
                f'"lam": {_json_float(float(lam))}, "in_contact": {"true" if in_contact else "false"}, '
                f'"abort_reason": {_json_str(str(abort_reason))}}}')
        self._ch_mode.log(body.encode(), log_time=ns)
        self._count(tp.TOPIC_MODE)
        if name != self._phase:
            # the chunk ends at the next record tick, with whatever this one logs after the mode
            # (the phase's event) in it
            self._phase = name
            self._flush_after_t = min(self._flush_after_t, ns * 1e-9)
            if self._progress is not None:
                self._progress.phase(ns * 1e-9, name, str(abort_reason))

    def texture(self, t: float, probs: Mapping[str, float] | np.ndarray, belief: Mapping[str, float] | np.ndarray,
                label: str, classes: Sequence[str] | None = None) -> None:
        """Texture classification on ``/texture/belief``.

        Parameters
        ----------
        probs : dict class -> probability, or (K,) array
            Classifier output of the latest frame.
        belief : dict or (K,) array
            Temporal belief (same classes).
        label : str
            The belief's current label.
        classes : sequence of str, optional
            Class names for array inputs; default ``aerotact.types.TEXTURE_CLASSES`` when K = 7,
            else the keys of ``probs``.
        """
        ns = self._ns(t)
        if isinstance(probs, Mapping):
            names = list(probs) if classes is None else list(classes)
            pv = [probs[c] for c in names]
        else:
            pv = np.asarray(probs, dtype=float).ravel().tolist()
            if classes is None:
                from aerotact.types import TEXTURE_CLASSES

                if len(pv) != len(TEXTURE_CLASSES):
                    raise ValueError(f"probs has {len(pv)} entries: pass classes= (the default names "
                                     f"{len(TEXTURE_CLASSES)} classes)")
                classes = TEXTURE_CLASSES
            names = list(classes)
        bv = [belief[c] for c in names] if isinstance(belief, Mapping) else np.asarray(belief, float).ravel().tolist()
        if len(pv) != len(names) or len(bv) != len(names):
            raise ValueError(f"texture: {len(names)} classes but {len(pv)} probs and {len(bv)} belief entries")
        bd = {c: _num(b) for c, b in zip(names, bv)}
        finite = [b for b in bd.values() if b is not None]
        label = str(label)
        self._ch_tex.log({"t": ns * 1e-9, "label": label, "label_id": names.index(label) if label in names else -1,
                          "confidence": max(finite) if finite else None,
                          "prob": {c: _num(p) for c, p in zip(names, pv)}, "belief": bd}, log_time=ns)
        self._count(tp.TOPIC_TEXTURE)

    def tactile_image(self, t: float, image_rgb: np.ndarray, force: bool = False) -> bool:
        """GelSight frame -> ``/gelsight/image`` (foxglove.CompressedImage, JPEG).

        Parameters
        ----------
        image_rgb : (H, W, 3) uint8 RGB, or (H, W) uint8 gray
            The frame (the simulated camera gives 240 x 320).
        force : bool
            Log it even if the ``image_hz`` decimation would drop it.

        Returns
        -------
        bool
            Whether the frame was logged.
        """
        import cv2

        ns = self._ns(t)
        t = ns * 1e-9
        if not force and self.image_hz is not None:
            # Keep a fixed grid of 1/image_hz; the tolerance absorbs float sums of 1/30 s.
            if t < self._next_image_t - 1e-6:
                return False
            period = 1.0 / self.image_hz
            self._next_image_t = self._next_image_t + period if t - self._next_image_t < period else t + period
        img = np.asarray(image_rgb)
        if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
            raise ValueError(f"image must be uint8 (H, W, 3) RGB or (H, W) gray, got {img.dtype} {img.shape}")
        # cv2 encodes BGR; cvtColor is ~25x faster than copying a reversed-stride view
        bgr = img if img.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2BGR)
        ok, buf = cv2.imencode(".jpg", bgr, self._jpeg)
        if not ok:
            raise ValueError(f"JPEG encoding failed for an image of shape {img.shape}")
        self._ch_img.log(self._m.CompressedImage(timestamp=self._stamp(ns), frame_id=tp.FRAME_TIP,
                                                 data=buf.tobytes(), format="jpeg"), log_time=ns)
        self._count(tp.TOPIC_IMAGE)
        return True

    def event(self, t: float, text: str, level: str = "info") -> None:
        """A notable moment (contact, phase change, abort) -> ``/events`` (foxglove.Log).

        ``level``: debug, info, warning, error or fatal.
        """
        lv = self._levels.get(level)
        if lv is None:
            raise ValueError(f"unknown level {level!r}; allowed: {', '.join(tp.LOG_LEVELS)}")
        ns = self._ns(t)
        self._ch_log.log(self._m.Log(timestamp=self._stamp(ns), level=lv, message=str(text),
                                     name="aerotact"), log_time=ns)
        self._count(tp.TOPIC_EVENTS)

    def metadata(self, name: str, values: Mapping[str, Any]) -> None:
        """An MCAP metadata record (config, seed, versions). Non-string values are stored as
        JSON text. No effect for a live-only log."""
        if self._closed:
            raise ValueError(f"FlightLog {str(self.path)!r} is closed")
        if not name or not isinstance(name, str):
            raise ValueError(f"metadata name must be a non-empty string, got {name!r}")
        d = {str(k): (v if isinstance(v, str) else json.dumps(v, default=str)) for k, v in values.items()}
        if self._writer is not None and d:
            self._writer.write_metadata(name, d)
            self.flush()  # on the disk at once, with a provisional end after it

    def attach(self, name: str, data: bytes | str, media_type: str) -> None:
        """A file carried in the log (an MCAP attachment, e.g. the flight's ``config.yaml``),
        on the disk at once. No effect for a live-only log."""
        if self._closed:
            raise ValueError(f"FlightLog {str(self.path)!r} is closed")
        if not name or not isinstance(name, str):
            raise ValueError(f"attachment name must be a non-empty string, got {name!r}")
        if self._writer is not None:
            raw = data.encode() if isinstance(data, str) else bytes(data)
            self._writer.attach(log_time=int(round(self._t_last * 1e9)), create_time=time.time_ns(), name=name,
                                media_type=media_type, data=raw)
            self.flush()

    def flush(self) -> None:
        """Finish the current chunk and write it to the file, which then ends in a
        provisional end (a complete MCAP without a summary) until the next chunk; update the
        progress file."""
        if self._closed:
            return
        if self._writer is not None:
            self._writer.flush()
        if self._progress is not None:
            self._progress.update(self.counts, self._t_last)

    def _close_sinks(self) -> None:
        try:
            if self._writer is not None:
                self._writer.close()
        finally:
            if self._file is not None:
                self._file.close()
            if self._server is not None:
                self._server.stop()

    def close(self) -> None:
        """Finish the file (summary, index) and stop the live server. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._close_sinks()
        finally:
            for c in getattr(self, "_all_channels", ()):
                c.close()
            if self._progress is not None:
                self._progress.write(self.counts, self._t_last, self._end_state)

    @staticmethod
    def _meta_info() -> dict[str, str | None]:
        return {
            **run_metadata(),
            "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "log_time": "sim time, ns since the start of the run",
            "frames": "world z up; base_link = body FLU at the CoM; ft_sensor and gelsight = frame E (z along the rod into the wall)",
            "force_units": "N, frame E; push = force into the wall along its normal",
        }
