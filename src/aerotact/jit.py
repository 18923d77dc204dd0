"""The project's numba wrapper for its compiled per-pixel and per-point passes.

``AVAILABLE`` is False where numba does not import (missing, or an LLVM/Python mismatch); the
callers then keep their NumPy/OpenCV passes. ``njit(fn)`` compiles with ``cache=True`` (machine
code kept between processes), ``nogil=True`` and NumPy's error model (a division by zero gives
inf/NaN, as the NumPy passes it stands in for), without fastmath: a fixed sequence of IEEE
operations, the same bits on every machine. Do not compile recursive functions: numba's cache
does not load them safely in a second process (docs/performance.md).
"""

from __future__ import annotations

try:  # numba is a dependency; the NumPy passes stand in where it cannot load (e.g. a new Python)
    import numba as _nb
except Exception:  # noqa: BLE001 - any failure to load numba (missing, or an LLVM/Python mismatch)  # pragma: no cover
    _nb = None

__all__ = ["AVAILABLE", "njit"]

AVAILABLE = _nb is not None


def njit(fn):
    """``fn`` compiled as above, or None where numba is not available."""
    return _nb.njit(cache=True, nogil=True, error_model="numpy")(fn) if AVAILABLE else None
