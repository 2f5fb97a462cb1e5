"""The body lines of a take (samples, markers, the end line) read into arrays, a block of
bytes at a time, with the checks of the take format (takes/format.py's docstring).

Most of a take is sample lines of one shape, as TakeWriter writes them: those are checked
and converted a run at a time (_fast_run: a few whole-block byte and numpy operations,
takes.numbers; several times the json module's speed); anything else (markers, the end line, a line of
another shape, anything odd) goes line by line through the json module, so every message
is the one a line-by-line reader gives. The fast path only takes what the slow one would
take the same way; whenever it is not sure, the lines go the slow way.

A sample's shape is learnt from a line the json module read: its keys in order, each a
number or a list of numbers. Keys the reader does not know (a later puppet's per-sample
fields) are part of the shape and skipped, so they do not slow it down."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Callable, NoReturn

import numpy as np

from takes.errors import TakeError
from takes.format import (
    _NUMBER_TYPES,
    MAX_T,
    Marker,
    SwapEvent,
    _brief,
    _is_finite,
    _is_whole,
    _swap_event,
    _values,
)
from takes.numbers import numbers

# what the number characters leave of a line: its shape (keys, brackets, commas)
_NUMBER_CHARS = b"0123456789.-+ "
_STRUCTURE = b'{}[]":,\n'
_TO_SPACES = bytes.maketrans(_STRUCTURE, b" " * len(_STRUCTURE))
MIN_RUN = 32                   # lines worth the fast path; shorter runs go line by line


@dataclass
class Block:
    """Samples (q in the file's units, nan where a value is missing), and the markers and swap lines of
    a stretch of the file: bytes [start, stop)."""
    t: np.ndarray
    q: np.ndarray
    raw: np.ndarray | None
    markers: list[Marker] = field(default_factory=list)
    swaps: list[SwapEvent] = field(default_factory=list)
    start: int = 0
    stop: int = 0

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class _Shape:
    """A sample line's layout: its keys in order and how many numbers each holds (0: a
    single number, not a list)."""
    keys: tuple[tuple[str, int], ...]
    width: int
    blank: bytes                 # the keys' letters: none of them is in a number or null

    def columns(self, key: str) -> slice | None:
        at = 0
        for k, count in self.keys:
            size = max(count, 1)
            if k == key:
                return slice(at, at + size)
            at += size
        return None


def _shape_of(obj: dict[str, Any], n: int) -> _Shape | None:
    keys = []
    for k, v in obj.items():
        if not (k.isascii() and k.replace("_", "a").isalpha()):
            return None          # letters only: two lines of one skeleton have the same keys
        if type(v) in (int, float):
            keys.append((k, 0))
        elif isinstance(v, list) and v and all(type(x) in _NUMBER_TYPES for x in v):
            keys.append((k, len(v)))
        else:
            return None
    d = dict(keys)
    if d.get("t") != 0 or d.get("q") != n or d.get("raw", n) != n:
        return None
    letters = set("".join(k for k, _ in keys).encode())
    if letters & set(b"nuleE"):          # they would take a null's or an exponent's letters
        return None
    return _Shape(tuple(keys), sum(max(c, 1) for _, c in keys), bytes(sorted(letters)))


def _skeleton(text: bytes) -> bytes:
    return (text.replace(b"null", b"") if b"null" in text else text).translate(None, _NUMBER_CHARS)


class LineReader:
    """Reads the body of one take in order: block(data, start, lineno, last) -> Block.

    `lineno` is the number of the block's first line, or None when it is not known (a
    block read after a seek): `line_of(start)` then counts it, only for a message.
    `n` joints; `path` names the file in messages. Tolerated problems go to `warnings`."""

    def __init__(self, path: object, n: int, line_of: Callable[[int], int] | None = None) -> None:
        self.path, self.n = path, n
        self.line_of = line_of
        self.last_t: float | None = None
        self.end: tuple[int | None, int] | None = None    # (line, frames) of the end line
        self.samples = 0
        self.warnings: list[str] = []
        self._shapes: dict[bytes, _Shape] = {}

    # -- one block ------------------------------------------------------------------

    def block(self, data: bytes, start: int, lineno: int | None, last: bool = False) -> Block:
        """The lines of data (whole lines; at the end of the file the last may be torn)."""
        self._start, self._lineno = start, lineno
        self._pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []
        self._markers: list[Marker] = []
        self._swaps: list[SwapEvent] = []
        if data.endswith(b"\n"):
            data = data[:-1]
        count = data.count(b"\n") + 1 if data else 0
        fast = self._fast_run(data, count) if count >= MIN_RUN else None
        if fast is not None:
            self._pieces.append(fast)
        elif count:
            # each line's skeleton, made in one pass over the block (they keep its newlines)
            self._lines(data.split(b"\n"), _skeleton(data).split(b"\n"), last)
        return self._finish(start, start + len(data) + 1)

    def _lines(self, lines: list[bytes], skeletons: list[bytes], last: bool) -> None:
        """Runs of lines of one known shape the fast way, the rest one by one."""
        i, b = 0, len(lines)
        while i < b:
            shape_key = skeletons[i]
            j = i
            if shape_key in self._shapes:
                while j < b and skeletons[j] == shape_key:
                    j += 1
            if j - i >= MIN_RUN:
                fast = self._fast_run(b"\n".join(lines[i:j]), j - i)
                if fast is not None:
                    self._pieces.append(fast)
                    i = j
                    continue
            for k in range(i, max(j, i + 1)):
                self._line(lines[k], k, last and k == b - 1)
            i = max(j, i + 1)

    def _finish(self, start: int, stop: int) -> Block:
        pieces = self._pieces
        if not pieces:
            return Block(np.zeros(0), np.zeros((0, self.n)), None, self._markers, self._swaps,
                         start, stop)
        t = np.concatenate([p[0] for p in pieces])
        q = np.concatenate([p[1] for p in pieces])
        raw = None
        if any(p[2] is not None for p in pieces):
            raw = np.concatenate([p[2] if p[2] is not None else np.full((len(p[0]), self.n), np.nan)
                                  for p in pieces])
        self.samples += len(t)
        return Block(t, q, raw, self._markers, self._swaps, start, stop)

    # -- the fast path ---------------------------------------------------------------

    def _fast_run(self, text: bytes, count: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
        """(t, q, raw) of `count` sample lines of one known shape, or None when they are
        not exactly that (they then go line by line)."""
        cut = text.find(b"\n")
        shape = self._shapes.get(_skeleton(text[:cut] if cut >= 0 else text))
        if shape is None:
            if self._shapes or not self._learn(text[:cut] if cut >= 0 else text):
                return None
            return self._fast_run(text, count)
        skel = _skeleton(text[:cut] if cut >= 0 else text)
        if _skeleton(text) != b"\n".join([skel] * count):
            return None
        values = numbers(text.translate(_TO_SPACES, shape.blank))
        if values is None or values.size != count * shape.width:
            return None
        rows = values.reshape(count, shape.width)
        if np.isinf(rows).any():                       # a number too large: the slow way names it
            return None
        t = rows[:, shape.columns("t")][:, 0]
        if np.isnan(t).any() or (np.abs(t) > MAX_T).any() or (np.diff(t) < 0).any() \
                or (self.last_t is not None and t[0] < self.last_t):
            return None
        raw_cols = shape.columns("raw")
        raw = None
        if raw_cols is not None:
            raw = rows[:, raw_cols]
            whole = np.isnan(raw) | (raw == np.floor(raw))
            if not whole.all():
                return None
        self.last_t = float(t[-1])
        return t.copy(), rows[:, shape.columns("q")].copy(), None if raw is None else raw.copy()

    def _learn(self, line: bytes) -> bool:
        """Take the shape of a sample line the json module reads as one; True if it did."""
        try:
            obj = json.loads(line)
        except (ValueError, RecursionError):
            return False
        if not isinstance(obj, dict) or "end" in obj or "event" in obj:
            return False
        shape = _shape_of(obj, self.n)
        if shape is None:
            return False
        self._shapes[_skeleton(line)] = shape
        return True

    # -- line by line ------------------------------------------------------------------

    def lineno(self, k: int) -> int:
        """The file's line number of the block's line k."""
        if self._lineno is None:
            self._lineno = self.line_of(self._start) if self.line_of else 0
        return self._lineno + k

    def _known_line(self, k: int) -> int | None:
        """The line number when it is known without counting (None after a seek)."""
        return None if self._lineno is None else self._lineno + k

    def fail(self, k: int, reason: str) -> NoReturn:
        raise TakeError(f"{self.path}:{self.lineno(k)}: {reason}")

    def _line(self, line: bytes, k: int, last: bool) -> None:
        if not line.strip():        # the file's trailing blank lines are not read: this one
            self.fail(k, "not JSON: Expecting value")       # has lines after it
        obj = self._loads(line, k, last)
        if obj is None:
            return
        if not isinstance(obj, dict):
            self.fail(k, f"expected a JSON object, got {type(obj).__name__}")
        if self.end is not None:
            at = "" if self.end[0] is None else f" (line {self.end[0]})"
            self.fail(k, f"more lines after the end line{at}")
        if obj.get("end") is True:
            frames = obj.get("frames")
            if not _is_whole(frames) or frames < 0:
                self.fail(k, f"frames: expected a whole number, got {_brief(frames)}")
            self.end = (self._known_line(k), int(frames))
        elif "event" in obj:
            if obj["event"] == "marker":
                mt, label = obj.get("t"), obj.get("label", "")
                if not _is_finite(mt):
                    self.fail(k, f"marker t: expected a time in s, got {_brief(mt)}")
                self._markers.append(Marker(float(mt), label if isinstance(label, str) else str(label)))
            elif obj["event"] == "swap":
                self._swaps.append(_swap_event(obj, k, self))
            # other events: a later puppet's; nothing to do with them here
        elif "t" in obj or "q" in obj:
            self._sample(obj, k)
            if not self._shapes:
                self._learn(line)
        else:
            self.fail(k, "neither a sample (t, q), a marker nor the end line")

    def _loads(self, line: bytes, k: int, last: bool) -> Any:
        try:
            return json.loads(line)
        except RecursionError:                # thousands of nested brackets
            self.fail(k, "not a take line: arrays or objects nested too deeply")
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            if last:                          # torn while being written: keep the rest
                at = self._known_line(k)
                self.warnings.append(f"{self.path}{'' if at is None else f':{at}'}: torn last line "
                                     f"dropped (the recording was cut off while writing it)")
                return None
            self.fail(k, f"not JSON: {exc.msg if hasattr(exc, 'msg') else exc}")
        except ValueError:                    # an integer of more than 4300 digits
            self.fail(k, "a number with thousands of digits")

    def _sample(self, obj: dict[str, Any], k: int) -> None:
        t = obj.get("t")
        if not _is_finite(t):
            self.fail(k, f"t: expected a time in s, got {_brief(t)}")
        if abs(t) > MAX_T:
            self.fail(k, f"t: {_brief(t)} s; a take lasts at most {MAX_T:.0f} s "
                         f"({MAX_T / 3600:.0f} hours)")
        if self.last_t is not None and t < self.last_t:
            self.fail(k, f"t: {t} is before the previous sample's {self.last_t}")
        q = self._floats(_values(obj.get("q"), self.n, "q", k, self), "q", k)
        raw_values = obj.get("raw")
        raw = None
        if raw_values is not None:
            raw = self._floats(_values(raw_values, self.n, "raw", k, self, True), "raw", k)
        self.last_t = float(t)
        self._pieces.append((np.array([self.last_t]), q[None, :],
                             None if raw is None else raw[None, :]))

    def _floats(self, values: list[int | float | None], key: str, k: int) -> np.ndarray:
        try:
            return np.array([math.nan if v is None else v for v in values], np.float64)
        except OverflowError:
            bad = next(v for v in values if type(v) is int and not _is_finite(v))
            self.fail(k, f"{key}: an integer of {bad.bit_length()} bits, too large "
                         f"for an angle or an encoder value")
