"""The simulated Dynamixel chain on a TCP port of 127.0.0.1, for systems without
pseudo-terminals (Windows): the host opens `socket://127.0.0.1:PORT` as it would a network
bridge to a real chain (ser2net, an ESP32), through pyserial's URL handler.

    with serve_tcp(bus) as url:          # "socket://127.0.0.1:PORT"
        DynamixelArmature(url, ids).open()

One host at a time, as on a serial line: a new connection replaces the old. unplug() closes
the listener and the connection (the host's reads fail, reconnecting is refused); replug()
listens again on the same port. Only sockets are waited on, as select() on Windows allows."""
from __future__ import annotations

import contextlib
import logging
import os
import select
import socket
import threading
import time
from typing import Iterator

from devices.sim.bus import SimDynamixelBus, _precise_timers, _PtyServer

log = logging.getLogger(__name__)
HOST = "127.0.0.1"


@contextlib.contextmanager
def serve_tcp(bus: SimDynamixelBus, port: int = 0) -> Iterator[str]:
    """Serve `bus` on 127.0.0.1:`port` (0: a free one) and yield its pyserial URL."""
    server = _TcpServer(bus, port)
    bus._server = server              # unplug()/replug() act on it
    try:
        server.start()
        yield f"socket://{HOST}:{server.port}"
    finally:
        server.stop()
        bus._server = None


class _TcpServer(_PtyServer):
    """_PtyServer's answering and timing, on sockets: `master` is the listener's fd while
    plugged (-1 unplugged), the host's connection `conn`."""

    def __init__(self, bus: SimDynamixelBus, port: int) -> None:
        super().__init__(bus, link="")
        os.close(self._wake_r)        # the pipe of the pty server: select() on Windows
        os.close(self._wake_w)        # takes sockets only, so the wake-up is a socket pair
        self._wake_in, self._wake_out = socket.socketpair()
        self.port = port
        self.listener: socket.socket | None = None
        self.conn: socket.socket | None = None

    def stop(self) -> None:
        self.request("stop")
        self._thread.join()
        self._wake_in.close()
        self._wake_out.close()

    def request(self, what: str) -> None:
        done = threading.Event()
        self._asks.append((what, done))
        if self._thread.is_alive():
            self._wake_out.send(b"!")
            if done.wait(5.0):
                return
        self._serve_asks()

    def _plug(self) -> None:
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if self.port:                 # replug on the same port the host knows
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind((HOST, self.port))
        listener.listen(1)
        self.port = listener.getsockname()[1]
        self.listener, self.master = listener, listener.fileno()
        self.bus.reset_line()
        self._pending.clear()

    def _unplug(self) -> None:
        self._drop_conn()
        if self.listener is not None:
            self.listener.close()
        self.listener, self.master = None, -1
        self._pending.clear()

    def _drop_conn(self) -> None:
        if self.conn is not None:
            with contextlib.suppress(OSError):
                self.conn.close()
        self.conn = None

    def _line_baud(self) -> int | None:
        return self.bus.baud          # a socket has no line settings: the bus's own, or all hear

    def _run(self) -> None:
        if self.bus.timing:
            _precise_timers()
        while self._running:
            if self._pending:
                # the host waits for this answer and writes nothing meanwhile: sleep to it
                # (select()'s timeout is coarse on Windows; time.sleep is not, Python >= 3.11)
                # Sent once slept, not when the clock agrees: time.monotonic() ticks 15.6 ms
                # on Windows before Python 3.13, and waiting for its tick would be that late
                wait = self._pending[0][0] - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                self._send(self._pending.popleft()[1])
                continue
            watch = [self._wake_in] + [s for s in (self.listener, self.conn) if s is not None]
            ready, _, _ = select.select(watch, [], [])
            woke = time.monotonic()           # when the request was in (see _PtyServer)
            try:
                if self._wake_in in ready:
                    self._wake_in.recv(64)
                    self._serve_asks()
                if self.listener is not None and self.listener in ready:
                    self._accept(self.listener)
                if self.conn is not None and self.conn in ready:
                    self._receive(woke)
            except Exception:         # a bad follow() function, say: keep serving
                log.exception("simulated bus: error while answering")

    def _accept(self, listener: socket.socket) -> None:
        conn, _ = listener.accept()
        self._drop_conn()
        # each answer goes out as it is due, not held for the host's ACK (Nagle)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.conn = conn
        self.bus.reset_line()
        self._pending.clear()

    def _receive(self, now: float) -> None:
        conn = self.conn
        if conn is None:
            return
        try:
            data = conn.recv(4096)
        except OSError:
            data = b""
        if not data:                  # the host closed the port
            self._drop_conn()
            self._pending.clear()
            return
        self._answer(data, now)

    def _send(self, data: bytes) -> None:
        if data and self.conn is not None:
            try:
                self.conn.sendall(data)
            except OSError:           # the host went away: like bytes lost on the line
                self._drop_conn()
