"""The 1€ filter (Casiez, Roussel, Vogel, CHI 2012), one per joint, vectorised over joints.

A low-pass filter whose cutoff rises with speed: slow movements are smoothed (little
jitter at rest), fast ones pass with little lag. Per sample, with te = 1/freq:

    alpha(fc) = 1 / (1 + tau/te),  tau = 1 / (2 pi fc)
    dx        = (x - previous filtered x) * freq        (0 on the first sample)
    edx       = lowpass(dx, alpha(dcutoff))
    cutoff    = mincutoff + beta * |edx|
    x_hat     = lowpass(x, alpha(cutoff))

freq is re-estimated from the timestamps (1 / the time since the previous sample) whenever
time moved forward, as in the authors' reference implementation; samples sharing a
timestamp keep the previous estimate. Angles must be unwrapped (no jump at ±180°).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from devices.calibration import FilterSettings

Setting = float | Sequence[float] | np.ndarray      # one for every joint, or one a joint


class OneEuroFilter:
    """OneEuroFilter(n, mincutoff=1.0, beta=0.1, dcutoff=1.0, freq=120.0): `n` joints,
    each setting a scalar or one value per joint. Joints whose `enabled` entry is False
    pass through unchanged. Call it with (values, t) -> filtered values (a new array)."""

    def __init__(self, n: int, mincutoff: Setting = 1.0, beta: Setting = 0.1,
                 dcutoff: Setting = 1.0, freq: float = 120.0,
                 enabled: Sequence[bool] | None = None) -> None:
        def as_array(v: Setting) -> np.ndarray:
            return np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)).copy()
        self.mincutoff = as_array(mincutoff)
        self.beta = as_array(beta)
        self.dcutoff = as_array(dcutoff)
        self.enabled = np.ones(n, bool) if enabled is None else np.asarray(enabled, bool).copy()
        self.freq = float(freq)
        self._x: np.ndarray | None = None     # last filtered value
        self._dx = np.zeros(n)                # last filtered derivative
        self._t: float | None = None

    @classmethod
    def from_settings(cls, settings: Sequence[FilterSettings | None], freq: float = 120.0
                      ) -> "OneEuroFilter":
        """One filter per channel; None: that channel is not filtered."""
        on = [s is not None for s in settings]
        def pick(key: str, default: float) -> list[float]:
            return [getattr(s, key) if s else default for s in settings]
        return cls(len(settings), pick("mincutoff", 1.0), pick("beta", 0.0), pick("dcutoff", 1.0),
                   freq=freq, enabled=on)

    def reset(self) -> None:
        self._x = None
        self._dx = np.zeros_like(self._dx)
        self._t = None

    def __call__(self, x: Sequence[float] | np.ndarray, t: float) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if self._t is not None and t > self._t:
            self.freq = 1.0 / (t - self._t)
        self._t = t
        if self._x is None:                   # first sample: nothing to smooth yet
            self._x = x.copy()
            return x.copy()
        te = 1.0 / self.freq
        dx = (x - self._x) * self.freq
        self._dx = self._dx + _alpha(self.dcutoff, te) * (dx - self._dx)
        cutoff = self.mincutoff + self.beta * np.abs(self._dx)
        filtered = self._x + _alpha(cutoff, te) * (x - self._x)
        self._x = np.where(self.enabled, filtered, x)
        return self._x.copy()


def _alpha(cutoff: NDArray[np.float64], te: float) -> NDArray[np.float64]:
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return 1.0 / (1.0 + tau / te)
