"""Tests and norms of the per-tick path's small vectors in Python floats.

At 300-1200 Hz NumPy's per-call cost on three numbers is most of what a check or a norm
costs; these give the same answers (the same bits for ``norm``) without it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["all_finite", "norm"]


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
