"""A take sent as a serial armature would send it: serial protocol v1 frames, one a sample,
paced by the take's own times — down a pyserial port (replay_to_serial) or on a
pseudo-terminal that stands in for the board's USB port (TakePty, serve_take_pty)."""
from __future__ import annotations

import contextlib
import os
import select
import shutil
import tempfile
import threading
import time
from typing import Any, Iterator, Sequence

import numpy as np

from devices.calibration import Calibration
from devices.serial_protocol import encode_frame
from devices.sim.take_raw import load_take, raw_stream
from devices.swap_channels import SwapChannel
from takes.errors import TakeError
from takes.format import Take
from takes.swap_track import SwapTrack


def pace(times: np.ndarray, speed: float, loop: bool, period: float,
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


def frame_lines(take: Take, calibration: Calibration | None, checksum: bool,
                swap_channels: Sequence[SwapChannel] = ()) -> list[bytes]:
    """One frame a sample; `swap_channels` (an armature's, devices.swap_channels) get their
    values in their places on the line: a value choosing the shape the take's swap lines
    show at that sample (before any, the channel's first)."""
    raw, _, _ = raw_stream(take, calibration)
    rows = raw.tolist()
    if swap_channels:
        states = SwapTrack(take.swaps).at_times(take.t)
        for row, state in zip(rows, states):
            for c in sorted(swap_channels, key=lambda c: c.position):
                row.insert(c.position, c.value_of(state.get(c.swap, c.shapes[0])) or 0)
    return [encode_frame(row, checksum) for row in rows]


def replay_to_serial(take: Take | str | os.PathLike[str], port: Any, realtime: bool = True, *,
                     speed: float = 1.0, loop: bool = False,
                     calibration: Calibration | None = None, checksum: bool = True,
                     stop: threading.Event | None = None) -> int:
    """Write the take to a pyserial port (an open port object, or a URL/path to open) as
    serial protocol v1 frames, one a sample: its raw values, or those the calibration's
    inverse gives for its angles. `realtime`: at the take's pace (÷ speed); else as fast
    as the port takes them. Returns the frames written. `stop` ends it early."""
    import serial

    take = load_take(take)
    lines = frame_lines(take, calibration, checksum)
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
        for i in pace(take.t, speed, loop, take.loop_period, stop):
            port.write(lines[i])
            written += 1
        return written
    finally:
        if owned:
            port.close()


class TakeLine:
    """What sends a take down a line in a thread of its own: started once (start()), and
    stopped with its line closed (stop()); `done` is set when the take has been sent."""

    done: threading.Event
    _stop: threading.Event
    _thread: threading.Thread

    def start(self) -> None:
        if not self._thread.is_alive() and not self.done.is_set():
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self._close()

    def _close(self) -> None:
        raise NotImplementedError


class TakePty(TakeLine):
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
        import tty  # POSIX: ptys are (follow_take needs neither)
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        os.symlink(os.ttyname(self.slave), link)
        self._thread = threading.Thread(target=self._run, name="puppet-take-pty", daemon=True)

    def _close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(self.path)

    def _run(self) -> None:
        try:
            if self._realtime:
                indices = pace(self._times, self._speed, self._loop, self._period, self._stop)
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
def serve_take_pty(take: Take | str | os.PathLike[str], realtime: bool = True, *, speed: float = 1.0,
                   loop: bool = False, calibration: Calibration | None = None,
                   checksum: bool = True, link: str | None = None,
                   start: bool = True, swap_channels: Sequence[SwapChannel] = ()
                   ) -> Iterator[TakePty]:
    """A virtual serial armature playing the take on a pty, for as long as the block runs
    (its swap lines as the values of `swap_channels`, a button's or a trigger's)."""
    take = load_take(take)
    lines = frame_lines(take, calibration, checksum, swap_channels)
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
