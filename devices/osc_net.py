"""UDP and OSC plumbing shared by everything in puppet that listens for OSC: binding a port
(127.0.0.1 unless the user names another address), and turning one datagram into its
messages with python-osc's parser, a bad packet being an error to count, never an exception
that ends the show."""
from __future__ import annotations

import errno
import select
import socket
from typing import Iterator, TypeGuard

from pythonosc.osc_message import OscMessage
from pythonosc.osc_packet import OscPacket

from devices.errors import DeviceError

LOOPBACK = "127.0.0.1"
MAX_DATAGRAM = 65536           # the largest UDP payload (65,507 on IPv4) fits whole


def parse_endpoint(text: str, default_host: str | None = LOOPBACK,
                   default_port: int | None = None) -> tuple[str, int]:
    """'HOST:PORT', 'PORT' (default_host) or 'HOST' (default_port) -> (host, port);
    ValueError with the reason when it is neither."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = ("", text) if text.isdigit() else (text, "")
    named = host.strip("[]") or default_host
    if not port and default_port is not None:
        port = str(default_port)
    if not named:
        raise ValueError("expected HOST:PORT")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"expected a port 1 to 65535, not {port!r}" if port else "expected HOST:PORT")
    return named, int(port)


def bind_udp(host: str, port: int, what: str) -> socket.socket:
    """A UDP socket bound to (host, port); DeviceError, in one line naming `what` and the
    port, when it cannot be (in use, no such address, not allowed)."""
    try:
        family = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0][0]
    except socket.gaierror as exc:
        raise DeviceError(f"{what}: no such address {host!r} ({exc.strerror})") from None
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        why = "in use by another program" if exc.errno == errno.EADDRINUSE else exc.strerror
        raise DeviceError(f"{what}: cannot listen on {host}:{port}: {why}") from None
    return sock


def receive(sock: socket.socket, timeout: float) -> tuple[bytes, tuple[str, int]] | None:
    """One datagram and its sender, or None when none came within timeout s."""
    ready, _, _ = select.select([sock], [], [], max(timeout, 0.0))
    if not ready:
        return None
    return sock.recvfrom(MAX_DATAGRAM)


def messages(data: bytes) -> Iterator[OscMessage]:
    """The messages of one datagram (a message, or a bundle, nested or not). Raises
    python-osc's ParseError for anything that is not OSC."""
    for timed in OscPacket(data).messages:
        yield timed.message


def is_number(value: object) -> TypeGuard[int | float]:
    """An OSC int or float (a bool is True/False, not a number)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)
