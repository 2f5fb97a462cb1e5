"""A microcontroller armature over USB serial: potentiometers or magnetic encoders streamed
as text frames (protocol v1, see devices.serial_protocol)."""
from __future__ import annotations

import os
import select
import time
from collections import deque
from typing import TYPE_CHECKING, Any, Sequence

import serial

from devices.errors import DeviceError
from devices.port_source import PortSource, hold_port, port_error, release_port, url_problem
from devices.serial_protocol import LineParser
from devices.source import Sample, Status

if TYPE_CHECKING:
    from devices.opener import Setup
NEWS_KEPT = 64            # messages not yet taken by take_news(); older ones are dropped
COUNT_PATIENCE = 3        # lines of one wrong length in a row before saying so
PENDING_MAX = 4096        # frames parsed but not yet read: beyond this the oldest are dropped
CHUNK_MAX = 65536         # bytes taken from the port per read call


class SerialArmature(PortSource):
    """SerialArmature(port, channels=None, baudrate=115200).

    `port`: a pyserial URL or device path (/dev/ttyACM0, COM3, socket://host:port,
    rfc2217://…, loop://), or an already open pyserial port object.
    `channels`: joint names or a channel count; it fixes the number of values a frame
    must carry. None: the first good frame fixes it (names become "ch0", "ch1", …).
    `info` holds the last few "#" lines the firmware sent (its version, its settings);
    take_news() hands each of them, once, to whoever shows them (the terminal, the HUD),
    with what is wrong with the stream when the board's lines do not fit the file."""

    kind = "serial"
    reopen_errors = (serial.SerialException, OSError, ValueError)

    def __init__(self, port: Any, channels: Sequence[str] | int | None = None,
                 baudrate: int = 115200) -> None:
        super().__init__()
        self.port: Any                      # a pyserial port (untyped); None until opened
        if isinstance(port, str):
            self.url, self.port = port, None
        else:
            self.url, self.port = getattr(port, "name", None) or repr(port), port
        self._owns_port = isinstance(port, str)
        self.baudrate = baudrate
        if isinstance(channels, int):
            channels = tuple(f"ch{i}" for i in range(channels))
        self.channels = tuple(channels) if channels is not None else ()
        self.parser = LineParser(len(self.channels) or None, fresh=True)
        self._pending: deque[tuple[float, tuple[int, ...]]] = deque()
        self._seq = 0
        self._socket_fd: int | None = None
        self.port_label = f"serial port {self.url}"
        self._news: deque[str] = deque(maxlen=NEWS_KEPT)   # filled here, emptied by take_news()
        self._info_taken = 0
        self._count_said: int | None = None
        self._wrong_run = 0                 # lines of the wrong length since the last good one
        self._hold: int | None = None       # the port's lock (devices.port_source.hold_port)

    @property
    def info(self) -> deque[str]:
        return self.parser.info

    def take_news(self) -> list[str]:
        """What the device said since the last call ("firmware: …" lines, a stream that does
        not fit the file), oldest first. Safe to call from another thread than read()'s."""
        out = []
        while self._news:
            out.append(self._news.popleft())
        return out

    def _note_news(self, good_frames: int, wrong_lines: int) -> None:
        """After a chunk: the firmware's new "#" lines, and a wrong line length in words
        once COUNT_PATIENCE lines in a row had it."""
        parser = self.parser
        new = parser.info_total - self._info_taken
        if new:
            for line in list(parser.info)[-min(new, len(parser.info)):]:
                self._news.append(f"firmware: {line}")
            self._info_taken = parser.info_total
        wrong = parser.wrong_count
        self._wrong_run = wrong_lines if good_frames else self._wrong_run + wrong_lines
        if good_frames:
            parser.wrong_count = None
        elif wrong is not None and wrong != self._count_said and self._wrong_run >= COUNT_PATIENCE:
            self._count_said = wrong
            self.last_error = (f"the board sends {wrong} value{'s' if wrong != 1 else ''} a line; "
                               f"the file has {len(self.channels)} channel"
                               f"{'s' if len(self.channels) != 1 else ''}")
            self._news.append(self.last_error)

    # -- opening and losing the port ------------------------------------------------

    @classmethod
    def from_spec(cls, target: str | None, setup: Setup) -> SerialArmature:
        """`serial:URL` (alone: the armature file's port), the file's channels and baud."""
        armature = setup.need_armature(cls.kind)
        return cls(armature.port_or(target), channels=armature.channel_names,
                   baudrate=armature.device.baud)

    @property
    def address(self) -> str:
        return self.url

    def open(self) -> None:
        """Open the port; DeviceError (naming it) when it cannot be opened."""
        problem = url_problem(self.url) if self._owns_port else None
        if problem:
            self.status = Status.CLOSED
            raise DeviceError(f"serial port {self.url}: {problem}")
        try:
            self._connect()
        except (serial.SerialException, OSError, ValueError) as exc:
            self._drop_port()
            self.status = Status.CLOSED
            raise DeviceError(f"serial port {self.url}: cannot open it: {port_error(exc)}") from None
        except (KeyError, TypeError, AttributeError):    # pyserial's word for a malformed URL
            self._drop_port()
            self.status = Status.CLOSED
            raise DeviceError(f"serial port {self.url}: not a port name or a URL pyserial "
                              f"understands (socket://HOST:PORT, loop://, a device path)") from None

    def _connect(self) -> None:
        if self._owns_port:
            if "://" not in self.url:            # a device of this machine: ours alone
                self._hold = hold_port(self.url)
            self.port = serial.serial_for_url(self.url, baudrate=self.baudrate, timeout=0.1)
        elif not self.port.is_open:
            self.port.open()
        try:
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError, AttributeError):
            pass                          # socket:// and friends may not support it; harmless
        self.parser.reset(fresh=True)     # the device may be half way through a line
        self._socket_fd = _socket_fd(self.url, self.port)
        self.status = Status.CONNECTED

    def _drop_port(self) -> None:
        try:
            if self.port is not None:
                self.port.close()
        except (serial.SerialException, OSError):
            pass
        if self._owns_port:
            self.port = None
        release_port(self._hold)
        self._hold = None
        self._socket_fd = None

    def close(self) -> None:
        self._drop_port()
        self._pending.clear()
        self.status = Status.CLOSED

    # -- reading ----------------------------------------------------------------------

    def read(self, timeout: float) -> Sample | None:
        """The oldest frame not yet read, waiting at most `timeout` s for one; None if none came.
        Frames that arrived in one chunk share its arrival time."""
        deadline = time.monotonic() + timeout
        while not self._pending:
            if self.status is Status.CLOSED:
                return None
            if self.status is Status.RECONNECTING and not self._try_reopen(deadline):
                return None
            left = deadline - time.monotonic()
            if not self._pull(max(left, 0.0)) and time.monotonic() >= deadline:
                return None
        t, values = self._pending.popleft()
        sample = Sample(t, self._seq, values)
        self._seq += 1
        self.counters.samples += 1
        return sample

    def _pull(self, wait: float) -> bool:
        """Read what the port has (waiting up to `wait` s for the first byte) and parse it.
        True when at least one frame came out."""
        port, fd = self.port, self._socket_fd
        try:
            if fd is not None:
                data = self._read_socket(fd, wait)
            else:
                if port.timeout != wait:  # setting it reconfigures a real tty: only on change
                    port.timeout = wait
                data = port.read(max(1, min(port.in_waiting, CHUNK_MAX)))
                if data:
                    more = port.in_waiting
                    if more:
                        data += port.read(min(more, CHUNK_MAX))
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            # TypeError/AttributeError: pyserial's handlers on a socket or fd closed under them
            self._lost(exc)
            return False
        if not data:
            return False
        t = time.monotonic()
        before = dict(self.parser.dropped)
        frames = self.parser.feed(data)
        self._count_drops(before)
        if not self.channels and self.parser.channels:
            self.channels = tuple(f"ch{i}" for i in range(self.parser.channels))
        for frame in frames:
            if len(self._pending) >= PENDING_MAX:
                self._pending.popleft()
                self.counters.count("overrun")
            self._pending.append((t, frame))
        self._note_news(len(frames), self.parser.dropped.get("count", 0) - before.get("count", 0))
        return bool(frames)

    def _read_socket(self, fd: int, wait: float) -> bytes:
        """socket://: pyserial's handler reports in_waiting as 0 or 1 and its read(n) waits
        for all n bytes, so reading as for a tty took 2 bytes a call (3,800 frames/s at
        most, and a core's worth of calls for an over-long line). Whatever the socket
        holds, in one recv, as soon as there is anything."""
        if not select.select([fd], [], [], wait)[0]:
            return b""
        data = os.read(fd, CHUNK_MAX)
        if not data:
            raise serial.SerialException("the connection was closed")
        return data

    def _count_drops(self, before: dict[str, int]) -> None:
        for kind, n in self.parser.dropped.items():
            if n != before.get(kind, 0):
                self.counters.count(kind, n - before.get(kind, 0))


def _socket_fd(url: str, port: Any) -> int | None:
    """The socket under a socket:// port, to read from directly (SerialArmature._read_socket)."""
    if not isinstance(url, str) or not url.startswith("socket://"):
        return None
    try:
        fd: int = port.fileno()
        return fd
    except (AttributeError, OSError, ValueError, serial.SerialException):
        return None
