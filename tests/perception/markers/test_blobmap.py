"""The tracker's compiled blob map (perception.markers.blobmap) against OpenCV's passes, bit for bit."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from aerotact.perception.markers import blobmap
from aerotact.perception.markers.track import _DARKNESS_TABLE, MarkerTracker, _darkness

pytestmark = pytest.mark.skipif(not blobmap.available(), reason="the compiled blob map does not load here")


def _opencv(frame: np.ndarray, k: int, bgr: bool) -> tuple[np.ndarray, np.ndarray]:
    """(blob map, closing) by OpenCV's passes, as the tracker computes them without numba."""
    gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY if bgr else cv2.COLOR_RGB2GRAY)
    closed = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    return _darkness(gray, closed), closed


def test_luminance_of_every_colour_is_opencvs() -> None:
    v = np.arange(2**24, dtype=np.uint32)
    img = np.stack([(v >> 16) & 255, (v >> 8) & 255, v & 255], axis=1).astype(np.uint8).reshape(4096, 4096, 3)
    out = np.empty((4096, 4096), np.uint8)
    for bgr, code in ((False, cv2.COLOR_RGB2GRAY), (True, cv2.COLOR_BGR2GRAY)):
        blobmap._gray_c(img, bgr, out)
        assert np.array_equal(out, cv2.cvtColor(img, code))


def test_darkness_of_every_pair_is_the_tables() -> None:
    table = np.empty((256, 256), np.uint8)
    blobmap._darkness_table_c(table)
    assert np.array_equal(table, _DARKNESS_TABLE)
    # 255 * 160 / 200 -> 204, less 38 -> 166, * 255 / 217 -> 195
    assert _DARKNESS_TABLE[200, 40] == 195 and _DARKNESS_TABLE[200, 200] == 0


@pytest.mark.parametrize("seed", range(4))
def test_closing_and_blob_map_match_opencv(seed: int) -> None:
    """Random sizes (1 px to more than the square), squares from 1 px to wider than the frame,
    noise and smooth frames with dark dots, both channel orders."""
    rng = np.random.default_rng(seed)
    for trial in range(60):
        h, w = (int(x) for x in rng.integers(1, 70, 2))
        k = int(rng.integers(0, 45)) * 2 + 1
        frame = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        if trial % 2:
            frame = cv2.GaussianBlur(frame, (0, 0), 2.5)
            for _ in range(3):
                cv2.circle(frame, (int(rng.integers(0, w)), int(rng.integers(0, h))), 3, (20, 30, 25), -1)
        bgr = bool(trial % 3 == 0)
        want, want_closed = _opencv(frame, k, bgr)
        mapper = blobmap.BlobMapper((h, w), k, bgr)
        got = mapper(frame)
        assert np.array_equal(mapper._closed, want_closed), (h, w, k)
        assert np.array_equal(got, want), (h, w, k)


def test_tracker_uses_it_and_keeps_opencv_for_other_frames(sim) -> None:
    """A simulated sensor's frame in contact; a strided view of it and a tracker without the
    compiled map take OpenCV's passes, with the same result."""
    model, ref, GelContact = sim
    tr = MarkerTracker(ref)
    assert tr._blob is not None
    frame, _ = model.frame(GelContact(normal_force_n=4.0, shear_force_n=(0.6, -0.3)), np.random.default_rng(1))
    k = tr._blackhat_k.shape[0]
    want, _ = _opencv(frame, k, False)
    assert np.array_equal(tr.blob_map(frame), want)
    # a view with strides (not C-contiguous): OpenCV's passes, the same map
    wide = np.zeros((frame.shape[0], frame.shape[1] * 2, 3), np.uint8)
    wide[:, ::2] = frame
    assert np.array_equal(tr.blob_map(wide[:, ::2]), want)
    tr._blob = None
    assert np.array_equal(tr.blob_map(frame), want)


def test_mapper_refuses_an_even_square_and_frames_it_cannot_read() -> None:
    with pytest.raises(ValueError, match="odd k"):
        blobmap.BlobMapper((10, 10), 4, False)
    mapper = blobmap.BlobMapper((10, 12), 5, False)
    strided = np.zeros((10, 24, 3), np.uint8)[:, ::2]
    for bad in (np.zeros((10, 11, 3), np.uint8), np.zeros((10, 12, 3), np.float32), strided):
        assert not mapper.accepts(bad)
        with pytest.raises(ValueError, match=r"\(10, 12, 3\) uint8"):
            mapper(bad)
