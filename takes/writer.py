"""Writing a take: TakeWriter appends one line a sample, written straight to the file
descriptor (no stdio buffer) within FLUSH_INTERVAL s of the sample (all a crash of puppet
can lose), and fdatasync'ed at least every FSYNC_INTERVAL s (all a power cut can lose). It
creates its file exclusively: a take is never overwritten. write_take writes a whole Take
(the format: takes.format)."""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from devices.calibration import Calibration
from devices.channel_table import channel_tables
from takes.errors import TakeError
from takes.format import FORMAT, VERSION, Marker, SwapEvent, Take

FSYNC_INTERVAL = 0.25          # s: the most a power cut may lose
FLUSH_INTERVAL = 0.01          # s: the most a crash of puppet may lose
MAX_PENDING = 256              # samples queued at most, whatever their times
T_DIGITS, Q_DIGITS = 6, 4       # decimals kept: t to the µs, q to 1e-4° (encoders step 0.09°)


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def _numbers(values: list[float], fmt: str) -> str:
    """JSON numbers with `fmt` (one "%.4f" a value, made once per writer); nan and inf
    as null."""
    if math.isfinite(sum(values)):
        return fmt % tuple(values)
    return ", ".join("%.*f" % (Q_DIGITS, v) if math.isfinite(v) else "null" for v in values)


def _ints(values: Sequence[float | None], fmt: str) -> str:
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

    def __init__(self, path: str | os.PathLike[str], joints: Sequence[str], *,
                 calibration: Calibration | None = None, header: Mapping[str, Any] | None = None,
                 flush_interval: float = FLUSH_INTERVAL, fsync_interval: float = FSYNC_INTERVAL,
                 angle_scale: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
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
        self._pending: list[tuple[float, list[float], Sequence[float | None] | None]] = []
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

    def _header_line(self, calibration: Calibration | None,
                     header: Mapping[str, Any] | None) -> str:
        head: dict[str, Any] = {"format": FORMAT, "version": VERSION, "joints": list(self.joints),
                                "units": "deg", "started_utc": _utc_now()}
        head.update(header or {})
        head.update(format=FORMAT, version=VERSION, joints=list(self.joints), units="deg")
        if calibration is not None:
            if calibration.joints != self.joints:
                raise TakeError(f"{self.path}: the calibration drives {list(calibration.joints)}, "
                                f"not the take's joints {list(self.joints)}")
            head["calibration"] = channel_tables(calibration)
        try:
            return json.dumps(head, ensure_ascii=False, default=str) + "\n"
        except ValueError as exc:
            raise TakeError(f"{self.path}: header: {exc}") from None

    @property
    def closed(self) -> bool:
        return self._fd is None

    def sample(self, t: float, q: Sequence[float] | np.ndarray,
               raw: Sequence[float | None] | None = None) -> bool:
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

    def _event(self, obj: dict[str, Any], t: float | None) -> bool:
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

    def _line(self, rel: float, q: list[float], raw: Sequence[float | None] | None) -> str:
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
        fd = self._fd
        assert fd is not None, "written only while open"
        try:
            written = os.write(fd, data)
            if written < len(data):           # a signal or a nearly full disk: the rest
                view = memoryview(data)[written:]
                while view:
                    view = view[os.write(fd, view):]
            now = self._clock()
            if sync or now - self._synced_at >= self._fsync_interval:
                self._sync(fd)
                self._synced_at = now
        except OSError as exc:
            self._pending.clear()
            self._close_fd()
            raise TakeError(f"{self.path}: cannot write: {exc.strerror or exc}; "
                            f"recording stopped") from None


def write_take(take: Take, path: str | os.PathLike[str]) -> Path:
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


def _write_event(writer: TakeWriter, event: Marker | SwapEvent) -> None:
    if isinstance(event, SwapEvent):
        writer.swap(event.set, event.shape, event.t)
    else:
        writer.marker(event.label, event.t)
