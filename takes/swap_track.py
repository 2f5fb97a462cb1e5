"""A take's swap lines as a timeline: which drawing each swap set shows at a take time."""
from __future__ import annotations

from typing import Iterable, Mapping, Protocol

import numpy as np


class SwapLine(Protocol):
    """A swap line: from t on, set shows shape (takes.format.SwapEvent)."""
    @property
    def t(self) -> float: ...
    @property
    def set(self) -> str: ...
    @property
    def shape(self) -> str: ...


class SwapTrack:
    """SwapTrack(events) — events: SwapEvent-likes (t, set, shape), any order.

    at(t) -> {set: shape} of the sets that have had a swap line by t (a set before its
    first shows the character's default, so it is left out); at_times(times) the same for
    many times at once (rendering)."""

    def __init__(self, events: Iterable[SwapLine]) -> None:
        by_set: dict[str, list[tuple[float, str]]] = {}
        for e in sorted(events, key=lambda e: e.t):
            by_set.setdefault(e.set, []).append((e.t, e.shape))
        self.sets = tuple(by_set)
        self._times = [np.array([t for t, _ in v], np.float64) for v in by_set.values()]
        self._shapes = [[s for _, s in v] for v in by_set.values()]
        self._last: tuple[tuple[int, ...], Mapping[str, str]] = ((), {})

    def __bool__(self) -> bool:
        return bool(self.sets)

    def at(self, t: float) -> Mapping[str, str]:
        """The states at t; the same dict while they do not change (readers compare by
        identity)."""
        k = tuple(int(np.searchsorted(ts, t, side="right")) - 1 for ts in self._times)
        if k != self._last[0]:
            self._last = (k, {name: shapes[i] for name, shapes, i in zip(self.sets, self._shapes, k)
                              if i >= 0})
        return self._last[1]

    def at_times(self, times: Iterable[float] | np.ndarray) -> list[Mapping[str, str]]:
        times = np.asarray(times, np.float64)
        ks = [np.searchsorted(ts, times, side="right") - 1 for ts in self._times]
        out: list[Mapping[str, str]] = []
        for row in zip(*ks) if ks else [()] * len(times):
            out.append({name: shapes[i] for name, shapes, i in zip(self.sets, self._shapes, row)
                        if i >= 0})
        return out
