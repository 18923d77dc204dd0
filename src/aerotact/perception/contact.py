"""Contact detection from marker motion, with hysteresis and a minimum dwell.

In: one ``MarkerField`` per tactile frame (30 Hz). Out: the contact state and the frames at
which it changes (the event the controller uses to set lambda). Enter when the mean marker
displacement stays above ``enter_px`` for ``dwell_frames`` frames; leave when it stays
below ``leave_px`` for ``dwell_frames`` frames. Invalid frames keep the state. ``touching``
is the more sensitive reading: in contact, or the last frame's mean displacement above
``leave_px`` (a light touch that has not, or not yet, made a contact event; what must not
count as free flight, e.g. for re-taring the F/T). (The texture
recognizer's ``none`` probability offers the same interface once a texture model is used.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotact.perception.markers import MarkerField

__all__ = ["ContactDetectorConfig", "MarkerContactDetector"]


@dataclass(frozen=True)
class ContactDetectorConfig:
    """Thresholds on the mean marker displacement [px] and the dwell [frames]."""

    # No-contact tracking jitter gives a mean displacement of ~0.04 px; a 1 N press ~0.5 px.
    enter_px: float = 0.25
    leave_px: float = 0.12
    dwell_frames: int = 2

    def __post_init__(self) -> None:
        if not 0 <= self.leave_px < self.enter_px:
            raise ValueError(f"need 0 <= leave_px < enter_px, got {self.leave_px}, {self.enter_px}")
        if self.dwell_frames < 1:
            raise ValueError(f"dwell_frames={self.dwell_frames} must be >= 1")


class MarkerContactDetector:
    """Hysteresis contact detector (see module docstring)."""

    def __init__(self, config: ContactDetectorConfig | None = None):
        self.config = config or ContactDetectorConfig()
        self.in_contact = False
        self._count = 0
        self.events: list[tuple[int, bool]] = []
        self._k = 0
        self.mean_px = 0.0

    @property
    def touching(self) -> bool:
        """In contact, or the gel moved more than ``leave_px`` in the last valid frame."""
        return self.in_contact or self.mean_px > self.config.leave_px

    def update(self, field: MarkerField) -> bool:
        """Feed one frame; return the contact state after it."""
        k = self._k
        self._k += 1
        if not field.frame_valid:
            return self.in_contact
        c = self.config
        m = float(np.mean(np.linalg.norm(field.displacement_px, axis=1)))
        self.mean_px = m
        want = m < c.leave_px if self.in_contact else m > c.enter_px
        self._count = self._count + 1 if want else 0
        if self._count >= c.dwell_frames:
            self.in_contact = not self.in_contact
            self._count = 0
            self.events.append((k, self.in_contact))
        return self.in_contact
