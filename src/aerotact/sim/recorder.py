"""What a flight records: time series at the recorder rate (truth beside the stack's
telemetry), one row per tactile frame, and the flight log (MCAP / live view).

Channels of every flight (``MOTION_FIELDS``) and of contact missions (``CONTACT_FIELDS``);
every row stamped with ``t``. Truth comes from the plant (``PlantTruth``, ``TactileTruth``),
estimates and commands from the stack (``Telemetry``, ``TactileResult``).
"""

from __future__ import annotations

import math

import numpy as np

from aerotact.smallvec import all_finite
from aerotact.so3 import R_to_rpy, rotation_angle

__all__ = ["Recorder", "MOTION_FIELDS", "CONTACT_FIELDS", "FlightRecorder", "FrameLog"]

MOTION_FIELDS = {
    "p": 3,  # true CoM position, W [m]
    "p_ref": 3,  # reference position, W [m]
    "p_est": 3,  # estimated position, W [m]
    "v": 3,  # true velocity, W [m/s]
    "rpy": 3,  # true roll, pitch, yaw [rad]
    "rpy_ref": 3,  # reference roll, pitch, yaw [rad]
    "att_err": 1,  # geodesic attitude error [rad]
    "omega": 3,  # true body rates [rad/s]
    "tau_cmd": 6,  # allocated wrench tau' in B [N, N m]
    "thrust_cmd": 6,  # commanded rotor thrusts [N]
    "rotor_speed": 6,  # rotor speeds [rad/s]
    "saturated": 1,  # allocation saturated (0/1)
}

CONTACT_FIELDS = {
    "phase": 1,  # mission phase (control.mission.Phase)
    "lam": 1,  # force-motion switch lambda
    "in_contact": 1,  # the stack's contact detector (0/1)
    "push_true": 1,  # true push along the wall normal [N]
    "push_ft": 1,  # F/T push (compensated, tared), estimated normal [N]
    "push_tac": 1,  # tactile push (latest valid frame) [N]
    "push_fused": 1,  # fused push [N]
    "push_used": 1,  # the push the controller used [N]
    "u": 1,  # push commanded by the force law [N]
    "shear_true": 1,  # true in-plane force on the pad [N]
    "tac_bias": 1,  # the filter's tactile offset along the normal [N]
    "ft_bias": 1,  # the filter's F/T drift along the normal [N]
    "wall_gap": 1,  # true distance of the pad apex in front of the wall face [m] (negative: behind)
    "push_peak": 1,  # largest true push since the last record [N] (every tick with sim.track_push_peaks)
}


class Recorder:
    """Fixed-layout recorder.

    Parameters
    ----------
    fields : dict of str -> int
        Name and width of each channel (1 for scalars). ``t`` is always recorded.
    capacity : int
        Maximum number of rows.
    """

    def __init__(self, fields: dict[str, int], capacity: int):
        self.fields = {"t": 1, **fields}
        # One row-major table, each channel a view of its columns: a row is one write
        # (``append_row``, the flight recorder's ~3,500 rows a push flight) instead of one per channel.
        self.width = sum(self.fields.values())
        self._table = np.full((capacity, self.width), np.nan)
        self._data = {}
        a = 0
        for k, w in self.fields.items():
            self._data[k] = self._table[:, a : a + w] if w > 1 else self._table[:, a]
            a += w
        self.n = 0
        self.capacity = capacity

    def append(self, t: float, **values) -> None:
        """Add one row; channels not given stay NaN."""
        i = self.n
        if i >= self.capacity:
            raise IndexError(f"recorder is full ({self.capacity} rows)")
        d = self._data
        d["t"][i] = t
        for k, v in values.items():
            d[k][i] = v
        self.n = i + 1

    def append_row(self, row: list) -> None:
        """Add one row given whole: ``width`` numbers, ``t`` first, then every channel's in
        the order of ``fields`` (None stands for NaN, as in :meth:`append`)."""
        i = self.n
        if i >= self.capacity:
            raise IndexError(f"recorder is full ({self.capacity} rows)")
        if len(row) != self.width:
            raise ValueError(f"a row has {self.width} numbers, got {len(row)}")
        self._table[i] = row
        self.n = i + 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded channels, trimmed to the rows written (contiguous copies)."""
        return {k: v[: self.n].copy() for k, v in self._data.items()}


def _push_of(F_E: np.ndarray, push: float):
    return (F_E, push) if all_finite(F_E) else None


class FlightRecorder:
    """Time series, frames and the flight log of one flight.

    Parameters
    ----------
    capacity : int
        Rows of the time series.
    contact : bool
        A contact mission (adds ``CONTACT_FIELDS`` and the per-frame record).
    log : aerotact.logs.FlightLog, optional
    snapshot_every : int
        Keep every n-th tactile frame as a JPEG with its markers (0: none).
    texture_classes : sequence of str, optional
        The texture recogniser's classes (for the log).
    """

    def __init__(self, capacity: int, contact: bool, log=None, snapshot_every: int = 0, texture_classes=None):
        self.contact = contact
        self.rec = Recorder({**MOTION_FIELDS, **(CONTACT_FIELDS if contact else {})}, capacity)
        self.frames = FrameLog(snapshot_every)
        self.log = log
        self.classes = texture_classes
        self._phase_seen = None

    def tactile(self, results, plant) -> None:
        """The frames the stack processed this tick, joined with their truth, and the texture
        estimates that came with them (of these frames, or of the frames before them with a
        threaded recogniser)."""
        log = self.log
        for r in results:
            frame = r.frame
            self.frames.add(frame, plant.frame_truth(frame.index), r.force_S, r.field)
            if log is not None:
                log.tactile_image(frame.t_capture, frame.image)
            for tex in r.textures:
                self.texture(tex)

    def texture(self, tex) -> None:
        """One texture estimate (``TextureEstimate``), stamped with its frame's time: the
        estimates come in frame order, the k-th of the k-th frame."""
        self.frames.add_texture(tex)
        log = self.log
        if log is not None:
            log.texture(tex.t_s, tex.probs, tex.belief, tex.texture, classes=self.classes)
            if tex.event is not None:
                log.event(tex.t_s, f"texture recogniser: {tex.event.kind}")

    def record(self, t: float, truth, tel) -> None:
        """One row at a record tick: plant truth and the stack's latest telemetry."""
        s, sp = truth.state, tel.setpoint
        try:
            row = self._row(t, truth, tel)
        except (AttributeError, TypeError):  # a value that is no array or number: channel by channel
            row = None
        if row is not None and len(row) == self.rec.width:
            self.rec.append_row(row)
            if self.log is not None:
                self._log_tick(t, truth, tel)
            return
        row = dict(p=s.p, p_ref=sp.p, p_est=tel.state.p, v=s.v, rpy=R_to_rpy(s.R), rpy_ref=R_to_rpy(sp.R),
                   att_err=rotation_angle(s.R, sp.R), omega=s.omega, tau_cmd=tel.tau_prime,
                   thrust_cmd=tel.thrusts, rotor_speed=truth.rotor_speed, saturated=float(tel.saturated))
        if self.contact:
            row.update(phase=float(tel.phase), lam=tel.lam, in_contact=float(tel.in_contact), push_true=truth.push_n,
                       push_ft=tel.push_ft, push_tac=tel.push_tac, push_fused=tel.push_fused,
                       push_used=tel.push_used, u=tel.u, shear_true=truth.shear_n, tac_bias=tel.bias_tac,
                       ft_bias=tel.bias_ft, wall_gap=truth.wall_gap_m, push_peak=truth.push_peak_n)
        self.rec.append(t, **row)
        if self.log is not None:
            self._log_tick(t, truth, tel)

    def _row(self, t: float, truth, tel) -> list:
        """The channels of :meth:`record` as one flat row of Python floats (the same numbers:
        float64 and Python floats convert exactly), in the recorder's field order."""
        s, sp = truth.state, tel.setpoint
        row = [t, *s.p.tolist(), *sp.p.tolist(), *tel.state.p.tolist(), *s.v.tolist(), *R_to_rpy(s.R).tolist(),
               *R_to_rpy(sp.R).tolist(), rotation_angle(s.R, sp.R), *s.omega.tolist(), *tel.tau_prime.tolist(),
               *tel.thrusts.tolist(), *truth.rotor_speed.tolist(), float(tel.saturated)]
        if self.contact:
            row += [float(tel.phase), tel.lam, float(tel.in_contact), truth.push_n, tel.push_ft, tel.push_tac,
                    tel.push_fused, tel.push_used, tel.u, truth.shear_n, tel.bias_tac, tel.bias_ft,
                    truth.wall_gap_m, truth.push_peak_n]
        return row

    def _log_tick(self, t: float, truth, tel) -> None:
        """One record tick into the flight log (true pose, setpoint, every force, the mode)."""
        from aerotact.control.mission import Phase

        log = self.log
        log.vehicle(t, truth.state.p, truth.state.R, tel.setpoint.p, tel.setpoint.R)
        if not self.contact:
            return
        log.forces(t, ft=_push_of(tel.F_ft_E, tel.push_ft), tactile=_push_of(tel.F_tac_E, tel.push_tac),
                   fused=_push_of(tel.F_fused_E, tel.push_fused), truth=truth.push_n, used=tel.push_used)
        phase = Phase(tel.phase)
        log.mode(t, phase, tel.lam, tel.in_contact, tel.abort_reason)
        if phase != self._phase_seen:
            level = "warning" if tel.abort_reason and phase == Phase.RETREAT else "info"
            log.event(t, f"phase {phase.name}" + (f" ({tel.abort_reason})" if level == "warning" else ""), level)
            self._phase_seen = phase


class FrameLog:
    """Per tactile frame: ground truth, the force estimate and the texture recogniser's output
    (the k-th estimate is the k-th frame's: :meth:`add_texture` may come a frame after
    :meth:`add`)."""

    def __init__(self, snapshot_every: int = 0) -> None:
        self.rows: dict[str, list] = {k: [] for k in ("t", "truth_texture", "truth_contact", "truth_push_n",
                                                      "force_S", "probs", "belief", "label", "rec_contact")}
        self.every = int(snapshot_every)
        self.snapshots: list[dict] = []  # of frame rows 0, every, 2 every, ...

    def add(self, frame, truth, F_S: np.ndarray, fld) -> None:
        """One frame: the frame, its ``TactileTruth`` (None for a real sensor), the force
        estimate in S [N] and the ``MarkerField``."""
        r, tr = self.rows, truth
        push_n = -float(tr.force_S[2]) if tr is not None else math.nan  # pressing: force_S z < 0
        if self.every and len(r["t"]) % self.every == 0:
            import cv2

            ok, jpg = cv2.imencode(".jpg", frame.image[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 92])
            self.snapshots.append({
                "t": frame.t_capture, "jpeg": jpg.tobytes(), "reference_px": fld.reference_px.copy(),
                "position_px": fld.position_px.copy(), "texture": tr.texture if tr is not None else "",
                "push_n": push_n, "label": "", "force_S": F_S.copy(),  # label: add_texture's
            })
        r["t"].append(frame.t_capture)
        r["truth_texture"].append(tr.texture_id if tr is not None else -1)
        r["truth_contact"].append(bool(tr.in_contact) if tr is not None else False)
        r["truth_push_n"].append(push_n)
        r["force_S"].append(F_S)

    def add_texture(self, tex) -> None:
        """The recogniser's ``TextureEstimate`` of the next frame without one."""
        r = self.rows
        k = len(r["label"])  # the frame row it belongs to
        if self.every and k % self.every == 0:
            self.snapshots[k // self.every]["label"] = tex.texture
        r["probs"].append(tex.probs)
        r["belief"].append(tex.belief)
        r["label"].append(tex.texture_id)
        r["rec_contact"].append(tex.in_contact)

    def arrays(self) -> dict:
        out = {k: np.asarray(v) for k, v in self.rows.items() if len(v)}
        if self.snapshots:
            out["snapshots"] = self.snapshots
        return out
