"""Serial armature protocol v1: the line parser, bytes in, frames out (no I/O).

    frame  = values [ "*" HH ] "\\r"? "\\n"      values = int ( "," int )*
    HH     = two hex digits, the XOR of every byte before "*" (NMEA style); optional
    "#..." = an information line from the firmware, never a frame

A line longer than MAX_LINE bytes (not counting its "\\r\\n"), a wrong number of values,
a non-integer or a bad checksum is dropped and counted by kind; the parser resynchronises
at the next newline. Blank lines carry nothing and are skipped without counting.
"""
from __future__ import annotations

from collections import deque
from functools import reduce
from operator import xor
from typing import Iterable

MAX_LINE = 256
INFO_KEPT = 8

# Kinds of dropped line, as counted in LineParser.dropped (and the source's Counters.detail).
TOO_LONG = "too_long"
COUNT = "count"
NOT_INT = "not_int"
CHECKSUM = "checksum"

_HEX = b"0123456789abcdefABCDEF"
_DIGITS = b"0123456789"
_PAD = [bytes(n) for n in range(8)]


def xor8(data: bytes) -> int:
    """XOR of all bytes of `data` (the protocol checksum). XORs them eight at a time as
    64-bit words (zero padding changes nothing), then folds the word: ten C-level steps
    for a 16-channel line instead of eighty."""
    x = reduce(xor, memoryview(data + _PAD[-len(data) & 7]).cast("Q"), 0)
    x ^= x >> 32
    x ^= x >> 16
    x ^= x >> 8
    return x & 0xFF


def checksum_hex(values: bytes) -> bytes:
    """The two upper-case hex digits a sender appends after "*"."""
    return b"%02X" % xor8(values)


def encode_frame(values: Iterable[int], checksum: bool = True) -> bytes:
    """One frame as the firmware sends it (for tests, replays and simulators)."""
    body = b",".join(b"%d" % v for v in values)
    return body + b"*" + checksum_hex(body) + b"\r\n" if checksum else body + b"\r\n"


class LineParser:
    """Streaming parser. feed(bytes) -> list of frames (tuples of int), in order.

    `channels` fixes the number of values a frame must have; None: the first good frame
    fixes it. `dropped` counts rejected lines by kind; `info` keeps the last few "#" lines,
    `info_total` counts them all; `wrong_count` is how many values the last line of the
    wrong length had (what the board sends, to say so).
    `fresh=True` says the stream may start in the middle of a line (a port just opened):
    the first line is then kept only if its checksum vouches for it (it may be the tail
    of a line); otherwise it is expected loss, tallied in `skipped`, not in `dropped`."""

    __slots__ = ("channels", "dropped", "info", "info_total", "wrong_count", "skipped", "_buf",
                 "_discarding", "_fresh")

    def __init__(self, channels: int | None = None, fresh: bool = False) -> None:
        self.channels = channels
        self.dropped: dict[str, int] = {}
        self.info: deque[str] = deque(maxlen=INFO_KEPT)
        self.info_total = 0
        self.wrong_count: int | None = None
        self.skipped = 0
        self._buf = b""
        self._discarding = False    # inside an over-long line: drop bytes until its newline
        self._fresh = fresh

    def reset(self, fresh: bool = True) -> None:
        """Forget any partial line (after a reconnect); keep the counts and the channel count."""
        self._buf = b""
        self._discarding = False
        self._fresh = fresh

    def feed(self, data: bytes) -> list[tuple[int, ...]]:
        frames: list[tuple[int, ...]] = []
        if not data:
            return frames
        lines = data.split(b"\n")
        tail = lines.pop()              # bytes after the last newline: an unfinished line
        if lines:
            lines[0] = self._buf + lines[0]
            self._buf = b""
            if self._discarding:        # the over-long line ends here; it was counted already
                self._discarding = False
                del lines[0]
            for line in lines:
                frame = self._parse(line)
                if frame is not None:
                    frames.append(frame)
        else:
            tail = self._buf + tail
        if self._discarding:
            tail = b""
        elif len(tail) > MAX_LINE + 1:  # +1: a "\r" may still come before its "\n"
            self._drop(TOO_LONG)
            self._discarding = True
            tail = b""
        self._buf = tail
        return frames

    def _drop(self, kind: str) -> None:
        if self._fresh:                 # the first line after opening a port mid-stream
            self._fresh = False
            self.skipped += 1
            return
        self.dropped[kind] = self.dropped.get(kind, 0) + 1

    def _parse(self, line: bytes) -> tuple[int, ...] | None:
        if line[-1:] == b"\r":
            line = line[:-1]
        if not line:
            return None
        if len(line) > MAX_LINE:
            self._drop(TOO_LONG)
            return None
        if line[:1] == b"#":
            self._fresh = False
            self.info.append(line[1:].decode("utf-8", "replace").strip())
            self.info_total += 1
            return None
        star = line.find(b"*")
        if star >= 0:
            hh = line[star + 1:]
            line = line[:star]
            if len(hh) != 2 or hh.strip(_HEX) or int(hh, 16) != xor8(line):
                self._drop(CHECKSUM)
                return None
        elif self._fresh:               # may be the tail of a line: only a checksum vouches for it
            self._drop(CHECKSUM)
            return None
        # int() alone would also take spaces, "_" and "+"; the protocol allows digits and "-".
        if not line or line.translate(None, b",-").strip(_DIGITS):
            self._drop(NOT_INT)
            return None
        try:
            frame = tuple(map(int, line.split(b",")))
        except ValueError:              # "", "-", "1-2": digits in the wrong places
            self._drop(NOT_INT)
            return None
        if self.channels is None:
            self.channels = len(frame)
        elif len(frame) != self.channels:
            self._drop(COUNT)
            self.wrong_count = len(frame)
            return None
        self._fresh = False
        return frame
