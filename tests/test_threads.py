import cv2
import pytest

from aerotact.config import build_config
from aerotact.sim import fly
from aerotact.threads import opencv_threads


def test_opencv_threads_holds_the_count_and_restores_it_after_an_error():
    before = cv2.getNumThreads()
    with pytest.raises(RuntimeError, match="inside"):
        with opencv_threads(1):
            assert cv2.getNumThreads() == 1
            raise RuntimeError("inside")
    assert cv2.getNumThreads() == before
    with pytest.raises(ValueError, match="n=0"):
        with opencv_threads(0):
            pass


def test_a_flight_runs_opencv_on_its_own_thread_and_gives_the_count_back():
    """A pinned flight's OpenCV passes must not run on a pool thread elsewhere (the bench's
    one-core budgets)."""
    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    seen = []
    try:
        fly("hover", build_config({"sim": {"duration_s": 0.5}}), progress=lambda t, T: seen.append(cv2.getNumThreads()))
        assert seen and set(seen) == {1}
        assert cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(before)
