"""Tests and norms of the per-tick path's small vectors in Python floats.

At 300-1200 Hz NumPy's per-call cost on three numbers is most of what a check or a norm
costs; these give the same answers (the same bits for ``norm``) without it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["all_finite", "floats", "min_max", "norm"]


def all_finite(a: np.ndarray) -> bool:
    """``np.isfinite(a).all()`` for a float array; on a few numbers (16 or fewer) in Python
    floats."""
    if a.size <= 16:
        return all(map(math.isfinite, a.ravel().tolist()))
    return bool(np.isfinite(a).all())


def norm(v: np.ndarray) -> float:
    """``np.linalg.norm(v)`` of a real float vector: its own formula, ``sqrt(v . v)``, without
    its argument checks."""
    return math.sqrt(float(v.dot(v)))


def min_max(a: np.ndarray) -> tuple[float, float]:
    """``(a.min(), a.max())`` of a float vector as Python floats. Python's ``min`` and ``max``
    when every entry is finite (the same values); NumPy's otherwise, whose NaN rule Python's
    lacks (``min([1, nan])`` is 1)."""
    vals = a.tolist()
    if math.isfinite(sum(vals)):  # NaN and inf propagate through the sum
        return min(vals), max(vals)
    return float(a.min()), float(a.max())


def floats(a, n: int) -> list:
    """The ``n`` entries of a vector as Python floats: ``tolist()`` of a float64 array of shape
    ``(n,)`` (the same floats as ``float(a[i])``, in one call), else ``float`` of each entry of
    ``a`` (any sequence)."""
    if type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (n,):
        return a.tolist()
    return [float(x) for x in a]
