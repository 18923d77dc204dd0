"""The project's numba wrapper for its compiled per-pixel and per-point passes.

``AVAILABLE`` is False where numba does not import (missing, or an LLVM/Python mismatch); the
callers then keep their NumPy/OpenCV passes. ``njit(fn)`` compiles with ``cache=True`` (machine
code kept between processes), ``nogil=True`` and NumPy's error model (a division by zero gives
inf/NaN, as the NumPy passes it stands in for), without fastmath: a fixed sequence of IEEE
operations, the same bits on every machine. Do not compile recursive functions: numba's cache
does not load them safely in a second process (docs/performance.md).

Every compiled function is registered (:func:`register`): :func:`signature_counts` says how
many specialisations each holds in this process, so a caller can tell whether code compiled (or
was loaded from the cache, a stall of milliseconds to seconds) while it ran: a flight on a
vehicle compiles the stack's kernels before it arms (``aerotact.onboard.build.warm_up``).
"""

from __future__ import annotations

try:  # numba is a dependency; the NumPy passes stand in where it cannot load (e.g. a new Python)
    import numba as _nb
except Exception:  # noqa: BLE001 - any failure to load numba (missing, or an LLVM/Python mismatch)  # pragma: no cover
    _nb = None

__all__ = ["AVAILABLE", "njit", "register", "signature_counts", "compiled_since"]

AVAILABLE = _nb is not None
_REGISTRY: list = []   # every dispatcher made here or handed to register()


def njit(fn, *, inline: bool = False):
    """``fn`` compiled as above, or None where numba is not available. ``inline``: numba puts
    its body into each compiled caller (its IR), for a small loop that the compiler vectorises
    only where it sees the caller's arrays."""
    if not AVAILABLE:
        return None
    options = {"inline": "always"} if inline else {}
    return register(_nb.njit(cache=True, nogil=True, error_model="numpy", **options)(fn))


def register(dispatcher):
    """Add a numba dispatcher compiled elsewhere (other options than :func:`njit`'s) to the
    registry; returns it."""
    _REGISTRY.append(dispatcher)
    return dispatcher


def signature_counts() -> dict[str, int]:
    """``{"module.function": specialisations}`` of every registered compiled function in this
    process (compiled, or loaded from numba's cache, on its first call with those types)."""
    return {f"{d.py_func.__module__}.{d.py_func.__qualname__}": len(d.signatures) for d in _REGISTRY}


def compiled_since(before: dict[str, int]) -> dict[str, int]:
    """``{"module.function": specialisations added}`` since the :func:`signature_counts` snapshot
    ``before`` (the functions that gained none left out)."""
    return {name: n - before.get(name, 0) for name, n in signature_counts().items() if n > before.get(name, 0)}
