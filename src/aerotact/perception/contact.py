"""Contact detection: one hysteresis switch with a minimum dwell, on any scalar contact signal.

In: one signal value per tactile frame (30 Hz) with the frame's time. Out: the contact state,
the force-control switch ``lambda`` (1 in contact) and a :class:`ContactEvent` on the frame
where the state changes.

Out of contact, contact starts once ``signal >= enter`` has held on every frame for
``dwell_s``; in contact, it ends once ``signal <= leave`` has held for ``dwell_s``. A frame
in between resets the pending switch; a frame without a signal (``None``: an invalid frame)
keeps the state and any pending switch. ``touching`` is the more sensitive reading: in
contact, or the last signal above ``leave`` (a light touch that has not, or not yet, made a
contact event; what must not count as free flight, e.g. for re-taring the F/T).

Two signals use it:

- the marker field (:func:`marker_signal_px`): mean marker displacement from the no-contact
  reference [px], thresholds :class:`MarkerContactConfig` (the onboard stack's contact event);
- the texture network: ``p_contact = 1 - p_none``, thresholds :class:`TextureContactConfig`
  (the texture recogniser's own contact state, which resets its belief).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from aerotact.configbase import BlockConfig

__all__ = ["ContactDetectorConfig", "MarkerContactConfig", "TextureContactConfig", "ContactEvent",
           "ContactDetector", "marker_signal_px"]


class ContactDetectorConfig(BlockConfig):
    """Hysteresis thresholds (in the signal's unit) and the dwell [s]."""

    enter: float = Field(description="Contact starts once the signal is >= this for dwell_s.")
    leave: float = Field(description="Contact ends once the signal is <= this for dwell_s.")
    dwell_s: float = Field(ge=0, description="How long a switch condition must hold (0: on the first frame).")

    @model_validator(mode="after")
    def _band(self) -> ContactDetectorConfig:
        if not 0 <= self.leave < self.enter:
            raise ValueError(f"need 0 <= leave < enter, got leave={self.leave}, enter={self.enter}")
        return self


class MarkerContactConfig(ContactDetectorConfig):
    """Contact from the mean marker displacement [px] (the onboard stack's contact event)."""

    enter: float = Field(
        0.25, description="[px] No-contact tracking jitter gives a mean displacement of ~0.04 px, a 1 N press "
        "~0.5 px (docs/force.md).")
    leave: float = Field(0.12, description="[px] Below this the gel has let go.")
    dwell_s: float = Field(
        0.03, ge=0, description="Two consecutive frames at 30 Hz (the first and the next, 33 ms apart).")


class TextureContactConfig(ContactDetectorConfig):
    """Contact from the texture network's ``p_contact = 1 - p_none`` (the recogniser's belief reset)."""

    enter: float = Field(0.7, description="p_contact to start a contact (docs/texture.md).")
    leave: float = Field(0.3, description="p_contact to end it.")
    dwell_s: float = Field(0.1, ge=0, description="0.1 s: 4 frames at 30 Hz.")

    @model_validator(mode="after")
    def _probability(self) -> TextureContactConfig:
        if not 0 < self.leave < self.enter < 1:
            raise ValueError(f"thresholds must satisfy 0 < leave ({self.leave}) < enter ({self.enter}) < 1")
        return self


@dataclass(frozen=True)
class ContactEvent:
    """A switch of the contact state.

    Attributes
    ----------
    t_s : float
        Time of the frame that completed the dwell [s].
    kind : str
        ``"contact_start"`` or ``"contact_end"``.
    lambda_ : int
        The force-motion switch of the hybrid controller after the event (1: force control
        along the wall normal, 0: pure motion control).
    """

    t_s: float
    kind: str
    lambda_: int


class ContactDetector:
    """Hysteresis contact switch (see module docstring).

    Parameters
    ----------
    config : ContactDetectorConfig
    """

    def __init__(self, config: ContactDetectorConfig):
        self.config = config
        self._enter, self._leave, self._dwell = float(config.enter), float(config.leave), float(config.dwell_s)
        self.events: list[ContactEvent] = []
        self.reset()

    def reset(self) -> None:
        """Back to no contact (the event history stays)."""
        self.in_contact = False
        self.pending_since: float | None = None
        self.last = 0.0

    @property
    def lambda_(self) -> int:
        """Controller switch: 1 in contact, else 0."""
        return int(self.in_contact)

    @property
    def touching(self) -> bool:
        """In contact, or the last signal above ``leave``."""
        return self.in_contact or self.last > self._leave

    def update(self, signal: float | None, t_s: float) -> ContactEvent | None:
        """One frame's signal at time ``t_s`` [s] (None: no valid signal) -> an event when the
        state switches."""
        if signal is None:
            return None
        s = float(signal)
        if s != s:
            raise ValueError(f"contact signal is NaN at t={t_s} s (pass None for a frame without a signal)")
        self.last = s
        towards = s <= self._leave if self.in_contact else s >= self._enter
        if not towards:
            self.pending_since = None
            return None
        t = float(t_s)
        if self.pending_since is None:
            self.pending_since = t
        if t - self.pending_since + 1e-9 >= self._dwell:
            self.in_contact = not self.in_contact
            self.pending_since = None
            ev = ContactEvent(t, "contact_start" if self.in_contact else "contact_end", self.lambda_)
            self.events.append(ev)
            return ev
        return None


def marker_signal_px(field) -> float | None:
    """Mean marker displacement [px] of a ``MarkerField``; None for an invalid frame."""
    if not field.frame_valid:
        return None
    d = field.displacement_px
    if type(d) is np.ndarray and d.dtype == np.float64 and d.ndim == 2 and len(d):
        # np.mean(np.linalg.norm(d, axis=1)) by the two ufunc reductions those two run, the same
        # bits without their Python layers (which cost ~10x the sums inside a flight, where
        # they are cold: docs/performance.md)
        r = np.sqrt(np.add.reduce(d * d, axis=1))
        return float(np.add.reduce(r) / len(r))
    return float(np.mean(np.linalg.norm(d, axis=1)))
