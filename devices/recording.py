"""Recording a show and playing takes back: the Recorder the reader thread feeds, a Source
that replays a take, and replays of a take as a device would send it (serial protocol v1
frames on a port, or the positions of a simulated Dynamixel chain).

Recording (in the device thread, at device rate):

    recorder = Recorder.for_reader(next_take_path("takes"), reader, {"character": "kid"})
    reader.on_sample = recorder.on_sample        # every sample, as the device sent it
    recorder.marker("jump")                      # from any thread
                                                 # reader.swaps' changes become swap lines
    recorder.close()                             # the end line; recorder.error says if it failed

Playing back, through the same reader as a device:

    source = ReplaySource("takes/take-0001.take.jsonl", speed=1.0, loop=False)
    reader = Reader(source, source.calibration)  # the angles come out as they were recorded
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import select
import shutil
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

from devices.calibration import Calibration, ChannelCalibration
from devices.errors import TakeError
from devices.serial_protocol import encode_frame
from devices.source import Sample, Source, Status
from devices.swap_track import SwapTrack
from devices.take import FLUSH_INTERVAL, SUFFIX, Take, TakeWriter, read_take
from devices.take_feed import feed_of, has_raw_values, open_take, sample_interval
from devices.take_file import TakeFile

log = logging.getLogger(__name__)

DEG = 180.0 / math.pi


# -- recording -------------------------------------------------------------------------

def next_take_path(folder: str | os.PathLike, prefix: str = "take") -> Path:
    """folder/take-0001.take.jsonl, numbered one past the highest there (the folder is made
    when missing). The writer creates it exclusively, so a take is never overwritten."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TakeError(f"{folder}: cannot make the takes folder: {exc.strerror or exc}") from None
    pattern = re.compile(rf"{re.escape(prefix)}-(\d+){re.escape(SUFFIX)}$")
    numbers = [int(m.group(1)) for p in folder.iterdir() if (m := pattern.match(p.name))]
    return folder / f"{prefix}-{max(numbers, default=0) + 1:04d}{SUFFIX}"


def _device_info(source: Source) -> dict[str, Any]:
    kind = {"DynamixelArmature": "dynamixel", "SerialArmature": "serial",
            "ReplaySource": "replay", "OscSource": "osc"}.get(type(source).__name__, type(source).__name__)
    info: dict[str, Any] = {"kind": kind}
    port = getattr(source, "port_name", None) or getattr(source, "url", None)
    if isinstance(port, str):
        info["port"] = port
    if isinstance(source, ReplaySource) and source.take.path is not None:
        info["take"] = str(source.take.path)
    return info


class Recorder:
    """Recorder(path, joints, header_extra=None, calibration=None, raw=None).

    on_sample(sample, angles) is the devices.reader.Reader callback (angles in radians,
    joints order): one line a sample, in the device thread. marker(label) from any thread.
    close() writes the end line. A write failure (full disk, a vanished drive) never raises:
    it stops the recording, logs it once and sets `error` (one line); the show goes on.

    `calibration`: the armature's, stored in the header so the take can be turned back
    into the wire stream. `raw`: keep each sample's raw channel values (default: when a
    calibration is given). `flush_interval`: lines reach the file at most this long after
    their sample (see devices.take.TakeWriter). `swaps`: a SwapBoard whose states are
    written as swap lines — every set's at the first sample, then each change at the
    sample that first sees it. Creating the file raises TakeError (it exists, no
    permission)."""

    def __init__(self, path: str | os.PathLike, joints: Sequence[str],
                 header_extra: Mapping[str, Any] | None = None, *,
                 calibration: Calibration | None = None, raw: bool | None = None,
                 flush_interval: float = FLUSH_INTERVAL, swaps=None) -> None:
        self.path = Path(path)
        self.raw = calibration is not None if raw is None else raw
        self.error: str | None = None
        self._frames_at_stop, self._duration_at_stop = 0, 0.0    # kept when a failure stops it
        self._writer: TakeWriter | None = TakeWriter(path, joints, calibration=calibration,
                                                     header=header_extra, angle_scale=DEG,
                                                     flush_interval=flush_interval)
        self.joints = self._writer.joints
        self.swaps = swaps
        self._swaps_written: Mapping[str, str] = {}
        self.audio = None            # a devices.take_audio.TakeAudio: t = 0 is told it
        self._audio_told = False

    @classmethod
    def for_reader(cls, path: str | os.PathLike, reader,
                   header_extra: Mapping[str, Any] | None = None) -> "Recorder":
        """A recorder for what `reader` reads: its joints, its calibration and raw values
        when the source is a device (not when it replays a take without them), and the
        device in the header."""
        source = reader.source
        raw = not isinstance(source, ReplaySource) or source.uses_raw
        header = {"device": _device_info(source)}
        header.update(header_extra or {})
        return cls(path, reader.joints, header, calibration=reader.calibration if raw else None,
                   raw=raw, swaps=getattr(reader, "swaps", None))

    @property
    def recording(self) -> bool:
        return self._writer is not None and not self._writer.closed

    @property
    def frames(self) -> int:
        w = self._writer
        return w.frames if w is not None else self._frames_at_stop

    @property
    def duration(self) -> float:
        """Seconds recorded so far (the last sample's t)."""
        w = self._writer
        return w.last_t if w is not None else self._duration_at_stop

    def on_sample(self, sample: Sample, angles) -> None:
        w = self._writer
        if w is None:
            return
        try:
            if self.swaps is not None and self.swaps.state is not self._swaps_written:
                self._write_swaps(w, sample.t)
            w.sample(sample.t, angles, sample.values if self.raw else None)   # radians
            if not self._audio_told and self.audio is not None:
                self._audio_told = True
                self.audio.start_at(w.t0)
        except Exception as exc:      # the device thread must go on whatever happens here
            self._fail(w, exc)

    def _write_swaps(self, w: TakeWriter, t: float) -> None:
        state, old = self.swaps.state, self._swaps_written
        for name, shape in state.items():
            if old.get(name) != shape:
                w.swap(name, shape, t)
        self._swaps_written = state

    def marker(self, label: str) -> None:
        w = self._writer
        if w is None:
            return
        try:
            w.marker(label)
        except Exception as exc:
            self._fail(w, exc)

    def close(self) -> Path:
        """The end line; the take is complete. Returns its path. Never raises."""
        w = self._writer
        if w is not None:
            try:
                w.close()
            except Exception as exc:
                self._fail(w, exc)
        if self.audio is not None:
            self.audio.close()
        return self.path

    def _fail(self, writer: TakeWriter, exc: BaseException) -> None:
        if self._writer is not writer:       # another thread got here first
            return
        self._frames_at_stop, self._duration_at_stop = writer.frames, writer.last_t
        self._writer = None
        writer.abandon()
        self.error = str(exc) if isinstance(exc, TakeError) else \
            f"{self.path}: recording stopped: {type(exc).__name__}: {exc}"
        log.error("%s", self.error)


# -- playing back ----------------------------------------------------------------------

def identity_calibration(joints: Sequence[str]) -> Calibration:
    """Channels whose raw value is the angle in degrees: what a ReplaySource of a take
    without raw values feeds the reader."""
    return Calibration(tuple(ChannelCalibration(joint=j, rest=0.0, raw_range=(0.0, 1.0),
                                                angle_range=(0.0, 1.0)) for j in joints))


def _load(take: Take | str | os.PathLike) -> Take:
    take = take if isinstance(take, Take) else read_take(take)
    if take.frames == 0:
        raise TakeError(f"{take.path or 'take'}: has no samples")
    return take


def _load_to_play(take) -> Take | TakeFile:
    if not isinstance(take, (Take, TakeFile)):
        take = open_take(take)
    if take.empty if isinstance(take, TakeFile) else take.frames == 0:
        raise TakeError(f"{take.path or 'take'}: has no samples")
    return take


class ReplaySource(Source):
    """ReplaySource(take, speed=1.0, loop=False, values="auto") — a Source that plays a take
    (a Take, a devices.take_file.TakeFile, or a path: a long take file is read as it plays,
    see devices.take_feed.open_take) paced by its own timestamps.

    A sample's `t` is the monotonic time it was due (so its spacing is the take's divided
    by `speed`), its values the take's raw values when it has them and a calibration
    ("auto" or "raw"), else its angles in degrees ("angles"): `calibration` is the one
    that turns them into the recorded angles, so Reader(source, source.calibration) works.
    seek(t), pause(), resume() and `speed` may be used from any thread while it plays.
    Without loop it stops at the end (`ended`); with loop the last sample is held one
    sample interval and the take starts again. A line of a take file that is not a take's,
    met while playing, ends the pass there: `error` and take_news() say which."""

    def __init__(self, take: Take | TakeFile | str | os.PathLike, speed: float = 1.0,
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
        self._block = self._feed.first()          # one block of the take as Python values
        if self._block is None:
            raise TakeError(f"{self.take.path or 'take'}: has no samples")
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

    def _read(self, step):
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


# -- the take as a device would send it ----------------------------------------------

def angles_to_raw(calibration: Calibration, q_deg: np.ndarray) -> np.ndarray:
    """Degrees (N, channels) -> the raw values a device would report (encoders wrapped
    into one turn): Calibration.to_raw for a whole take at once."""
    chans = calibration.channels
    rest = np.array([c.rest for c in chans])
    scale = np.array([c.radians_per_unit for c in chans])
    turn = np.array([c.units_per_turn or 0.0 for c in chans])
    raw = np.rint(rest + np.radians(q_deg) / scale)
    return np.where(turn > 0, np.mod(raw, np.where(turn > 0, turn, 1.0)), raw).astype(np.int64)


def raw_stream(take: Take, calibration: Calibration | None = None
               ) -> tuple[np.ndarray, Calibration, list[str]]:
    """(raw values (N, channels) int, the calibration whose channels they are, the
    calibration's joints the take lacks (sent at rest)).

    The take's own raw values when it has them and no other calibration is asked for;
    else computed from its angles through the calibration's inverse (`calibration`, or
    the take's). Gaps in the raw values are filled from the angles."""
    cal = calibration or take.calibration
    if cal is None:
        raise TakeError(f"{take.path or 'take'}: has no raw values and no calibration to make "
                        f"them from; give the armature file")
    q, missing = take.columns(cal.joints)
    raw = angles_to_raw(cal, q)
    if take.raw is not None and cal.joints == take.joints:
        raw = np.where(np.isnan(take.raw), raw, take.raw).astype(np.int64)
    return raw, cal, missing


def _pace(times: np.ndarray, speed: float, loop: bool, period: float,
          stop: threading.Event) -> Iterator[int]:
    """Indices of `times` as each comes due (from now), until the end or `stop`."""
    start = time.monotonic()
    while True:
        for i, t in enumerate(times.tolist()):
            delay = start + t / speed - time.monotonic()
            if delay > 0 and stop.wait(delay):
                return
            if stop.is_set():
                return
            yield i
        if not loop:
            return
        start += period / speed


def _frame_lines(take: Take, calibration: Calibration | None, checksum: bool,
                 swap_channels=()) -> list[bytes]:
    """One frame a sample; `swap_channels` (an armature's, devices.swap_channels) get their
    values in their places on the line: a value choosing the shape the take's swap lines
    show at that sample (before any, the channel's first)."""
    raw, _, _ = raw_stream(take, calibration)
    rows = raw.tolist()
    if swap_channels:
        from devices.swap_track import SwapTrack

        states = SwapTrack(take.swaps).at_times(take.t)
        for row, state in zip(rows, states):
            for c in sorted(swap_channels, key=lambda c: c.position):
                row.insert(c.position, c.value_of(state.get(c.swap, c.shapes[0])) or 0)
    return [encode_frame(row, checksum) for row in rows]


def replay_to_serial(take: Take | str | os.PathLike, port, realtime: bool = True, *,
                     speed: float = 1.0, loop: bool = False,
                     calibration: Calibration | None = None, checksum: bool = True,
                     stop: threading.Event | None = None) -> int:
    """Write the take to a pyserial port (an open port object, or a URL/path to open) as
    serial protocol v1 frames, one a sample: its raw values, or those the calibration's
    inverse gives for its angles. `realtime`: at the take's pace (÷ speed); else as fast
    as the port takes them. Returns the frames written. `stop` ends it early."""
    import serial

    take = _load(take)
    lines = _frame_lines(take, calibration, checksum)
    stop = stop or threading.Event()
    owned = isinstance(port, (str, os.PathLike))
    if owned:
        try:
            port = serial.serial_for_url(os.fspath(port), baudrate=115200)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise TakeError(f"serial port {port}: cannot open it: {exc}") from None
    try:
        port.write(f"#puppet replay of {take.name()}: {take.frames} frames\r\n".encode())
        if not realtime:
            for k in range(0, len(lines), 256):
                if stop.is_set():
                    return k
                port.write(b"".join(lines[k:k + 256]))
            port.flush()
            return len(lines)
        written = 0
        for i in _pace(take.t, speed, loop, take.loop_period, stop):
            port.write(lines[i])
            written += 1
        return written
    finally:
        if owned:
            port.close()


class TakePty:
    """A pseudo-terminal that sends a take as a serial armature would: `path` is the
    port to open (SerialArmature, `puppet live --port PATH`). start() begins sending
    (so a test can open the port first: opening drops what is waiting); `done` is set
    when the take has been sent; `frames` counts the frames sent."""

    def __init__(self, lines: list[bytes], times: np.ndarray, realtime: bool, speed: float,
                 loop: bool, period: float, link: str) -> None:
        self.path = link
        self.frames = 0
        self.done = threading.Event()
        self._lines, self._times = lines, times
        self._realtime, self._speed, self._loop, self._period = realtime, speed, loop, period
        self._stop = threading.Event()
        import tty                        # POSIX: ptys are (follow_take needs neither)
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        os.symlink(os.ttyname(self.slave), link)
        self._thread = threading.Thread(target=self._run, name="puppet-take-pty", daemon=True)

    def start(self) -> None:
        if not self._thread.is_alive() and not self.done.is_set():
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self._close()

    def _close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(self.path)

    def _run(self) -> None:
        try:
            if self._realtime:
                indices = _pace(self._times, self._speed, self._loop, self._period, self._stop)
            else:
                indices = iter(range(len(self._lines)))
            for i in indices:
                if not self._send(self._lines[i]):
                    return
                self.frames += 1
        finally:
            self.done.set()

    def _send(self, data: bytes) -> bool:
        """All of data, waiting while the pty is full (nobody reading); False on stop."""
        view = memoryview(data)
        while view:
            if self._stop.is_set():
                return False
            try:
                view = view[os.write(self.master, view):]
            except BlockingIOError:
                select.select([], [self.master], [], 0.05)
            except OSError:
                return False
        return True


@contextlib.contextmanager
def serve_take_pty(take: Take | str | os.PathLike, realtime: bool = True, *, speed: float = 1.0,
                   loop: bool = False, calibration: Calibration | None = None,
                   checksum: bool = True, link: str | None = None,
                   start: bool = True, swap_channels=()) -> Iterator[TakePty]:
    """A virtual serial armature playing the take on a pty, for as long as the block runs
    (its swap lines as the values of `swap_channels`, a button's or a trigger's)."""
    take = _load(take)
    lines = _frame_lines(take, calibration, checksum, swap_channels)
    tmpdir = None
    if link is None:
        tmpdir = tempfile.mkdtemp(prefix="puppet-take-")
        link = os.path.join(tmpdir, "ttyTAKE0")
    pty = TakePty(lines, take.t, realtime, speed, loop, take.loop_period, link)
    try:
        if start:
            pty.start()
        yield pty
    finally:
        pty.stop()
        if tmpdir:
            shutil.rmtree(tmpdir, ignore_errors=True)


def take_positions(take: Take | str | os.PathLike, calibration: Calibration | None = None, *,
                   speed: float = 1.0, loop: bool = False) -> Callable[[float], dict[int, int]]:
    """fn(t) -> {servo id: ticks}: the take as the positions of a Dynamixel chain, t in s
    from the start (for devices.simbus.SimDynamixelBus.follow). Each position is the
    sample's at or before t (held: the servos report exactly the recorded ticks)."""
    take = _load(take)
    raw, cal, _ = raw_stream(take, calibration)
    ids = [c.id for c in cal.channels]
    if any(i is None for i in ids):
        raise TakeError(f"{take.path or 'take'}: its calibration has no Dynamixel ids; "
                        f"give the armature file")
    rows = [dict(zip(ids, row)) for row in raw.tolist()]
    times, period = take.t, take.loop_period

    def positions(t: float) -> dict[int, int]:
        tt = t * speed
        if loop and period > 0:
            tt %= period
        return rows[max(int(np.searchsorted(times, tt, side="right")) - 1, 0)]

    return positions


def swap_positions(take: Take | str | os.PathLike, swap_channels, *, speed: float = 1.0,
                   loop: bool = False) -> Callable[[float], dict[int, int]]:
    """fn(t) -> {servo id: ticks} for the servos of swap channels (devices.swap_channels;
    a jaw): each at a value that chooses the shape the take's swap lines show at t (none
    before a set's first line)."""
    from devices.swap_track import SwapTrack

    take = _load(take)
    track, period = SwapTrack(take.swaps), take.loop_period
    channels = [c for c in swap_channels if c.id is not None]

    def positions(t: float) -> dict[int, int]:
        tt = t * speed
        if loop and period > 0:
            tt %= period
        state = track.at(tt)
        out = {}
        for c in channels:
            value = c.value_of(state[c.swap]) if c.swap in state else None
            if value is not None:
                out[c.id] = value
        return out

    return positions


def follow_take(bus, take: Take | str | os.PathLike, calibration: Calibration | None = None,
                swap_channels=(), **options) -> None:
    """Let a SimDynamixelBus play the take from now (see take_positions), its swap lines
    too on the servos of `swap_channels` (swap_positions)."""
    joints = take_positions(take, calibration, **options)
    if not swap_channels:
        bus.follow(joints)
        return
    swaps = swap_positions(take, swap_channels, **options)
    bus.follow(lambda t: {**joints(t), **swaps(t)})
