"""Time-series recorder: preallocated arrays, one row per record tick, every row stamped."""

from __future__ import annotations


import numpy as np

__all__ = ["Recorder"]


class Recorder:
    """Fixed-layout recorder.

    Parameters
    ----------
    fields : dict of str -> int
        Name and width of each channel (1 for scalars). ``t`` is always recorded.
    capacity : int
        Maximum number of rows.
    """

    def __init__(self, fields: dict[str, int], capacity: int):
        self.fields = {"t": 1, **fields}
        self._data = {
            k: np.full((capacity, w) if w > 1 else capacity, np.nan) for k, w in self.fields.items()
        }
        self.n = 0
        self.capacity = capacity

    def append(self, t: float, **values) -> None:
        """Add one row; channels not given stay NaN."""
        i = self.n
        if i >= self.capacity:
            raise IndexError(f"recorder is full ({self.capacity} rows)")
        d = self._data
        d["t"][i] = t
        for k, v in values.items():
            d[k][i] = v
        self.n = i + 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded channels, trimmed to the rows written."""
        return {k: v[: self.n] for k, v in self._data.items()}
