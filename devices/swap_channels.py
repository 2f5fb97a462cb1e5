"""Swap sets driven by an armature's channels, and the board every driver writes them on.

An armature file's channel may choose a drawing of a character's swap set instead of
turning a joint: a potentiometer or a trigger (value ranges), a button on a serial armature
(0 or 1 on the line), a Dynamixel servo used as a jaw (its raw ticks):

    [[channel]]
    swap = "mouth"                      # the character's swap set it chooses in
    shapes = { closed = [0, 299], open = [300, 699], wide = [700, 1023] }
                                        # raw value ranges, inclusive, one a shape
    [[channel]]
    swap = "eyes"
    shapes = { open = 0, closed = 1 }   # one value a shape: a button

A value in none of the ranges keeps the shape shown (a value between two ranges is a dead
band). The channel's raw value sits in the frame where the channel sits in the file, as a
joint channel's does.

SwapBoard holds, per set, the shape it shows now, written by whoever drives it (the reader
thread for channels and takes, the voice, the live loop's blinks) and read whole by anyone
(the render loop, the recorder, OSC out): its `state` is a dict replaced on every change,
never changed in place, so a reader takes it with one attribute read."""
from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Mapping, Sequence


@dataclass(frozen=True)
class SwapChannel:
    swap: str                                        # the swap set's name
    ranges: tuple[tuple[str, float, float], ...]     # (shape, low, high), inclusive
    position: int                                    # where its value is in the device's frame
    id: int | None = None                            # Dynamixel id

    @property
    def shapes(self) -> tuple[str, ...]:
        return tuple(s for s, _, _ in self.ranges)

    def shape_of(self, value: float | None) -> str | None:
        """The shape whose range holds `value`; None: none does (or no value)."""
        if value is None:
            return None
        for shape, lo, hi in self.ranges:
            if lo <= value <= hi:
                return shape
        return None

    def value_of(self, shape: str) -> int | None:
        """A raw value that chooses `shape` (the middle of its range), for simulators."""
        for s, lo, hi in self.ranges:
            if s == shape:
                return int(round((lo + hi) / 2))
        return None


class SwapBoard:
    """The shape each swap set shows now. set() from any thread; `state` to read.

    `device_sets`: the sets the device drives (set with device=True: an armature's swap
    channels, a take's swap lines, OSC); the voice and the automatic blinks leave those
    alone."""

    def __init__(self) -> None:
        self.state: Mapping[str, str] = {}
        self.device_sets: frozenset[str] = frozenset()
        self._lock = threading.Lock()          # between writers only

    def set(self, name: str, shape: str, device: bool = False) -> None:
        if device and name not in self.device_sets:
            with self._lock:
                self.device_sets = self.device_sets | {name}
        if self.state.get(name) == shape:
            return
        with self._lock:
            state = dict(self.state)
            state[name] = shape
            self.state = state

    def update(self, shapes: Mapping[str, str], device: bool = False) -> None:
        for name, shape in shapes.items():
            self.set(name, shape, device)


class SwapChannels:
    """The swap channels of one armature, and which frame positions are its joints'.

    `read(values, board)` chooses each channel's shape on the board; `joint_values(values)`
    is the frame without the swap channels' values (what the calibration is for)."""

    def __init__(self, channels: Sequence[SwapChannel], n_channels: int) -> None:
        self.channels = tuple(channels)
        swap_at = {c.position for c in self.channels}
        self.joint_positions = tuple(i for i in range(n_channels) if i not in swap_at)
        self.n_channels = n_channels

    @property
    def sets(self) -> tuple[str, ...]:
        return tuple(c.swap for c in self.channels)

    def read(self, values: Sequence[float | None], board: SwapBoard) -> None:
        if len(values) != self.n_channels:
            return                  # the calibration reports a frame of the wrong length
        for c in self.channels:
            shape = c.shape_of(values[c.position])
            if shape is not None:
                board.set(c.swap, shape, device=True)

    def joint_values(self, values: Sequence[float | None]) -> tuple[float | None, ...]:
        if len(values) != self.n_channels:
            return tuple(values)
        return tuple(values[i] for i in self.joint_positions)
