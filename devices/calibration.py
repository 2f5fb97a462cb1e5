"""Raw channel values -> joint angles (radians), and back.

Per channel: the raw value at the rest pose (the picture's pose, angle 0), a direction
(+1/-1), and a scale: raw units per turn for rotary encoders (Dynamixel, AS5600), which
wrap at a seam (4095 -> 0) and are unwrapped, or a raw range <-> angle range for
potentiometers, which do not wrap. Limits clamp the result.

`Calibration` is immutable setup data; `Calibration.tracker()` returns the stateful part
(the unwrap history and the last angle of each channel), one per stream of samples."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Sequence

import numpy as np


@dataclass(frozen=True)
class FilterSettings:
    """1€ filter settings of one channel (Casiez et al.); see devices.oneeuro."""
    mincutoff: float = 1.0
    beta: float = 0.1
    dcutoff: float = 1.0


@dataclass(frozen=True)
class ChannelCalibration:
    joint: str
    rest: float                                   # raw value at the rest pose
    direction: int = 1                            # +1 or -1
    units_per_turn: float | None = None           # rotary encoder: raw units per turn (wraps)
    raw_range: tuple[float, float] | None = None  # potentiometer: raw range <-> angle range
    angle_range: tuple[float, float] | None = None   # degrees
    limits: tuple[float, float] | None = None     # degrees, clamped
    filter: FilterSettings | None = None
    id: int | None = None                         # Dynamixel id

    @property
    def wraps(self) -> bool:
        return self.units_per_turn is not None

    @property
    def radians_per_unit(self) -> float:
        """Signed: includes the direction."""
        if self.units_per_turn is not None:
            per_unit = 2 * math.pi / self.units_per_turn
        else:
            assert self.raw_range is not None and self.angle_range is not None, \
                "a channel has units_per_turn or both ranges"
            (r0, r1), (a0, a1) = self.raw_range, self.angle_range
            per_unit = math.radians(a1 - a0) / (r1 - r0)
        return self.direction * per_unit


@dataclass(frozen=True)
class Calibration:
    channels: tuple[ChannelCalibration, ...]
    # Per-channel arrays for the vectorised paths, built once.
    _rest: np.ndarray = field(init=False, repr=False, compare=False)
    _scale: np.ndarray = field(init=False, repr=False, compare=False)
    _turn: np.ndarray = field(init=False, repr=False, compare=False)     # 0: does not wrap
    _lo: np.ndarray = field(init=False, repr=False, compare=False)
    _hi: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        chans = tuple(self.channels)
        object.__setattr__(self, "channels", chans)
        def arr(xs: Iterable[float]) -> np.ndarray:
            return np.array(list(xs), dtype=np.float64)
        object.__setattr__(self, "_rest", arr(c.rest for c in chans))
        object.__setattr__(self, "_scale", arr(c.radians_per_unit for c in chans))
        object.__setattr__(self, "_turn", arr(c.units_per_turn or 0.0 for c in chans))
        object.__setattr__(self, "_lo", arr(math.radians(c.limits[0]) if c.limits else -np.inf
                                            for c in chans))
        object.__setattr__(self, "_hi", arr(math.radians(c.limits[1]) if c.limits else np.inf
                                            for c in chans))
        for a in (self._rest, self._scale, self._turn, self._lo, self._hi):
            a.setflags(write=False)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(c.joint for c in self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    def replace_channel(self, index: int, **changes: Any) -> Calibration:
        chans = list(self.channels)
        chans[index] = replace(chans[index], **changes)
        return Calibration(tuple(chans))

    def tracker(self) -> "AngleTracker":
        return AngleTracker(self)

    def to_raw(self, angles: Sequence[float] | np.ndarray) -> np.ndarray:
        """Radians, channel order -> the raw values a device would report (int64; encoders
        wrapped into one turn, [0, units_per_turn)), for replays and simulators: one sample
        (channels,) or a whole take at once (samples, channels)."""
        raw = np.rint(self._rest + np.asarray(angles, dtype=np.float64) / self._scale)
        wraps = self._turn > 0
        out: np.ndarray = np.where(wraps, np.mod(raw, np.where(wraps, self._turn, 1.0)), raw)
        return out.astype(np.int64)


class AngleTracker:
    """Converts a stream of raw samples to angles: unwraps each encoder across its seam
    (a step of more than half a turn is a wrap), applies rest, direction, scale and limits,
    and holds a channel's last angle while it reports None (stale)."""

    def __init__(self, calibration: Calibration) -> None:
        self.calibration = calibration
        n = len(calibration)
        self._last_raw = np.full(n, np.nan)       # last raw reading seen, as reported
        self._unwrapped = np.zeros(n)             # the same, made continuous
        self._angles = np.zeros(n)                # radians; rest pose until a reading comes

    def update(self, values: Sequence[float | None]) -> np.ndarray:
        """Angles in radians, channel order: a new array each call."""
        cal = self.calibration
        raw = np.array(values, dtype=np.float64)  # None -> nan
        fresh = ~np.isnan(raw)
        first = fresh & np.isnan(self._last_raw)
        # Steps since the last reading, folded into (-half turn, half turn] for encoders.
        # A channel's first reading is taken on the turn closest to its rest value.
        base = np.where(first, cal._rest, self._last_raw)
        step = raw - base
        wraps = cal._turn > 0
        turn = np.where(wraps, cal._turn, 1.0)
        folded = step - turn * np.round(step / turn)
        step = np.where(wraps, folded, step)
        prev = np.where(first, cal._rest, self._unwrapped)
        unwrapped = np.where(fresh, prev + step, self._unwrapped)
        self._unwrapped = unwrapped
        self._last_raw = np.where(fresh, raw, self._last_raw)
        angles = np.where(fresh, (unwrapped - cal._rest) * cal._scale, self._angles)
        angles = np.clip(angles, cal._lo, cal._hi)
        self._angles = angles
        return angles.copy()

    def pose(self, values: Sequence[int | None]) -> dict[str, float]:
        return dict(zip(self.calibration.joints, self.update(values).tolist()))
