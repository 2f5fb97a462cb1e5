"""Playing a take back through the same reader as a device: ReplaySource.

    source = ReplaySource("takes/take-0001.take.jsonl", speed=1.0, loop=False)
    reader = Reader(source, source.calibration)  # the angles come out as they were recorded
"""
from __future__ import annotations

import os
import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from devices.calibration import Calibration, ChannelCalibration
from devices.source import Sample, Source, Status
from takes.errors import TakeError
from takes.feed import FeedBlock, feed_of, has_raw_values, open_take, sample_interval
from takes.format import Take
from takes.reader import TakeFile
from takes.swap_track import SwapTrack

if TYPE_CHECKING:
    from devices.opener import Setup


def identity_calibration(joints: Sequence[str]) -> Calibration:
    """Channels whose raw value is the angle in degrees: what a ReplaySource of a take
    without raw values feeds the reader."""
    return Calibration(tuple(ChannelCalibration(joint=j, rest=0.0, raw_range=(0.0, 1.0),
                                                angle_range=(0.0, 1.0)) for j in joints))


def _load_to_play(take: Take | TakeFile | str | os.PathLike[str]) -> Take | TakeFile:
    loaded = take if isinstance(take, (Take, TakeFile)) else open_take(take)
    if loaded.empty if isinstance(loaded, TakeFile) else loaded.frames == 0:
        raise TakeError(f"{loaded.path or 'take'}: has no samples")
    return loaded


class ReplaySource(Source):
    """ReplaySource(take, speed=1.0, loop=False, values="auto") — a Source that plays a take
    (a Take, a takes.reader.TakeFile, or a path: a long take file is read as it plays,
    see takes.feed.open_take) paced by its own timestamps.

    A sample's `t` is the monotonic time it was due (so its spacing is the take's divided
    by `speed`), its values the take's raw values when it has them and a calibration
    ("auto" or "raw"), else its angles in degrees ("angles"): `calibration` is the one
    that turns them into the recorded angles, so Reader(source, source.calibration) works.
    seek(t), pause(), resume() and `speed` may be used from any thread while it plays.
    Without loop it stops at the end (`ended`); with loop the last sample is held one
    sample interval and the take starts again. A line of a take file that is not a take's,
    met while playing, ends the pass there: `error` and take_news() say which."""

    kind = "replay"

    def __init__(self, take: Take | TakeFile | str | os.PathLike[str], speed: float = 1.0,
                 loop: bool = False, values: str = "auto") -> None:
        super().__init__()
        self.take = _load_to_play(take)
        if values not in ("auto", "raw", "angles"):
            raise ValueError(f"values must be 'auto', 'raw' or 'angles', not {values!r}")
        has_raw = self.take.calibration is not None and has_raw_values(self.take)
        if values == "raw" and not has_raw:
            raise TakeError(f"{self.take.path or 'take'}: has no raw values and calibration "
                            f"to replay")
        self.uses_raw = has_raw and values != "angles"
        self.channels = self.take.joints
        self.calibration = self.take.calibration if self.uses_raw else \
            identity_calibration(self.take.joints)
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        self._speed = float(speed)
        self._feed = feed_of(self.take, self.uses_raw)
        first = self._feed.first()                # one block of the take as Python values
        if first is None:
            raise TakeError(f"{self.take.path or 'take'}: has no samples")
        self._block: FeedBlock = first
        self.loop_period = self.take.duration + sample_interval(self.take, self._block)
        self.loop = loop
        self.ended = False
        self.passes = 0                       # times the take came round again
        self.error: str | None = None         # a line met while playing that is not a take's
        self._news: list[str] = []
        self._cond = threading.Condition()
        self._index = 0                       # into self._block
        self._origin = 0.0                    # monotonic time of take time 0 this pass
        self._paused_at: float | None = None  # take time where it is paused
        self._still = False                   # paused and sought: show that sample once
        self._seq = 0
        self._swap_track = SwapTrack(self.take.swaps)
        self._swaps_now: Mapping[str, str] = {}

    # -- control (any thread) -------------------------------------------------------

    def open(self) -> None:
        with self._cond:
            if self._paused_at is None:
                self._origin = time.monotonic() - self._time(self._index) / self._speed
            self.status = Status.CONNECTED
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self.status = Status.CLOSED
            self._cond.notify_all()

    @classmethod
    def from_spec(cls, target: str | None, setup: Setup) -> ReplaySource:
        """`replay:TAKE`: the take file, looping unless the setup says not to."""
        return cls(target or "", loop=setup.loop)

    @property
    def label(self) -> str:
        return f"replay {self.take.name()}"

    def device_info(self) -> dict[str, Any]:
        info = super().device_info()
        if self.take.path is not None:
            info["take"] = str(self.take.path)
        return info

    def take_news(self) -> list[str]:
        """What went wrong while playing, each once (the terminal, the HUD)."""
        with self._cond:
            news, self._news = self._news, []
        return news

    @property
    def speed(self) -> float:
        return self._speed

    @speed.setter
    def speed(self, value: float) -> None:
        if not value > 0:
            raise ValueError(f"speed must be > 0, got {value!r}")
        with self._cond:
            pos = self._position(time.monotonic())
            self._speed = float(value)
            self._origin = time.monotonic() - pos / self._speed
            self._cond.notify_all()

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    @property
    def position(self) -> float:
        """Where the playback is, in take time (s)."""
        with self._cond:
            return self._position(time.monotonic())

    def _position(self, now: float) -> float:
        if self._paused_at is not None:
            return self._paused_at
        if self.ended:
            return self.take.duration
        return min(max((now - self._origin) * self._speed, 0.0), self.loop_period)

    def pause(self) -> None:
        with self._cond:
            if self._paused_at is None:
                self._paused_at = self._position(time.monotonic())

    def resume(self) -> None:
        with self._cond:
            if self._paused_at is not None:
                self._origin = time.monotonic() - self._paused_at / self._speed
                self._paused_at = None
                self._cond.notify_all()

    def seek(self, t: float) -> None:
        """Go to take time t (clamped to the take); playing on from there, or, when
        paused, showing the sample there once."""
        with self._cond:
            t = min(max(float(t), 0.0), self.take.duration)
            block = self._read(lambda: self._feed.at(t))
            if block is None:
                return
            self._block = block
            self._index = int(np.searchsorted(block.t, t, side="left"))
            self.ended = False
            if self._paused_at is not None:
                self._paused_at, self._still = t, True
            else:
                self._origin = time.monotonic() - t / self._speed
            self._cond.notify_all()

    # -- reading (the reader thread) -----------------------------------------------

    def read(self, timeout: float) -> Sample | None:
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                if self.status is Status.CLOSED:
                    return None
                now = time.monotonic()
                due = self._due()
                if due is not None and due <= now:
                    return self._emit(due)
                if self._still:
                    self._still = False
                    return self._emit(now, advance=False)
                if now >= deadline:
                    return None
                self._cond.wait((deadline if due is None else min(due, deadline)) - now)

    def _time(self, i: int) -> float:
        times = self._block.times
        return times[min(i, len(times) - 1)]

    def _read(self, step: Callable[[], FeedBlock | None]) -> FeedBlock | None:
        """A block from the feed; None, with `error` and the news, on a line that is not
        a take's (that pass of the take ends there)."""
        try:
            return step()
        except TakeError as exc:
            if self.error is None:
                self._news.append(f"{exc}; the take stops there")
            self.error = str(exc)
            return None

    def _due(self) -> float | None:
        """When the next sample is due; None when paused or at the end."""
        if self._paused_at is not None or self.ended:
            return None
        if self._index >= len(self._block.times):
            block = self._read(self._feed.next)
            if block is not None:
                self._block, self._index = block, 0
            elif not self.loop:
                self.ended = True
                return None
            else:
                block = self._read(self._feed.first)
                if block is None:
                    self.ended = True
                    return None
                self._origin += self.loop_period / self._speed
                self._block, self._index = block, 0
                self.passes += 1
        return self._origin + self._block.times[self._index] / self._speed

    def swap_state(self) -> Mapping[str, str]:
        """The take's swap sets at the sample read last (the reader puts them on its board)."""
        return self._swaps_now

    def _emit(self, t: float, advance: bool = True) -> Sample:
        rows = self._block.rows
        i = min(self._index, len(rows) - 1)
        if self._swap_track:
            self._swaps_now = self._swap_track.at(self._block.times[i])
        sample = Sample(t, self._seq, rows[i])
        self._seq += 1
        if advance:
            self._index += 1
        self.counters.samples += 1
        return sample
