"""The simulated serial armature: a take sent as serial protocol v1 frames, one a sample,
as a microcontroller board would stream them.

    with serve_take(take, calibration=cal, loop=True) as board:
        SerialArmature(board.path, channels=cal.joints)     # as it would open /dev/ttyACM0

On a pseudo-terminal where the system has them (Linux, macOS: devices.sim.take_pty.TakePty,
board.path is the pty's path); elsewhere (Windows) on a TCP port of 127.0.0.1, board.path
is then `socket://127.0.0.1:PORT`, which SerialArmature opens as it would a board behind a
network bridge. Both have one interface: `path`, start(), stop(), `done`, `frames`.

Over TCP, as on a real line: one host at a time (a new connection replaces the old), the
stream begins when the first host connects, and what a realtime stream sends while nobody
is connected is lost, as a board's bytes are with its cable out."""
from __future__ import annotations

import contextlib
import os
import select
import socket
import threading
from typing import Iterator, Sequence

import numpy as np

from devices.calibration import Calibration
from devices.sim.take_pty import TakeLine, TakePty, frame_lines, pace, serve_take_pty
from devices.sim.take_raw import load_take
from devices.swap_channels import SwapChannel
from takes.format import Take

HOST = "127.0.0.1"
POLL = 0.05                   # s: how often a waiting sender looks at stop() and new hosts


def has_ptys() -> bool:
    """Pseudo-terminals: POSIX (Linux, macOS); not Windows."""
    try:
        import termios  # noqa: F401
        import tty  # noqa: F401
    except ImportError:
        return False
    return hasattr(os, "openpty")


@contextlib.contextmanager
def serve_take(take: Take | str | os.PathLike[str], realtime: bool = True, *, speed: float = 1.0,
               loop: bool = False, calibration: Calibration | None = None,
               checksum: bool = True, transport: str = "auto",
               start: bool = True, swap_channels: Sequence[SwapChannel] = ()
               ) -> Iterator[TakePty | TakeTcp]:
    """A virtual serial armature playing the take for as long as the block runs.
    transport: "pty", "tcp", or "auto" (a pty where the system has them). `swap_channels`:
    an armature file's buttons and triggers, sent as the take's swap lines say."""
    if transport not in ("auto", "pty", "tcp"):
        raise ValueError(f"transport {transport!r}: expected auto, pty or tcp")
    if transport == "pty" or (transport == "auto" and has_ptys()):
        with serve_take_pty(take, realtime, speed=speed, loop=loop, calibration=calibration,
                            checksum=checksum, start=start, swap_channels=swap_channels) as pty:
            yield pty
        return
    take = load_take(take)
    board = TakeTcp(frame_lines(take, calibration, checksum, swap_channels), take.t, realtime, speed,
                    loop, take.loop_period)
    try:
        if start:
            board.start()
        yield board
    finally:
        board.stop()


class TakeTcp(TakeLine):                  # a TakePty's life; only the line differs
    """The take's frames on 127.0.0.1:`port` (0: a free one); `path` is its pyserial URL."""

    def __init__(self, lines: list[bytes], times: np.ndarray, realtime: bool, speed: float,
                 loop: bool, period: float, port: int = 0) -> None:
        self.frames = 0
        self.done = threading.Event()
        self._lines, self._times = lines, times
        self._realtime, self._speed, self._loop, self._period = realtime, speed, loop, period
        self._stop = threading.Event()
        self._listener = socket.create_server((HOST, port))
        self._listener.setblocking(False)
        self.path = f"socket://{HOST}:{self._listener.getsockname()[1]}"
        self._conn: socket.socket | None = None
        self._thread = threading.Thread(target=self._run, name="puppet-take-tcp", daemon=True)

    def _close(self) -> None:
        self._drop()
        self._listener.close()

    def _run(self) -> None:
        try:
            while self._conn is None:             # the stream begins with its first host
                if self._stop.is_set():
                    return
                self._accept(POLL)
            if self._realtime:
                indices = pace(self._times, self._speed, self._loop, self._period, self._stop)
            else:
                indices = iter(range(len(self._lines)))
            for i in indices:
                self._accept(0.0)
                if self._conn is None and not self._realtime:
                    while self._conn is None and not self._stop.is_set():
                        self._accept(POLL)        # as fast as taken: wait for the host back
                if self._stop.is_set():
                    return
                if self._conn is not None and self._send(self._lines[i]):
                    self.frames += 1
        finally:
            self.done.set()

    def _accept(self, wait: float) -> None:
        """Take a new host if one is connecting (waiting up to `wait` s): it replaces the old."""
        ready, _, _ = select.select([self._listener], [], [], wait)
        if not ready:
            return
        try:
            conn, _ = self._listener.accept()
        except OSError:
            return
        self._drop()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)   # each frame as it is due
        conn.settimeout(POLL)
        self._conn = conn

    def _send(self, data: bytes) -> bool:
        """All of data, waiting while the host reads nothing; False if it went away or on stop."""
        view = memoryview(data)
        while view:
            if self._stop.is_set() or self._conn is None:
                return False
            try:
                view = view[self._conn.send(view):]
            except socket.timeout:
                continue
            except OSError:                        # the host closed its port
                self._drop()
                return False
        return True

    def _drop(self) -> None:
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.close()
        self._conn = None
