"""A take's samples a block at a time, for playing it (devices.replay_source.ReplaySource): a
take in memory (takes.format.Take) in slices of its arrays, a take on disk
(takes.reader.TakeFile) read as the playback gets there. Either way the replay holds
one block of samples as Python values, never the whole take (an hour at 1 kHz would be
gigabytes of them).

    feed = feed_of(take)                 # a Take, a TakeFile, or a path
    block = feed.first()                 # FeedBlock: times (list), rows (list of tuples)
    block = feed.next()                  # the one after; None at the end
    block = feed.at(t)                   # the block holding the first sample at or after t

A block's rows are the raw values (ints, None where there is none) or the angles in
degrees, as `values` asks. Reading on disk can raise TakeError (a line that is not a
take's, found when the playback gets to it)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from takes.chunks import Holder
from takes.format import Take
from takes.lines import Block
from takes.reader import PLAY_BLOCK, TakeFile, read_take

ROWS = 4096                   # samples a block of a take in memory
CHECK_WHOLE = 16 << 20        # bytes: a take file up to this size is read and checked whole first


Row = tuple[float | int | None, ...]      # one sample's values: raw ints (None: no value) or degrees


@dataclass(frozen=True)
class FeedBlock:
    times: list[float]
    rows: list[Row]
    t: np.ndarray             # the times as an array (for searchsorted)


def open_take(path: str | os.PathLike[str], check_whole: int = CHECK_WHOLE) -> Take | TakeFile:
    """A take to play: read and checked whole (a Take) when it is small, else a TakeFile
    read as it plays (a line that is not a take's is found when the playback reaches it:
    an hour's take starts at once instead of after a minute's reading)."""
    try:
        size = os.stat(path).st_size
    except OSError:
        size = 0                  # read_take names what is wrong
    if size <= check_whole:
        return read_take(path)
    return TakeFile(path)


def _rows(values: np.ndarray, raw: bool) -> list[Row]:
    if not raw:
        return [tuple(r) for r in values.tolist()]
    if not np.isnan(values).any():
        return [tuple(r) for r in values.astype(np.int64).tolist()]
    return [tuple(None if math.isnan(v) else int(v) for v in r) for r in values.tolist()]


class ArrayFeed:
    """A Take in memory, ROWS samples a block."""

    def __init__(self, take: Take, raw: bool) -> None:
        self.take, self.raw = take, raw
        self._at = 0

    def _block(self, at: int) -> FeedBlock | None:
        if at >= self.take.frames:
            return None
        self._at = at
        t = self.take.t[at:at + ROWS]
        whole = self.take.raw if self.raw else self.take.q
        assert whole is not None, "raw values are fed only from a take that has them"
        values = whole[at:at + ROWS]
        return FeedBlock(t.tolist(), _rows(values, self.raw), t)

    def first(self) -> FeedBlock | None:
        return self._block(0)

    def next(self) -> FeedBlock | None:
        return self._block(self._at + ROWS)

    def at(self, t: float) -> FeedBlock | None:
        i = int(np.searchsorted(self.take.t, t, side="left"))
        return self._block(min(i, self.take.frames - 1) // ROWS * ROWS)


class FileFeed:
    """A TakeFile, PLAY_BLOCK bytes a block: a few ms of parsing each, in the reader
    thread, about every quarter second of a 1 kHz take. Gaps in the angles hold the last
    value, as in a take read whole."""

    def __init__(self, take: TakeFile, raw: bool) -> None:
        self.take, self.raw = take, raw
        self._blocks: Iterator[Block] | None = None
        self._hold = Holder(len(take.joints))

    def _start(self, offset: int | None) -> Iterator[Block]:
        self._blocks = self.take.blocks(offset, PLAY_BLOCK)
        if offset is None or offset == self.take.body:
            self._hold = Holder(len(self.take.joints))
        return self._blocks

    def next(self) -> FeedBlock | None:
        if self._blocks is None:
            self._blocks = self._start(None)
        for block in self._blocks:
            if len(block):
                return self._feed_block(block)
        return None

    def _feed_block(self, block: Block) -> FeedBlock:
        q = self._hold(block.q)       # the last value before a gap, across blocks too
        if self.raw:
            values = block.raw if block.raw is not None else np.full(q.shape, np.nan)
        else:
            values = q
        return FeedBlock(block.t.tolist(), _rows(values, self.raw), block.t)

    def first(self) -> FeedBlock | None:
        self._start(None)
        return self.next()

    def at(self, t: float) -> FeedBlock | None:
        self._start(self.take.offset_at(t))
        block = self.next()
        while block is not None and block.times[-1] < t:
            following = self.next()
            if following is None:
                return block              # t is past the last sample: hold it
            block = following
        return block


def has_raw_values(take: Take | TakeFile) -> bool:
    """Whether the take has raw values (on disk: whether its first samples do)."""
    if isinstance(take, Take):
        return take.raw is not None
    block = next((b for b in take.blocks(None, PLAY_BLOCK) if len(b)), None)
    return block is not None and block.raw is not None


def feed_of(take: Take | TakeFile, raw: bool) -> ArrayFeed | FileFeed:
    return ArrayFeed(take, raw) if isinstance(take, Take) else FileFeed(take, raw)


def sample_interval(take: Take | TakeFile, first: FeedBlock) -> float:
    """The typical time between samples: the take's own, or the first block's median."""
    if isinstance(take, Take):
        return take.sample_interval
    return float(np.median(np.diff(first.t))) if len(first.t) > 1 else 0.0
