"""A take on disk, read as it is needed: TakeFile(path) reads its header and its last lines
(where the end line, the duration and a cut-off recording show), and nothing else until
asked. The take file is its own index: its samples are in time order, so the line at any
time is found by bisecting the file's bytes (a few dozen small reads for an hour), and its
markers by a scan for their key (the file read once, at the speed of the disk).

    take = TakeFile("show.take.jsonl")
    take.duration, take.markers()            # the last sample's t; [Marker(t, label), ...]
    for block in take.blocks(take.offset_at(1800.0)):   # from half an hour in, a block at a time
        block.t, block.q, block.raw           # arrays; q in degrees

Reading all the blocks from the start checks every line as read_take does (TakeError
'FILE:LINE: reason' at the first that is not a take's); whole() is that, as one Take."""
from __future__ import annotations

import json
import mmap
import os
from pathlib import Path
from typing import Iterator

import numpy as np

from rig import user_file
from takes.errors import TakeError
from takes.format import (
    SUFFIX,
    Marker,
    SwapEvent,
    Take,
    _header,
    _hold,
    _Lines,
    _parse_calibration,
    header_character,
)
from takes.lines import Block, LineReader

READ_BLOCK = 4 << 20          # bytes a block, reading a take through (a whole read, an export)
PLAY_BLOCK = 64 << 10         # bytes a block while playing: a few ms of the reader thread's time
TAIL = 64 << 10               # bytes read back from the end at first, for the last sample
MARKER_WINDOW = 64 << 20      # bytes of the file mapped at a time, looking for markers
_WHITESPACE = b" \t\r\n\x0b\x0c"


class TakeFile:
    """A take file opened for reading; close() (or `with`) releases it. Raises TakeError
    ('FILE[:LINE]: reason') when the header or the last lines are not a take's."""

    body: int                 # where the lines after the header begin
    _found: tuple[tuple[Marker, ...], tuple[SwapEvent, ...]] | None    # the events, once scanned

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._where = _Lines(self.path)
        self._fd, size = user_file.open_regular(self.path, "take", TakeError, user_file.TAKE_LIMIT)
        try:
            self.warnings: list[str] = []
            self.stop = self._content_end(size)
            self._read_header()
            self._read_tail()
        except OSError as exc:
            self.close()
            raise TakeError(f"{self.path}: cannot read it: {exc.strerror or exc}") from None
        except BaseException:
            self.close()
            raise

    # -- what is known from the header and the tail ------------------------------------

    def name(self) -> str:
        n = self.path.name
        return n[:-len(SUFFIX)] if n.endswith(SUFFIX) else self.path.stem

    @property
    def character(self) -> str | None:
        return header_character(self.header)

    @property
    def duration(self) -> float:
        """The last sample's t (s); 0 without samples."""
        return self.last_t if self.last_t is not None else 0.0

    @property
    def empty(self) -> bool:
        return self.last_t is None

    @property
    def complete(self) -> bool:
        return self.end is not None

    # -- reading ----------------------------------------------------------------------

    def read(self, offset: int, size: int) -> bytes:
        return os.pread(self._fd, max(0, min(size, self.stop - offset)), offset)

    def blocks(self, start: int | None = None, size: int | None = None,
               reader: LineReader | None = None) -> Iterator[Block]:
        """The blocks of samples from byte `start` (a line's first byte; default the first
        line after the header) to the end, q in degrees (gaps nan). From the start, every
        line is checked in order as read_take does; `reader` keeps that state (the end
        line, the warnings) for the caller."""
        from_top = start is None or start == self.body
        start = self.body if start is None else start
        size = size or READ_BLOCK
        reader = reader or self.line_reader()
        lineno = self.header_lines + 1 if from_top else None
        at, carry = start, b""
        while at < self.stop or carry:
            data = carry + self.read(at, size)
            at += len(data) - len(carry)
            last = at >= self.stop
            if not last:
                cut = data.rfind(b"\n")
                if cut < 0:                        # a line longer than a block: read on
                    carry = data
                    continue
                data, carry = data[:cut + 1], data[cut + 1:]
            else:
                carry = b""
            block = reader.block(data, at - len(data) - len(carry), lineno, last)
            if lineno is not None:
                lineno += data.count(b"\n") + (0 if data.endswith(b"\n") else 1)
            if self.to_deg != 1.0:
                block.q *= self.to_deg
            yield block

    def line_reader(self) -> LineReader:
        return LineReader(self.path, len(self.joints), self.line_of)

    def whole(self) -> Take:
        """All of it in memory, checked line by line: what read_take returns."""
        reader = self.line_reader()
        blocks = list(self.blocks(reader=reader))
        n = sum(len(b) for b in blocks)
        j = len(self.joints)
        t = np.concatenate([b.t for b in blocks]) if blocks else np.zeros(0)
        q = np.concatenate([b.q for b in blocks]) if blocks else np.zeros((0, j))
        raw = None
        if any(b.raw is not None for b in blocks):
            raw = np.concatenate([b.raw if b.raw is not None else np.full((len(b), j), np.nan)
                                  for b in blocks])
        markers = sorted((m for b in blocks for m in b.markers), key=lambda m: m.t)
        swaps = sorted((e for b in blocks for e in b.swaps), key=lambda e: e.t)
        del blocks
        return Take(self.joints, t, _hold(q), raw, tuple(markers), self.header, self.calibration,
                    self.path, reader.end is not None, tuple(self._whole_warnings(reader, n)),
                    tuple(swaps))

    def _whole_warnings(self, reader: LineReader, n: int) -> list[str]:
        warnings = list(self._zeros) + reader.warnings
        if reader.end is None:
            warnings.append(f"{self.path}: no end line: the recording was cut short; "
                            f"{n} samples read")
        elif reader.end[1] != n:
            warnings.append(f"{self.path}:{reader.end[0]}: the end line counts {reader.end[1]} "
                            f"samples, the file holds {n}")
        return warnings

    def line_of(self, offset: int) -> int:
        """The line number of the line starting at byte `offset` (counted: for messages)."""
        count, at = 1, 0
        while at < offset:
            chunk = os.pread(self._fd, min(READ_BLOCK, offset - at), at)
            if not chunk:
                break
            count += chunk.count(b"\n")
            at += len(chunk)
        return count

    # -- finding a time, and the markers ------------------------------------------------

    def offset_at(self, t: float) -> int:
        """A line start at or before the first sample at or after time t: read blocks from
        there (the samples before t, at most a block of them, are the caller's to skip)."""
        lo, hi = self.body, self.stop
        while hi - lo > PLAY_BLOCK // 4:
            mid = self._line_start((lo + hi) // 2)
            if mid >= hi:
                # no line starts in the upper half (a marker's label of many KB): split
                # where that long line starts, unless it is lo's own line
                mid = self._line_around((lo + hi) // 2)[0]
                if mid <= lo:
                    break
            found = self._first_t(mid)
            if found is None or found >= t:
                hi = mid
            else:
                lo = mid
        return lo

    def _line_start(self, offset: int) -> int:
        """The start of the first line at or after byte `offset`."""
        if offset <= self.body:
            return self.body
        at = offset - 1
        while at < self.stop:
            chunk = self.read(at, 4096)
            cut = chunk.find(b"\n")
            if cut >= 0:
                return at + cut + 1
            at += len(chunk)
        return self.stop

    def _first_t(self, offset: int) -> float | None:
        """The t of the first sample line starting at `offset` or later (None: none)."""
        at = offset
        while at < self.stop:
            chunk = self.read(at, 4096)
            cut = chunk.find(b"\n")
            line = chunk if cut < 0 else chunk[:cut]
            if cut < 0 and at + len(chunk) < self.stop:      # a long line: read it whole
                line = self._whole_line(at)
            at += len(line) + 1
            try:
                obj = json.loads(line)
            except (ValueError, RecursionError):
                continue
            if isinstance(obj, dict) and "event" not in obj and "end" not in obj:
                t = obj.get("t")
                if isinstance(t, (int, float)) and type(t) is not bool and t == t:
                    return float(t)
        return None

    def _whole_line(self, at: int) -> bytes:
        parts = []
        while at < self.stop:
            chunk = self.read(at, READ_BLOCK)
            cut = chunk.find(b"\n")
            parts.append(chunk if cut < 0 else chunk[:cut])
            if cut >= 0:
                break
            at += len(chunk)
        return b"".join(parts)

    def markers(self) -> tuple[Marker, ...]:
        """The take's markers in time order (see _events)."""
        return self._events()[0]

    @property
    def swaps(self) -> tuple[SwapEvent, ...]:
        """The take's swap lines in time order (see _events)."""
        return self._events()[1]

    def _events(self) -> tuple[tuple[Marker, ...], tuple[SwapEvent, ...]]:
        """The markers and swap lines, found by a scan for '"event"' (lines that do not read
        as one are left to the readers that check every line). The file is mapped a window
        at a time and searched for the rarest letter of that key, 'v', which no sample line
        of today's puppet has: the speed of memchr, not of a reader."""
        if self._found is None:
            found: list[Marker | SwapEvent] = []
            for off in range(0, self.stop, MARKER_WINDOW):
                length = min(MARKER_WINDOW, self.stop - off)
                with mmap.mmap(self._fd, length, mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0),
                               mmap.PROT_READ, offset=off) as mm:
                    k = mm.find(b"v", max(self.body - off, 0))
                    while k >= 0:
                        # the key may cross into the window before or after this one
                        word = mm[k - 2:k + 5] if 2 <= k <= length - 5 else self.read(off + k - 2, 7)
                        if word == b'"event"':
                            a, b = self._line_around(off + k)
                            found.extend(_event(self.read(a, b - a)))
                            k = max(b - off, k + 1)
                        else:
                            k += 1
                        k = mm.find(b"v", k) if k < length else -1
            found.sort(key=lambda e: e.t)
            self._found = (tuple(e for e in found if isinstance(e, Marker)),
                           tuple(e for e in found if isinstance(e, SwapEvent)))
        return self._found

    def _line_around(self, pos: int) -> tuple[int, int]:
        """[start, end) of the line holding byte `pos` (its newline not included)."""
        start = pos
        while start > 0:
            at = max(0, start - 4096)
            cut = self.read(at, start - at).rfind(b"\n")
            if cut >= 0:
                start = at + cut + 1
                break
            start = at
        end = pos
        while end < self.stop:
            chunk = self.read(end, 4096)
            cut = chunk.find(b"\n")
            if cut >= 0:
                return start, end + cut
            end += len(chunk)
        return start, self.stop

    # -- opening ------------------------------------------------------------------------

    def _content_end(self, size: int) -> int:
        """Where the take ends: without the zeros a crash can leave where the last block was
        due (a warning) and the blank lines after its last line."""
        end = size
        while end > 0:
            chunk = os.pread(self._fd, min(end, 65536), end - min(end, 65536))
            kept = len(chunk.rstrip(b"\0"))
            end -= len(chunk) - kept
            if kept:
                break
        self._zeros = [f"{self.path}: {size - end} zero bytes at the end ignored "
                       f"(the recording was cut off)"] if end != size else []
        self.warnings += self._zeros
        while end > 0:
            chunk = os.pread(self._fd, min(end, 65536), end - min(end, 65536))
            kept = len(chunk.rstrip(_WHITESPACE))
            end -= len(chunk) - kept
            if kept:
                break
        return end

    def _read_header(self) -> None:
        self.header_lines = 1
        self._found = None
        if self.stop == 0:
            raise TakeError(f"{self.path}: empty file, not a take")
        line = self._whole_line(0)
        self.body = min(len(line) + 1, self.stop)
        try:
            obj = json.loads(line)
        except RecursionError:
            self._where.fail(1, "not a take line: arrays or objects nested too deeply")
        except (json.JSONDecodeError, UnicodeDecodeError):
            self._where.fail(1, "not a puppet take (the first line is not JSON)")
        except ValueError:
            self._where.fail(1, "a number with thousands of digits")
        self.header, self.joints, self.to_deg = _header(obj, self._where)
        self.calibration = None
        if "calibration" in self.header:
            self.calibration = _parse_calibration(self.header["calibration"],
                                                  f"{self.path}:1: calibration")
            if self.calibration.joints != self.joints:
                self._where.fail(1, f"calibration: its channels drive "
                                    f"{list(self.calibration.joints)}, the take's joints are "
                                    f"{list(self.joints)}")

    def _read_tail(self) -> None:
        """The last lines, checked: the last sample's t, the end line, a torn last line."""
        span = TAIL
        while True:
            start = self._line_start(max(self.body, self.stop - span))
            reader = self.line_reader()
            for _ in self.blocks(start, self.stop - start + 1, reader):
                pass
            self.end = reader.end
            self.last_t = reader.last_t
            if self.last_t is not None or start <= self.body:
                break
            span *= 4                     # only markers at the end: look further back
        self.warnings += reader.warnings
        if self.end is None and self.last_t is not None:
            self.warnings.append(f"{self.path}: no end line: the recording was cut short "
                                 f"at {self.last_t:.3f} s")

    def close(self) -> None:
        fd, self._fd = self._fd, -1
        if fd >= 0:
            os.close(fd)

    def __enter__(self) -> "TakeFile":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


def _event(line: bytes) -> list[Marker | SwapEvent]:
    """The marker or swap line's Marker or SwapEvent ([] for any other line)."""
    try:
        obj = json.loads(line)
    except (ValueError, RecursionError):
        return []
    if not isinstance(obj, dict) or obj.get("event") not in ("marker", "swap"):
        return []
    t = obj.get("t")
    if not isinstance(t, (int, float)) or isinstance(t, bool) or not abs(t) < float("inf"):
        return []
    if obj["event"] == "swap":
        name, shape = obj.get("set"), obj.get("shape")
        if isinstance(name, str) and name and isinstance(shape, str) and shape:
            return [SwapEvent(float(t), name, shape)]
        return []
    label = obj.get("label", "")
    return [Marker(float(t), label if isinstance(label, str) else str(label))]


def read_take(path: str | os.PathLike[str]) -> Take:
    """Read a whole take file; TakeError ('FILE:LINE: reason') when it is not one.
    TakeFile reads one a block at a time instead."""
    with TakeFile(path) as f:
        return f.whole()
