"""Camera frames from a video file or a folder of images, for offline classification.

In:  a video (anything OpenCV's ``VideoCapture`` reads: .mp4, .avi, ...) or a folder of
     PNG/JPEG/BMP frames (sorted by file name), and the frame shape (H, W) a model takes.
Out: (H, W, 3) uint8 RGB frames, resized (``INTER_AREA``) when the source has the same aspect
     ratio at another size (a 480 x 640 GelSight frame for a 240 x 320 model), and the frame
     rate [Hz] (the video's, or ``default_rate_hz`` for a folder).

A small reader of its own; ``aerotact.hardware.camera`` has the live camera.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np

__all__ = ["IMAGE_EXT", "FrameFiles", "fit_frame", "open_frames", "read_image"]

IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp")


def read_image(path: str | Path) -> np.ndarray:
    """One image file -> (H, W, 3) uint8 RGB; ``ValueError`` naming it when it is unreadable or
    not three-channel colour."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"image {str(p)!r} does not exist")
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"could not read image {str(p)!r} (not a PNG/JPEG/BMP?)")
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image {str(p)!r} has shape {img.shape}; GelSight frames are (H, W, 3) colour")
    if img.dtype != np.uint8:
        raise ValueError(f"image {str(p)!r} is {img.dtype}; GelSight frames are 8-bit")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def fit_frame(img: np.ndarray, frame_shape: Sequence[int], what: str) -> np.ndarray:
    """Resize ``img`` to ``frame_shape`` (H, W) when its aspect ratio matches; ``ValueError``
    naming ``what`` when it does not."""
    h, w = int(frame_shape[0]), int(frame_shape[1])
    if img.shape[:2] == (h, w):
        return img
    if abs(img.shape[1] * h - img.shape[0] * w) > max(h, w):
        raise ValueError(f"{what} is {img.shape[0]}x{img.shape[1]} (H x W); the model takes {h}x{w} frames (or the "
                         "same aspect ratio at another size)")
    return cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)


class FrameFiles:
    """The frames of a video or an image folder (see the module docstring).

    Attributes
    ----------
    rate_hz : float
    names : list of str
        Per frame, the file (folder) or ``video#k``.
    """

    def __init__(self, path: str | Path, frame_shape: Sequence[int], default_rate_hz: float = 30.0):
        self.path = Path(path)
        self.frame_shape = tuple(int(v) for v in frame_shape)
        self.rate_hz = float(default_rate_hz)
        if self.path.is_dir():
            self.files = sorted(p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_EXT)
            if not self.files:
                raise ValueError(f"folder {str(self.path)!r} holds no frames ({', '.join(IMAGE_EXT)})")
        elif self.path.is_file():
            self.files = None
            cap = cv2.VideoCapture(str(self.path))
            ok = cap.isOpened()
            fps = cap.get(cv2.CAP_PROP_FPS) if ok else 0.0
            cap.release()
            if not ok:
                raise ValueError(f"could not open {str(self.path)!r} as a video (OpenCV reads .mp4, .avi, ...); give a "
                                 "video or a folder of frames")
            if np.isfinite(fps) and fps > 0:
                self.rate_hz = float(fps)
        else:
            raise ValueError(f"input {str(self.path)!r} does not exist (give a video file or a folder of frames)")

    def __iter__(self) -> Iterator[tuple[str, np.ndarray]]:
        if self.files is not None:
            for p in self.files:
                yield p.name, fit_frame(read_image(p), self.frame_shape, f"frame {str(p)!r}")
            return
        cap = cv2.VideoCapture(str(self.path))
        k = 0
        try:
            while True:
                ok, bgr = cap.read()
                if not ok:
                    break
                name = f"{self.path.name}#{k}"
                yield name, fit_frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), self.frame_shape, f"frame {name}")
                k += 1
        finally:
            cap.release()
        if k == 0:
            raise ValueError(f"video {str(self.path)!r} holds no frames")


def open_frames(path: str | Path, frame_shape: Sequence[int], default_rate_hz: float = 30.0) -> FrameFiles:
    """:class:`FrameFiles` of ``path`` (``ValueError`` when it is neither a video nor a folder)."""
    return FrameFiles(path, frame_shape, default_rate_hz)
