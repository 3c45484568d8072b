"""Ring buffers of durations with percentiles, for the nodes' /diagnostics."""

from __future__ import annotations

import math
from typing import List, Tuple

import numpy as np

__all__ = ['TickTimes']


class TickTimes:
    """A ring buffer of tick durations (s) with percentiles in ms."""

    def __init__(self, size: int = 4096) -> None:
        """Create an empty buffer holding the last ``size`` durations."""
        self._buf = np.zeros(int(size))
        self._n = 0

    def add(self, seconds: float) -> None:
        """Record one duration."""
        self._buf[self._n % self._buf.size] = seconds
        self._n += 1

    def percentiles_ms(self, qs: Tuple[float, ...] = (50.0, 99.0)) -> List[float]:
        """Return the percentiles (ms) of the recorded durations (NaN when empty)."""
        if self._n == 0:
            return [math.nan] * len(qs)
        data = self._buf[:min(self._n, self._buf.size)]
        return [1e3 * float(v) for v in np.percentile(data, qs)]

    @property
    def count(self) -> int:
        """Return how many durations were recorded since the last clear (all, not only kept)."""
        return self._n

    def clear(self) -> None:
        """Forget all durations."""
        self._n = 0
