"""The SDK's PortHandler, made fit for a live show.

dynamixel-sdk opens the port with timeout=0 and its rxPacket loops on readPort() until
the packet is whole or the deadline passes: a core spins at 100 % while waiting for the
servos. BlockingPortHandler.readPort() sleeps in select() until bytes arrive or the
packet deadline passes, so the same loop wakes only when there is something to parse.
It opens any pyserial URL (socket://host:port for a network bridge, loop://, COM3): where
the port has no file descriptor to select() on (Windows, URLs) it waits in pyserial's own
read with the packet's timeout, which on Windows is overlapped I/O, not a busy wait.
It also asks the OS for low latency (USB adapters otherwise hold bytes back up to 16 ms)
and sizes the packet timeout from the latency it actually got. QuickPacketHandler keeps
the SDK's packets and does their CRC and byte stuffing without its per-call overheads."""
from __future__ import annotations

import contextlib
import os
import select
import time
from typing import Any

import dynamixel_sdk
import serial
from dynamixel_sdk.protocol2_packet_handler import PKT_INSTRUCTION, PKT_LENGTH_H, PKT_LENGTH_L

from devices.protocol2 import crc16

SDK_LATENCY_MS = 16.0       # what the SDK assumes: the FTDI default latency timer
# on top of wire time and twice the latency (the SDK allows 2 ms): a busy desktop can
# keep a thread off the CPU for several ms, and waiting longer costs nothing in the show,
# as a servo that stopped answering is left out of the cycle (devices.dynamixel_reads)
SLACK_MS = 8.0
WRITE_TIMEOUT_S = 0.1       # a write that cannot go out in this long fails the packet


class BlockingPortHandler(dynamixel_sdk.PortHandler):  # type: ignore[misc]  # the SDK has no types
    latency_ms = SDK_LATENCY_MS
    use_select = True          # False: wait in pyserial's read even where there is an fd
    fd: int | None = None      # what select() waits on; None: pyserial waits

    def setupPort(self, cflag_baud: int) -> bool:
        """The SDK's setupPort through serial_for_url, so a URL opens as well as a path."""
        if self.is_open:  # type: ignore[has-type]  # the SDK's attribute
            self.closePort()
        try:
            self.ser = serial.serial_for_url(self.port_name, baudrate=self.baudrate,
                                             bytesize=serial.EIGHTBITS, timeout=0)
        except ValueError as exc:             # a URL pyserial does not know: a port error
            raise serial.SerialException(str(exc)) from None
        self.is_open = True
        self.fd = _fd_of(self.ser) if self.use_select else None
        if self.fd is None:
            self.ser.write_timeout = WRITE_TIMEOUT_S
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        self.latency_ms = set_low_latency(self.ser, self.port_name)
        return True

    def getCurrentTime(self) -> float:
        # ms; the SDK's time.time() jumps with the clock, and time.monotonic() ticks in
        # 15.6 ms steps on Windows before Python 3.13: longer than a packet's timeout
        return time.perf_counter() * 1000.0

    def setPacketTimeout(self, packet_length: int) -> None:
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (self.tx_time_per_byte * packet_length + 2.0 * self.latency_ms
                               + SLACK_MS)

    def readPort(self, length: int) -> bytes:
        if length <= 0:                       # rxPacket asks for <= 0 when it has enough
            return b""
        fd = self.fd
        if fd is None:
            return self._read_waiting(length)
        data = self._read_now(fd, length)
        if data:
            return data
        left = self._left_s()
        # a little past the deadline, so the SDK's isPacketTimeout() agrees on waking
        if left <= 0 or not select.select([fd], [], [], left + 0.0002)[0]:
            return b""
        data = self._read_now(fd, length)
        if not data:                          # readable yet empty: the device went away
            raise serial.SerialException("the port reports data but returns none (unplugged?)")
        if len(data) < length:
            # bytes cannot come faster than the wire: rather than wake for every piece,
            # sleep until the rest asked for could be here (never past the deadline)
            rest = (length - len(data)) * self.tx_time_per_byte / 1000.0
            time.sleep(min(rest, max(self._left_s(), 0.0)))
            data += self._read_now(fd, length - len(data))
        return data

    def _read_waiting(self, length: int) -> bytes:
        """pyserial's read: until `length` bytes or the packet deadline. Its timeout is
        changed only when the deadline is not within 2 ms of it: on Windows every change
        reconfigures the driver, and a cycle's packets all have much the same deadline."""
        left = self._left_s()
        ser = self.ser
        if left <= 0:
            data: bytes = ser.read(min(length, ser.in_waiting))
            return data
        if not left <= (ser.timeout or 0.0) <= left + 0.002:
            ser.timeout = left + 0.001        # Windows counts whole ms: never short of it
        data = ser.read(length)
        return data

    @staticmethod
    def _read_now(fd: int, length: int) -> bytes:
        """What the driver holds, up to length, without waiting (the fd is non-blocking;
        pyserial's read() would add a select() of its own)."""
        try:
            return os.read(fd, length)
        except BlockingIOError:
            return b""

    def writePort(self, packet: bytes | list[int]) -> int:
        """os.write on the non-blocking fd; pyserial's write() adds a select() per call."""
        fd = self.fd
        if fd is None:
            try:
                written: int = self.ser.write(bytes(packet))
                return written
            except serial.SerialTimeoutException:
                return 0                      # the SDK answers COMM_TX_FAIL
        data, sent = bytes(packet), 0
        deadline = time.monotonic() + 0.1
        while sent < len(data):
            try:
                sent += os.write(fd, data[sent:])
            except BlockingIOError:
                if time.monotonic() > deadline:
                    break                     # the SDK answers COMM_TX_FAIL
                select.select([], [fd], [], 0.01)
        return sent

    def _left_s(self) -> float:
        left: float = self.packet_timeout - (self.getCurrentTime() - self.packet_start_time)
        return left / 1000.0


def _fd_of(ser: Any) -> int | None:
    """The descriptor of a POSIX serial port; None for Windows' ports and pyserial URLs."""
    fd = getattr(ser, "fd", None)
    return fd if isinstance(fd, int) and fd >= 0 else None


def set_low_latency(ser: Any, port_name: str) -> float:
    """Ask the driver to pass bytes on at once; returns the latency (ms) to allow for.
    Linux: the ASYNC_LOW_LATENCY serial flag, and an FTDI's latency_timer set to 1 ms.
    Where neither exists (a pty, a CDC-ACM board) nothing is held back beyond the 1 ms
    USB frame; where the timer cannot be changed its value is what we must wait."""
    with contextlib.suppress(ValueError, OSError, NotImplementedError, AttributeError):
        ser.set_low_latency_mode(True)
    if "://" in port_name:                    # a network bridge: no USB timer here
        return 1.0
    if os.name == "nt":                       # FTDI's Windows driver holds 16 ms unless set
        return SDK_LATENCY_MS
    device = os.path.basename(os.path.realpath(port_name))
    timer = f"/sys/bus/usb-serial/devices/{device}/latency_timer"
    if not os.path.exists(timer):
        return SDK_LATENCY_MS if device.startswith("ttyUSB") else 1.0
    with contextlib.suppress(OSError):
        with open(timer, "w") as f:
            f.write("1")
    try:
        with open(timer) as f:
            return float(f.read().strip())
    except (OSError, ValueError):
        return SDK_LATENCY_MS


class QuickPacketHandler(dynamixel_sdk.Protocol2PacketHandler):  # type: ignore[misc]  # untyped SDK
    """The SDK's Protocol 2.0 handler, two hot spots made cheap: its updateCRC builds a
    256-entry table on every call (24 µs for a Fast Sync Read reply of 16 servos, 7 µs
    here) and its addStuffing copies every packet through a scratch list even when there
    is nothing to stuff. Every cycle pays both, between one reply and the next request."""

    def updateCRC(self, crc_accum: int, data_blk_ptr: list[int], data_blk_size: int) -> int:
        return crc16(bytes(data_blk_ptr[:data_blk_size]), crc_accum)

    def addStuffing(self, packet: list[int]) -> list[int]:
        body_end = PKT_INSTRUCTION + (packet[PKT_LENGTH_L] | packet[PKT_LENGTH_H] << 8) - 2
        # the SDK's scan looks two bytes back from the instruction, into the length field
        if b"\xff\xff\xfd" not in bytes(packet[PKT_LENGTH_L:body_end]):
            return packet
        stuffed: list[int] = super().addStuffing(packet)
        return stuffed
