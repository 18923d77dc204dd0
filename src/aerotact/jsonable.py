"""Plain JSON values from results that hold numpy arrays and non-finite floats."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["jsonable"]


def jsonable(x: Any) -> Any:
    """Plain JSON types; arrays become lists, non-finite floats null (strict JSON has no NaN)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return jsonable(x.tolist())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x
