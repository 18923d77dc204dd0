"""The tactile pipeline of the stack: one GelSight frame in, the force estimate, the contact
state and the texture belief out (paper Sec. III-B), at the camera rate (30 Hz).

    frame -> marker tracking (39 markers vs the no-contact reference) -> 78-dim feature
          -> force estimator (sensor frame S)
          -> contact detector (mean marker displacement, hysteresis)   -> contact event
    frame -> texture classifier -> temporal belief (optional)

It takes frames and models only: the same code runs on a real sensor's frames.
"""

from __future__ import annotations

import numpy as np

from aerotact.onboard.config import TactileConfig
from aerotact.onboard.telemetry import TactileResult
from aerotact.perception.contact import ContactDetector, marker_signal_px
from aerotact.perception.markers import MarkerTracker
from aerotact.perception.texture.runtime import TextureWorker
from aerotact.types import TactileFrame

__all__ = ["TactilePipeline"]


class TactilePipeline:
    """Markers -> force, contact, texture for each frame.

    Parameters
    ----------
    reference : (H, W, 3) ndarray, uint8
        RGB frame of the untouched gel (taken before take-off).
    estimator : ForceEstimator
        Fitted on features of ``config.n_markers`` markers.
    config : TactileConfig
    recognizer : TextureRecognizer, optional
        Run on every frame (it is reset first); a referenced model reads each frame relative to
        ``reference``, the tracker's no-contact frame.
    threaded : bool
        Run the recogniser's network on a thread of its own (``TextureWorker``): a result then
        carries the estimates of frames before it (their ``t_s`` say which), and
        :meth:`finish` returns the last ones.
    batch : int
        Frames per network call (``TextureWorker``): a result carries a batch's estimates, or
        none, and :meth:`finish` the last frames'.
    """

    def __init__(self, reference: np.ndarray, estimator, config: TactileConfig, recognizer=None,
                 threaded: bool = False, batch: int = 1):
        n_feat = getattr(estimator, "n_features", None)
        if n_feat is not None and n_feat != 2 * config.n_markers:
            raise ValueError(f"the force model takes {n_feat} features ({n_feat // 2} markers); onboard.tactile."
                             f"n_markers is {config.n_markers}: train the model on the markers the stack tracks")
        self.tracker = MarkerTracker(reference, n_markers=config.n_markers)
        self.detector = ContactDetector(config.contact)
        self.estimator = estimator
        self.recognizer = recognizer
        if recognizer is not None:
            recognizer.reset()
            if getattr(recognizer, "referenced", False):
                recognizer.set_reference(reference)
        self.worker = None
        if recognizer is not None and (threaded or batch != 1):
            self.worker = TextureWorker(recognizer, batch, threaded)

    @property
    def in_contact(self) -> bool:
        return self.detector.in_contact

    @property
    def touching(self) -> bool:
        """In contact, or a light touch below the contact threshold (not free flight)."""
        return self.detector.touching

    def process(self, frame: TactileFrame) -> tuple[TactileResult, np.ndarray | None]:
        """One frame -> its result and the estimate's per-axis std in S [N] (None when the frame
        is invalid: too few markers tracked)."""
        # threaded: the previous batch's estimates, and this batch's network started before the
        # tracking, so that it runs beside it too
        tex = tuple(self.worker.submit(frame.image, frame.t_capture)) if self.worker is not None else ()
        fld = self.tracker.update(frame.image)
        was = self.detector.in_contact
        self.detector.update(marker_signal_px(fld), frame.t_capture)
        F_S = np.full(3, np.nan)
        std_S = None
        if fld.frame_valid:
            pred = self.estimator.predict(fld.feature())
            F_S = pred.force[0].copy()
            std_S = pred.std[0]
        if self.worker is None and self.recognizer is not None:
            tex = (self.recognizer.update(frame.image, frame.t_capture),)
        started = self.detector.in_contact and not was
        return TactileResult(frame, fld, F_S, tex, self.detector.in_contact, started), std_S

    def finish(self) -> list:
        """The texture estimates still in flight or kept (threaded or batched; else none), in
        frame order, and the worker thread stopped."""
        return [] if self.worker is None else self.worker.close()
