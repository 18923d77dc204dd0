"""OpenCV's thread pool, held to a count for a block (threadpoolctl holds BLAS and OpenMP, not
OpenCV).

OpenCV splits its larger passes (the camera's blurs, the tracker's colour conversion, closing
and pyramid) over a pool of its own, two threads on a 2-core machine. A flight loop pinned to
one CPU pins only its own thread: the pool's worker, started by an earlier OpenCV call, keeps
running on the other core. So a "one core" flight used some 0.7 s of a second core's time per
push (docs/performance.md, thirteenth step). The results do not depend on the count (OpenCV's
parallel passes split rows), only where the work runs does.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["opencv_threads"]


@contextmanager
def opencv_threads(n: int) -> Iterator[None]:
    """OpenCV at ``n`` threads (1: the calling thread alone) inside the block; the count before
    it is restored after. Process-wide, as ``cv2.setNumThreads`` is."""
    if n < 1:
        raise ValueError(f"opencv_threads(n={n}): n must be at least 1")
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(n)
    try:
        yield
    finally:
        cv2.setNumThreads(before)
