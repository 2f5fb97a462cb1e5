"""Running figures for the HUD: percentiles over the latest samples, and a rate."""
from __future__ import annotations

import time

import numpy as np


class Percentiles:
    """The last `n` values (a ring); percentiles on demand, not per add."""

    def __init__(self, n: int = 1000) -> None:
        self._buf = np.empty(n)
        self._count = 0

    def add(self, value: float) -> None:
        self._buf[self._count % len(self._buf)] = value
        self._count += 1

    def __len__(self) -> int:
        return min(self._count, len(self._buf))

    def get(self, *qs: float) -> tuple[float, ...] | None:
        if not len(self):
            return None
        return tuple(float(v) for v in np.percentile(self._buf[:len(self)], qs))


class Rate:
    """Events per second over the last `window` seconds."""

    def __init__(self, window: float = 1.0) -> None:
        self.window = window
        self._mark, self._count, self._value = time.monotonic(), 0, None
        self._first = self._last = None

    def tick(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        self._first = now if self._first is None else self._first
        self._last = now
        self._count += 1
        if now - self._mark >= self.window:
            self._value = self._count / (now - self._mark)
            self._mark, self._count = now, 0

    @property
    def value(self) -> float:
        """The last full window's rate; before the first one, the rate so far."""
        if self._value is not None:
            return self._value
        if self._first is None or self._last <= self._first:
            return 0.0
        return (self._count - 1) / (self._last - self._first)
