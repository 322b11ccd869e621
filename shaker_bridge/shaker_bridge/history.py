"""Ring buffer of per-sample rows indexed by absolute sample number (the DAQ sample clock)."""

from __future__ import annotations

import numpy as np


class SampleRing:
    """``rows`` x ``capacity`` buffer; write blocks at absolute sample indices, read windows back."""

    def __init__(self, rows: int, capacity: int) -> None:
        self.rows, self.capacity = rows, capacity
        self._buf = np.zeros((rows, capacity))

    def write(self, start: int, data: np.ndarray) -> None:
        """Store (rows, n) samples at absolute indices start .. start + n - 1."""
        d = np.atleast_2d(data)
        idx = (start + np.arange(d.shape[1])) % self.capacity
        self._buf[:, idx] = d

    def read(self, start: int, n: int) -> np.ndarray:
        """(rows, n) samples at absolute indices start .. start + n - 1 (caller keeps them in range)."""
        if n > self.capacity:
            raise ValueError(f"window of {n} samples exceeds the ring capacity {self.capacity}")
        return self._buf[:, (start + np.arange(n)) % self.capacity]
