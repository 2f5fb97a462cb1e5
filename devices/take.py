"""Takes: a performance recorded as JSON Lines (DESIGN.md §4), the reader and the writer.

    {"format": "puppet-take", "version": 1, "joints": [...], "units": "deg", ...}   header
    {"t": 0.0, "q": [0.0, 12.5, ...], "raw": [2048, ...]}     a sample ("raw" from a device)
    {"event": "marker", "t": 3.2, "label": "..."}            a marker
    {"event": "swap", "t": 1.25, "set": "mouth", "shape": "open"}   a swap set's new drawing
    {"end": true, "frames": 1234}                            on a clean close

A swap line says that from `t` on the set shows that shape (until the set's next swap line;
before its first, the character's default). A recorder writes each set's shape at the
first sample and then on every change; a reader that does not know swaps skips the lines.

The writer appends one line per sample, written straight to the file descriptor (no stdio
buffer) within FLUSH_INTERVAL s of the sample (all a crash of puppet can lose), and
fdatasync'ed at least every FSYNC_INTERVAL s (all a power cut can lose). It creates its file
exclusively: a take is never overwritten.

The reader (read_take) checks the header and every line, ignores keys it does not know,
and returns the problems it tolerates in Take.warnings (a list of one-line strings, not
Python warnings): a torn last line, a missing end line (a recording that was cut short).
Anything else that is not a take is a TakeError: 'FILE:LINE: reason'. A sample's t is at
most MAX_T (a day). It reads a block at a time (devices.take_lines, devices.take_file); a
long take can be opened without reading it all (devices.take_file.TakeFile): the file is
its own index, its samples in time order."""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from devices.calibration import Calibration
from devices.errors import DeviceConfigError, TakeError

FORMAT, VERSION = "puppet-take", 1
SUFFIX = ".take.jsonl"
FSYNC_INTERVAL = 0.25          # s: the most a power cut may lose
FLUSH_INTERVAL = 0.01          # s: the most a crash of puppet may lose
MAX_RESAMPLED = 10_000_000     # frames a resampled take may have: 2.8 h at 1 kHz
MAX_T = 86_400.0               # s: a sample's time at most (a day; a show is hours)
MAX_JOINTS = 1024              # joints a take may name (an armature has tens)
MAX_PENDING = 256              # samples queued at most, whatever their times
UNITS = {"deg": 1.0, "rad": 180.0 / math.pi}    # to degrees
T_DIGITS, Q_DIGITS = 6, 4       # decimals kept: t to the µs, q to 1e-4° (encoders step 0.09°)


@dataclass(frozen=True, slots=True)
class Marker:
    t: float                   # s since the first sample
    label: str


@dataclass(frozen=True, slots=True)
class SwapEvent:
    t: float                   # s since the first sample: from here on
    set: str                   # the swap set
    shape: str                 # shows this drawing


@dataclass(frozen=True, eq=False)
class Take:
    """A take in memory. `q` in degrees, `joints` order; `raw` the device's channel values
    (nan where a channel gave none) or None for a take that did not come from a device."""
    joints: tuple[str, ...]
    t: np.ndarray                          # (N,) s since the first sample, non-decreasing
    q: np.ndarray                          # (N, J) degrees
    raw: np.ndarray | None = None          # (N, J) float64, nan: no value
    markers: tuple[Marker, ...] = ()
    header: Mapping[str, Any] = field(default_factory=dict)
    calibration: Calibration | None = None  # the armature's, when the take came from one
    path: Path | None = None
    complete: bool = True                  # the end line was there
    warnings: tuple[str, ...] = ()
    swaps: tuple[SwapEvent, ...] = ()      # in time order

    @classmethod
    def from_arrays(cls, joints: Sequence[str], t, q, raw=None, *, markers=(),
                    calibration: Calibration | None = None, swaps=(), **header) -> "Take":
        """A take made in memory (a generated motion, a test); `header` adds header keys."""
        t = np.asarray(t, np.float64).reshape(-1)
        q = np.asarray(q, np.float64).reshape(len(t), len(joints))
        if raw is not None:
            raw = np.asarray(raw, np.float64).reshape(q.shape)
        head = {"format": FORMAT, "version": VERSION, "joints": list(joints), "units": "deg"}
        head.update(header)
        return cls(tuple(joints), t - (t[0] if len(t) else 0.0), q, raw,
                   tuple(Marker(float(mt), str(label)) for mt, label in markers), head, calibration,
                   swaps=tuple(sorted((SwapEvent(float(st), str(a), str(b)) for st, a, b in swaps),
                                      key=lambda e: e.t)))

    @property
    def frames(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def character(self) -> str | None:
        name = self.header.get("character")
        return name if isinstance(name, str) and name else None

    @property
    def rate_hz(self) -> float:
        """The header's rate, else the one measured from the samples (0 with under 2)."""
        rate = self.header.get("rate_hz")
        if _is_finite(rate) and rate > 0:
            return float(rate)
        dt = self.sample_interval
        return 1.0 / dt if dt > 0 else 0.0

    @property
    def sample_interval(self) -> float:
        """The typical time between samples (median), 0 with under 2 samples."""
        if len(self.t) < 2:
            return 0.0
        return float(np.median(np.diff(self.t)))

    @property
    def loop_period(self) -> float:
        """How long one pass lasts when the take loops: the last sample is held for one
        sample interval, so the first sample comes round again one interval after it."""
        return self.duration + self.sample_interval

    def name(self) -> str:
        if self.path is None:
            return "take"
        n = self.path.name
        return n[:-len(SUFFIX)] if n.endswith(SUFFIX) else self.path.stem

    def columns(self, names: Sequence[str]) -> tuple[np.ndarray, list[str]]:
        """q in degrees with one column per name, in that order (e.g. a character's joints):
        0 (the rest pose) for names the take lacks, which come back as the second value."""
        index = {j: i for i, j in enumerate(self.joints)}
        out = np.zeros((len(self.t), len(names)))
        missing = []
        for k, name in enumerate(names):
            if name in index:
                out[:, k] = self.q[:, index[name]]
            else:
                missing.append(name)
        return out, missing

    def resampled_frames(self, fps: float) -> int:
        """How many frames resample(fps) makes (see resampled_frames)."""
        return resampled_frames(self.duration, fps, self.path)

    def resample(self, fps: float, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(times, angles) at `fps` from 0 to the last sample, linearly interpolated
        (`q`: other columns to resample, default the take's own)."""
        q = self.q if q is None else q
        if not len(self.t):
            return np.zeros(0), np.zeros((0, q.shape[1]))
        n = self.resampled_frames(fps)
        times = np.arange(n) / fps
        return times, interpolate(self.t, q, times)


def resampled_frames(duration: float, fps: float, path=None) -> int:
    """How many frames a take of `duration` s resampled at `fps` has; a TakeError, before
    anything is allocated, when that is more than MAX_RESAMPLED (no one means 29 TiB of
    frames)."""
    n = math.floor(duration * fps + 1e-9) + 1 if math.isfinite(duration * fps) else math.inf
    if not 0 < fps < math.inf or n > MAX_RESAMPLED:
        where = f"{path}: " if path is not None else ""
        raise TakeError(f"{where}{duration:g} s at {fps:g} frames a second is "
                        f"{n:g} frames; at most {MAX_RESAMPLED:,} (lower the fps)")
    return int(n)


def interpolate(t: np.ndarray, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Rows of q (sampled at the non-decreasing t) linearly interpolated at `times`,
    held at the ends."""
    if len(t) == 1:
        return np.repeat(q[:1], len(times), axis=0)
    hi = np.clip(np.searchsorted(t, times, side="right"), 1, len(t) - 1)
    lo = hi - 1
    span = t[hi] - t[lo]
    w = np.clip(np.divide(times - t[lo], span, out=np.zeros_like(times), where=span > 0), 0.0, 1.0)
    return q[lo] + (q[hi] - q[lo]) * w[:, None]


# -- the calibration in a header ---------------------------------------------------------

def calibration_tables(calibration: Calibration) -> list[dict]:
    """The calibration as armature-file [[channel]] tables (JSON-able)."""
    tables = []
    for ch in calibration.channels:
        t: dict[str, Any] = {"joint": ch.joint, "rest": ch.rest, "direction": ch.direction}
        if ch.id is not None:
            t["id"] = ch.id
        if ch.units_per_turn is not None:
            t["units_per_turn"] = ch.units_per_turn
        else:
            t["raw_range"], t["angle_range"] = list(ch.raw_range), list(ch.angle_range)
        if ch.limits is not None:
            t["limits"] = list(ch.limits)
        if ch.filter is not None:
            t["filter"] = {"mincutoff": ch.filter.mincutoff, "beta": ch.filter.beta,
                           "dcutoff": ch.filter.dcutoff}
        tables.append(t)
    return tables


def _parse_calibration(tables, where: str) -> Calibration:
    """Checked as an armature file's channels are (devices.armature_file), messages included."""
    from devices.armature_file import parse_armature

    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise TakeError(f"{where}: expected a list of channel tables")
    kind = "dynamixel" if tables and all("id" in t for t in tables) else "serial"
    doc = {"name": "take", "device": {"kind": kind}, "channel": tables}
    try:
        return parse_armature(doc, Path(where)).calibration
    except DeviceConfigError as exc:
        raise TakeError(str(exc)) from None


# -- reading ---------------------------------------------------------------------------

def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_finite(v) -> bool:
    """A number that is a finite float: JSON's 1e400 is inf, and an integer of 400 digits
    is too large for one."""
    return _is_number(v) and (math.isfinite(v) if type(v) is float else abs(v) < _FLOAT_MAX)


def _is_whole(v) -> bool:
    return _is_finite(v) and v == int(v)


def _brief(v) -> str:
    """repr(v) cut to a length that suits a one-line message."""
    text = repr(v)
    return text if len(text) <= 60 else f"{text[:50]}… ({len(text)} characters)"


_FLOAT_MAX = 2 ** 1023   # well inside float range: anything larger is not a count or a time


class _Lines:
    """Builds the one-line errors: 'FILE:LINE: reason'."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, lineno: int, reason: str):
        raise TakeError(f"{self.path}:{lineno}: {reason}")


def _header(obj, where: _Lines) -> tuple[dict, tuple[str, ...], float]:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        where.fail(1, f"not a puppet take (the first line must be its header, "
                      f'{{"format": "{FORMAT}", ...}})')
    version = obj.get("version")
    if not _is_whole(version):
        where.fail(1, f"version: expected a whole number, got {_brief(version)}")
    if version > VERSION:
        where.fail(1, f"take format version {version}: this puppet reads version {VERSION}; "
                      f"update puppet")
    joints = obj.get("joints")
    if (not isinstance(joints, list) or not joints
            or not all(isinstance(j, str) and j.strip() and j.isprintable() for j in joints)):
        where.fail(1, f"joints: expected a list of joint names, got {_brief(joints)}")
    if len(joints) > MAX_JOINTS:
        where.fail(1, f"joints: {len(joints)} of them; a take holds at most {MAX_JOINTS}")
    if len(set(joints)) != len(joints):
        seen: set = set()
        twice = next(j for j in joints if j in seen or seen.add(j))
        where.fail(1, f"joints: {_brief(twice)} is listed twice")
    units = obj.get("units", "deg")
    if not isinstance(units, str) or units not in UNITS:
        where.fail(1, f"units: expected 'deg' or 'rad', got {_brief(units)}")
    return obj, tuple(joints), UNITS[units]


def _values(v, n: int, what: str, lineno: int, where: _Lines, integers: bool = False) -> list:
    if not isinstance(v, list) or len(v) != n:
        where.fail(lineno, f"{what}: expected a list of {n} values (one a joint), got "
                           f"{len(v) if isinstance(v, list) else type(v).__name__}")
    kinds = set(map(type, v))             # one pass in C: this runs once a line
    if not kinds <= _NUMBER_TYPES:
        bad = next(x for x in v if type(x) not in _NUMBER_TYPES)
        where.fail(lineno, f"{what}: expected numbers, got {_brief(bad)}")
    if integers and float in kinds:
        bad = next((x for x in v if type(x) is float and not _is_whole(x)), None)
        if bad is not None:
            where.fail(lineno, f"{what}: expected whole numbers, got {_brief(bad)}")
    return v


_NUMBER_TYPES = {int, float, type(None)}      # not bool, whose type is its own


def read_take(path: str | os.PathLike) -> Take:
    """Read a whole take file; TakeError ('FILE:LINE: reason') when it is not one.
    devices.take_file.TakeFile reads one a block at a time instead."""
    from devices.take_file import TakeFile

    with TakeFile(path) as f:
        return f.whole()


def _swap_event(obj: dict, lineno: int, where: _Lines) -> SwapEvent:
    st, name, shape = obj.get("t"), obj.get("set"), obj.get("shape")
    if not _is_finite(st):
        where.fail(lineno, f"swap t: expected a time in s, got {_brief(st)}")
    for key, v in (("set", name), ("shape", shape)):
        if not isinstance(v, str) or not v:
            where.fail(lineno, f"swap {key}: expected a name, got {_brief(v)}")
    return SwapEvent(float(st), name, shape)


def _hold(q: np.ndarray) -> np.ndarray:
    """Fill gaps (null, nan) with the joint's last value, 0 before its first."""
    bad = ~np.isfinite(q)
    if not bad.any():
        return q
    rows = np.where(~bad, np.arange(len(q))[:, None], 0)
    np.maximum.accumulate(rows, axis=0, out=rows)
    held = q[rows, np.arange(q.shape[1])]
    return np.where(np.isfinite(held), held, 0.0)


# -- writing ---------------------------------------------------------------------------

def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def _numbers(values: list[float], fmt: str) -> str:
    """JSON numbers with `fmt` (one "%.4f" a value, made once per writer); nan and inf
    as null."""
    if math.isfinite(sum(values)):
        return fmt % tuple(values)
    return ", ".join("%.*f" % (Q_DIGITS, v) if math.isfinite(v) else "null" for v in values)


def _ints(values, fmt: str) -> str:
    if None in values:
        return ", ".join("null" if v is None else str(int(v)) for v in values)
    return fmt % tuple(values)


class TakeWriter:
    """TakeWriter(path, joints, calibration=None, header=None) — sample(t, q, raw=None),
    marker(label, t), flush(), close().

    `t` is any clock in seconds (time.monotonic(), Sample.t): the first sample's becomes 0.
    q in degrees, or in any unit times `angle_scale` (the Recorder gives radians and
    180/π). Safe to call from two threads (the device thread's samples, the window's
    markers). Raises TakeError when the file cannot be created or written; after that it
    is closed.

    Lines reach the kernel at most `flush_interval` s (samples' clock) after their sample:
    that is all a crash of puppet can lose. Formatting and writing a few lines at a time,
    rather than one a sample, halves the device thread's cost at 1 kHz (the formatting
    code runs warm; see benchmarks/bench_takes.py); flush_interval=0 writes every line
    as it comes. They reach the disk at least every `fsync_interval` s (a power cut)."""

    def __init__(self, path: str | os.PathLike, joints: Sequence[str], *,
                 calibration: Calibration | None = None, header: Mapping[str, Any] | None = None,
                 flush_interval: float = FLUSH_INTERVAL, fsync_interval: float = FSYNC_INTERVAL,
                 angle_scale: float = 1.0, clock=time.monotonic) -> None:
        self.path = Path(path)
        self.joints = tuple(joints)
        self.frames = 0                     # samples taken (written or about to be)
        self.t0: float | None = None
        self.last_t = 0.0
        self._flush_interval, self._fsync_interval = flush_interval, fsync_interval
        self._scale = float(angle_scale)
        self._clock = clock
        self._lock = threading.Lock()
        self._sync = getattr(os, "fdatasync", os.fsync)
        self._pending: list[tuple[float, list, Sequence | None]] = []
        self._qfmt = ", ".join([f"%.{Q_DIGITS}f"] * len(self.joints))
        self._rawfmt = ", ".join(["%d"] * len(self.joints))
        self._qline = '{"t": %r, "q": [' + self._qfmt + ']}\n'
        self._rawline = '{"t": %r, "q": [' + self._qfmt + '], "raw": [' + self._rawfmt + ']}\n'
        line = self._header_line(calibration, header)
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND | getattr(os, "O_CLOEXEC", 0)
        try:
            self._fd: int | None = os.open(self.path, flags, 0o644)
        except FileExistsError:
            raise TakeError(f"{self.path}: already exists; a take is never overwritten") from None
        except OSError as exc:
            raise TakeError(f"{self.path}: cannot create it: {exc.strerror or exc}") from None
        self._synced_at = clock()
        with self._lock:
            self._write(line.encode("utf-8"))

    def _header_line(self, calibration, header) -> str:
        head: dict[str, Any] = {"format": FORMAT, "version": VERSION, "joints": list(self.joints),
                                "units": "deg", "started_utc": _utc_now()}
        head.update(header or {})
        head.update(format=FORMAT, version=VERSION, joints=list(self.joints), units="deg")
        if calibration is not None:
            if calibration.joints != self.joints:
                raise TakeError(f"{self.path}: the calibration drives {list(calibration.joints)}, "
                                f"not the take's joints {list(self.joints)}")
            head["calibration"] = calibration_tables(calibration)
        try:
            return json.dumps(head, ensure_ascii=False, default=str) + "\n"
        except ValueError as exc:
            raise TakeError(f"{self.path}: header: {exc}") from None

    @property
    def closed(self) -> bool:
        return self._fd is None

    def sample(self, t: float, q: Sequence[float], raw: Sequence[int | None] | None = None) -> bool:
        """Take one sample (q in joints order). False when already closed. This runs at
        device rate: most calls only check the sample and queue it."""
        t = float(t)
        if self.t0 is None:
            self.t0 = t
        rel = round(t - self.t0, T_DIGITS) + 0.0
        q = q.tolist() if isinstance(q, np.ndarray) else list(q)
        n = len(self.joints)
        if len(q) != n or (raw is not None and len(raw) != n):
            raise TakeError(f"{self.path}: a sample of {len(q)} angles and "
                            f"{'no' if raw is None else len(raw)} raw values for {n} joints")
        with self._lock:
            if self._fd is None:
                return False
            pending = self._pending
            pending.append((rel, q, raw))
            self.frames += 1
            self.last_t = rel
            if rel - pending[0][0] >= self._flush_interval or len(pending) >= MAX_PENDING:
                self._flush()
        return True

    def marker(self, label: str, t: float | None = None) -> bool:
        """A marker at `t` (the samples' clock; default now on `clock`), never before the
        first sample, written at once. False when already closed."""
        return self._event({"event": "marker", "label": str(label)}, t)

    def swap(self, name: str, shape: str, t: float | None = None) -> bool:
        """Swap set `name` shows `shape` from `t` on (the samples' clock; default now),
        written at once after the samples before it. False when already closed."""
        return self._event({"event": "swap", "set": str(name), "shape": str(shape)}, t)

    def _event(self, obj: dict, t: float | None) -> bool:
        t = self._clock() if t is None else float(t)
        rel = max(0.0, round(t - self.t0, T_DIGITS)) if self.t0 is not None else 0.0
        obj = {"event": obj["event"], "t": rel, **obj}
        line = json.dumps(obj, ensure_ascii=False)
        with self._lock:
            if self._fd is None:
                return False
            self._flush((line + "\n").encode("utf-8"))
        return True

    def flush(self) -> None:
        """Write what is queued now."""
        with self._lock:
            if self._fd is not None:
                self._flush()

    def close(self) -> None:
        """The end line, synced; the file is complete. Closing twice does nothing."""
        with self._lock:
            if self._fd is None:
                return
            try:
                end = json.dumps({"end": True, "frames": self.frames}).encode() + b"\n"
                self._flush(end, sync=True)
            finally:
                self._close_fd()

    def abandon(self) -> None:
        """Close without the end line (after a write error): what is on disk stays readable."""
        with self._lock:
            self._pending.clear()
            self._close_fd()

    def _close_fd(self) -> None:
        fd, self._fd = self._fd, None
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass

    def _flush(self, after: bytes = b"", sync: bool = False) -> None:
        """The queued samples as lines (then `after`), in one write. Holding the lock."""
        data = "".join([self._line(*p) for p in self._pending]).encode("ascii") + after
        self._pending.clear()
        if data:
            self._write(data, sync)

    def _line(self, rel: float, q: list, raw) -> str:
        if self._scale != 1.0:
            q = [v * self._scale for v in q]
        finite = math.isfinite(sum(q))
        if raw is None:
            if finite:
                return self._qline % (rel, *q)
            return f'{{"t": {rel!r}, "q": [{_numbers(q, self._qfmt)}]}}\n'
        if finite and None not in raw:
            return self._rawline % (rel, *q, *raw)
        return (f'{{"t": {rel!r}, "q": [{_numbers(q, self._qfmt)}], '
                f'"raw": [{_ints(raw, self._rawfmt)}]}}\n')

    def _write(self, data: bytes, sync: bool = False) -> None:
        """To the kernel now (a crash of puppet loses nothing written); to the disk at least
        every fsync_interval s. Holding the lock."""
        try:
            written = os.write(self._fd, data)
            if written < len(data):           # a signal or a nearly full disk: the rest
                view = memoryview(data)[written:]
                while view:
                    view = view[os.write(self._fd, view):]
            now = self._clock()
            if sync or now - self._synced_at >= self._fsync_interval:
                self._sync(self._fd)
                self._synced_at = now
        except OSError as exc:
            self._pending.clear()
            self._close_fd()
            raise TakeError(f"{self.path}: cannot write: {exc.strerror or exc}; "
                            f"recording stopped") from None


def write_take(take: Take, path: str | os.PathLike) -> Path:
    """Write a whole take (made in memory, or read and changed) to a new file."""
    header = {k: v for k, v in take.header.items() if k not in ("calibration",)}
    writer = TakeWriter(path, take.joints, calibration=take.calibration, header=header,
                        flush_interval=math.inf, fsync_interval=math.inf)
    try:
        events = sorted(take.markers + take.swaps, key=lambda m: m.t)
        k = 0
        for i in range(take.frames):
            while k < len(events) and events[k].t < take.t[i]:
                _write_event(writer, events[k])
                k += 1
            raw = None
            if take.raw is not None:
                raw = [None if math.isnan(v) else int(v) for v in take.raw[i].tolist()]
            writer.sample(float(take.t[i]), take.q[i], raw)
        for m in events[k:]:
            _write_event(writer, m)
        writer.close()
    except BaseException:
        writer.abandon()
        raise
    return writer.path


def _write_event(writer: TakeWriter, event) -> None:
    if isinstance(event, SwapEvent):
        writer.swap(event.set, event.shape, event.t)
    else:
        writer.marker(event.label, event.t)
