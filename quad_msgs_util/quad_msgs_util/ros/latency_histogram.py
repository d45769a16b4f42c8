"""
Latency percentiles over a whole run, cheap enough to update at 500 Hz and report every second.

Sorting a 60,000-sample window in Python took 2.3 ms (1.1 ms with ``numpy.partition``): long
enough to delay the very command being measured. A fixed histogram costs one increment a
sample and a cumulative sum a report, whatever the run's length.
"""

from __future__ import annotations

import math

import numpy as np


class LatencyHistogram:
    """
    Counts of latencies in bins of ``resolution`` seconds up to ``limit``, plus the exact maximum.

    A percentile is the upper edge of the bin holding the nearest-rank sample
    (``sorted(x)[int(q n)]``), so it is at most ``resolution`` above the exact value; samples
    beyond ``limit`` fall in the last bin, and a percentile landing there reports the maximum.
    """

    def __init__(self, resolution: float = 1e-5, limit: float = 0.1) -> None:
        if not (resolution > 0.0 and limit > resolution):
            raise ValueError(f'latency histogram resolution {resolution} s, limit {limit} s: '
                             'need 0 < resolution < limit')
        self.resolution = resolution
        self._counts = np.zeros(int(math.ceil(limit / resolution)), dtype=np.int64)
        self._last_bin = len(self._counts) - 1
        self._count = 0
        self._maximum = -math.inf

    def __len__(self) -> int:
        """Return the number of samples added."""
        return self._count

    def append(self, value: float) -> None:
        """Add a sample [s]; negative ones count in the first bin."""
        self._counts[min(max(int(value / self.resolution), 0), self._last_bin)] += 1
        self._count += 1
        if value > self._maximum:
            self._maximum = value

    def percentiles(self, *fractions: float) -> tuple[float, ...]:
        """Nearest-rank percentiles [s] (NaN each when empty); a fraction of 1 is the maximum."""
        if not self._count:
            return tuple(math.nan for _ in fractions)
        cumulative = np.cumsum(self._counts)
        out = []
        for fraction in fractions:
            rank = min(self._count - 1, int(fraction * self._count))
            index = int(np.searchsorted(cumulative, rank + 1))
            edge = (index + 1) * self.resolution
            out.append(self._maximum if index == self._last_bin or edge > self._maximum
                       else edge)
        return tuple(out)
