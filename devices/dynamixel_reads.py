"""One cycle of Present Position reads on a Dynamixel bus, and who is asked.

PositionReads reads with Fast Sync Read or Sync Read and collects the answers by id.
A Fast Sync Read reply is taken block by block (devices.protocol2.parse_fast_reply):
a bad or missing block costs that servo's value in that cycle, not the cycle, and the
next request goes out as soon as the reply is in, so the servos answer it while this
one is parsed and handed on. Roster leaves a servo that stopped answering out of the
cycle, so the others keep their rate, and asks it again now and then."""
from __future__ import annotations

import os
import select
import struct
import time
from dataclasses import dataclass
from typing import Any, Callable

import dynamixel_sdk as sdk
import serial

from devices import protocol2 as p2
from devices.dynamixel_port import SDK_LATENCY_MS, SLACK_MS
from devices.source import Counters

ADDR_POSITION, LEN_POSITION = 132, 4
BENCH_AFTER = 3           # Sync Read cycles in a row without an answer before a servo is left out
# a silent servo costs a Fast Sync Read nothing unless it is the last one asked, so it is
# left out only when it has been silent this long, never for a burst of line noise
FAST_BENCH_AFTER = 30
PROBE_INTERVAL = 0.5      # s between asking the left-out servos again
# A pty (the simulated chain, a bridge to a network bus) passes written bytes on from a
# kernel worker queued on the writer's CPU, which runs only when that CPU is free: a reader
# that parses right after its write, at real-time priority, held the request back for as
# long as it parsed (traced on a busy machine: 70-75 µs from the write to the simulator's
# wake-up, median, against 25-33 µs with this sleep). This long asleep lets it go; a USB
# adapter sent the bytes in the write, and the servos take far longer than this to
# answer, so it costs no cycle.
HAND_OVER_S = 30e-6
_BLOCK = LEN_POSITION + 4  # ERR ID DATA(4) CRC(2)


@dataclass(frozen=True, slots=True)
class _Group:
    sdk_group: sdk.GroupSyncRead
    fast_request: bytes                       # the Fast Sync Read instruction for these ids
    reply_header: bytes                       # the first 8 bytes of its reply
    id_bytes: bytes                           # the ids, in the order their blocks come
    unpack: Callable[[bytes | bytearray, int], tuple[int, ...]]   # struct unpack_from of the blocks' positions


@dataclass(frozen=True, slots=True)
class _InFlight:
    ids: tuple[int, ...]
    sent: float                               # time.monotonic() when it was written


class PositionReads:
    """Present Position of a set of ids, one instruction a cycle. Faults are counted in
    `counters` by kind ("timeout", "crc", "servo_error", "tx") and the ids that did not
    answer are simply absent from the result. `waits` counts the Fast Sync Read cycles
    that had to wait out a silence (the last servo asked did not answer)."""

    def __init__(self, port: sdk.PortHandler, ph: Any, counters: Counters) -> None:
        self.port, self.ph, self.counters = port, ph, counters
        self._groups: dict[tuple[int, ...], _Group] = {}
        self._in_flight: _InFlight | None = None
        self._stale = True            # bytes may be waiting that belong to no request of ours
        self.waits = 0

    def _group(self, ids: tuple[int, ...]) -> _Group:
        group = self._groups.get(ids)
        if group is None:
            if len(self._groups) > 64:                # the roster's choices are few; bound it
                self._groups.clear()
            sdk_group = sdk.GroupSyncRead(self.port, self.ph, ADDR_POSITION, LEN_POSITION)
            for dxl_id in ids:
                sdk_group.addParam(dxl_id)
            request = p2.build_packet(p2.BROADCAST_ID, p2.FAST_SYNC_READ,
                                      struct.pack("<HH", ADDR_POSITION, LEN_POSITION) + bytes(ids))
            group = _Group(sdk_group, request, p2.fast_header(len(ids), LEN_POSITION), bytes(ids),
                           struct.Struct("<" + "2xi2x" * len(ids)).unpack_from)
            self._groups[ids] = group
        return group

    # -- Fast Sync Read ------------------------------------------------------------------

    def fast(self, ids: tuple[int, ...]) -> tuple[tuple[int, ...], dict[int, int]] | None:
        """Fast Sync Read: (the ids that reply answered for, their positions), or None
        when nothing came back. The reply read is that of the request already on the
        bus, if one is (sent at the end of the previous call), so the ids answered may
        be the previous call's; once it is in, the request for `ids` goes out before the
        reply is parsed."""
        asked = self._in_flight
        if asked is None:
            asked = self._send_fast(ids)
            if asked is None:
                return None
        self._in_flight = None
        raw = self._receive_fast(asked.ids, asked.sent)
        if not raw:
            self.counters.count("timeout", len(asked.ids))
            return None
        sent = self._send_fast(ids)                    # answered while we parse this one
        if sent is not None:
            self._hand_over(len(ids))
        group = self._group(asked.ids)
        at = raw.find(group.reply_header)
        if (at >= 0 and len(raw) - at == len(group.reply_header) + _BLOCK * len(asked.ids)
                and raw[at + 9::_BLOCK] == group.id_bytes and not any(raw[at + 8::_BLOCK])
                and p2.fast_blocks_ok(raw, at, len(asked.ids))):
            return asked.ids, dict(zip(asked.ids, group.unpack(raw, at + 8)))
        blocks = p2.parse_fast_reply(raw, asked.ids, LEN_POSITION)
        got = {i: int.from_bytes(d, "little", signed=True) for i, d in blocks.data.items()}
        missing = len(asked.ids) - len(got) - len(blocks.bad) - len(blocks.errors)
        if blocks.bad:
            self.counters.count("crc", len(blocks.bad))
        if blocks.errors:
            self.counters.count("servo_error", len(blocks.errors))
        if missing > 0:
            self.counters.count("timeout", missing)
        return asked.ids, got

    def drain(self) -> None:
        """Wait out a request still on the bus, so the next instruction does not talk
        over its reply (its positions are thrown away)."""
        asked, self._in_flight = self._in_flight, None
        if asked is not None:
            self._receive_fast(asked.ids, asked.sent)

    def _send_fast(self, ids: tuple[int, ...]) -> _InFlight | None:
        port, request = self.port, self._group(ids).fast_request
        if self._stale:                                # the tail of a reply given up on
            port.clearPort()
            self._stale = False
        sent, fd = time.monotonic(), _fd(port)
        n = 0
        if fd is not None:
            try:                                       # straight to the fd: the cycle waits on this
                n = os.write(fd, request)
            except BlockingIOError:
                pass
        if n < len(request):
            n += port.writePort(request[n:])
        if n != len(request):
            self.counters.count("tx")
            return None
        self._in_flight = _InFlight(ids, sent)
        return self._in_flight

    def _hand_over(self, n: int) -> None:
        """Sleep HAND_OVER_S so the request leaves (see there): on a port with a
        descriptor, and only where the reply is long enough on the wire that the sleep
        cannot keep its last byte waiting."""
        if _fd(self.port) is not None and (8 + n * _BLOCK) * self.port.tx_time_per_byte / 1000.0 \
                > 10 * HAND_OVER_S:
            time.sleep(HAND_OVER_S)

    def _receive_fast(self, ids: tuple[int, ...], sent: float) -> bytes:
        """The reply's bytes, as soon as they are all in: its LEN's worth, or (when a
        servo was silent and the reply is short) a good block of the last id at its end.
        Otherwise until the line has been quiet 2 latencies, or the packet timeout."""
        port, fd = self.port, _fd(self.port)
        if fd is None:
            return self._receive_without_fd(ids)
        n, byte_s = len(ids), port.tx_time_per_byte / 1000.0
        whole = 8 + n * _BLOCK
        latency_s = getattr(port, "latency_ms", SDK_LATENCY_MS) / 1000.0
        deadline = sent + byte_s * (14 + n + whole) + 2 * latency_s + SLACK_MS / 1000.0
        buf, at, last_byte, looked_late = bytearray(), -1, 0.0, False
        while True:
            now = time.monotonic()
            until = deadline if not buf else min(deadline, last_byte + 2 * latency_s)
            # past the deadline still look once: this thread may have been kept off the CPU
            # (or the caller busy) while the reply came in, and then it is here, not late
            if looked_late or not select.select([fd], [], [], max(0.0, until - now))[0]:
                if buf:
                    self.waits += 1
                self._stale = True
                return bytes(buf)
            looked_late = now >= until
            try:
                chunk = os.read(fd, 4096)
            except BlockingIOError:                    # woken for nothing
                continue
            if not chunk:
                raise serial.SerialException("the port reports data but returns none (unplugged?)")
            if not buf and len(chunk) == whole and chunk.startswith(b"\xff\xff\xfd\x00\xfe"):
                return chunk                           # the usual case: all of it at once
            buf += chunk
            last_byte = time.monotonic()
            if at < 0:
                at = buf.find(b"\xff\xff\xfd\x00\xfe")
            if at >= 0 and len(buf) - at >= whole:
                self._stale = len(buf) - at > whole
                return bytes(buf)
            if at >= 0 and _ends_short(buf, at, ids):
                return bytes(buf)
            if at >= 0:
                # bytes come no faster than the wire: sleep till the rest could be here
                time.sleep(min((whole - len(buf) + at) * byte_s, max(0.0, deadline - last_byte)))

    def _receive_without_fd(self, ids: tuple[int, ...]) -> bytes:
        """A port with nothing to select() on (Windows' COM ports, socket://): the port
        handler's own reads, which wait in pyserial, until the reply is whole or ends
        with the last id's block, or the packet timeout passes."""
        port, whole = self.port, 8 + len(ids) * _BLOCK
        port.setPacketTimeout(14 + len(ids) + whole)
        buf = bytearray()
        while True:
            buf += port.readPort(whole - len(buf) if len(buf) < whole else 1)
            at = buf.find(b"\xff\xff\xfd\x00\xfe")
            if at >= 0 and (len(buf) - at >= whole or _ends_short(buf, at, ids)):
                self._stale = len(buf) - at > whole
                return bytes(buf)
            if port.isPacketTimeout():
                self.waits += bool(buf)
                self._stale = True
                return bytes(buf)

    def sync(self, ids: tuple[int, ...]) -> dict[int, int]:
        """Sync Read sent by the SDK, the answers collected here: the SDK's GroupSyncRead
        waits for each id in turn and, when one is silent, throws away every packet that
        arrives for the ids after it; collecting by id loses only the silent one."""
        self.drain()
        self._stale = True                             # a late answer may still come
        port, ph = self.port, self.ph
        if self._group(ids).sdk_group.txPacket() != sdk.COMM_SUCCESS:
            port.is_using = False
            self.counters.count("tx")
            return {}
        wanted, crc = set(ids), 0
        got: dict[int, int] = {}
        for _ in range(2 * len(ids) + 2):             # bounded: noise cannot keep us here
            if len(got) == len(wanted):
                break
            packet, result = ph.rxPacket(port, False)
            if result == sdk.COMM_SUCCESS:
                dxl_id, error = packet[4], packet[8]
                if dxl_id in wanted and error & 0x7F:
                    self.counters.count("servo_error")
                elif dxl_id in wanted and len(packet) >= 15:
                    got[dxl_id] = int.from_bytes(bytes(packet[9:13]), "little", signed=True)
            elif result == sdk.COMM_RX_CORRUPT and port.packet_timeout:
                crc += 1                               # a whole packet whose CRC is wrong
            else:
                break                                  # the deadline passed
        port.is_using = False
        missing = len(wanted) - len(got)
        if crc:
            self.counters.count("crc", crc)
        if missing > crc:
            self.counters.count("timeout", missing - crc)
        return got


def _fd(port: Any) -> int | None:
    """The descriptor to select() on: puppet's port handler says (None where pyserial must
    wait); the SDK's own one opens a tty, which has one."""
    if hasattr(port, "use_select"):
        return getattr(port, "fd", None)
    fd = getattr(port.ser, "fd", None)
    return fd if isinstance(fd, int) and fd >= 0 else None


def _ends_short(buf: bytearray, at: int, ids: tuple[int, ...]) -> bool:
    """A reply shorter than its LEN (a servo was silent) that ends with the last id's
    good block: nothing more will come."""
    body = len(buf) - at - 8
    if body <= 0 or body % _BLOCK or buf[-_BLOCK + 1] != ids[-1]:
        return False
    blocks = p2.parse_fast_reply(bytes(buf[at:]), ids, LEN_POSITION)
    return ids[-1] in blocks.data or ids[-1] in blocks.errors


class Roster:
    """Which ids a cycle asks. After bench_after cycles in a row without an answer a
    servo is left out; every PROBE_INTERVAL s one cycle asks everyone again."""

    def __init__(self, ids: tuple[int, ...]) -> None:
        self.ids = ids
        self.left_out: set[int] = set()
        self._misses = dict.fromkeys(ids, 0)
        self.probe_at = 0.0
        self._now = 0.0

    def asked(self, now: float) -> tuple[tuple[int, ...], bool]:
        """(ids to ask this cycle, whether it is a probe of the left-out ones)."""
        self._now = now
        if self.left_out and now >= self.probe_at:
            self.probe_at = now + PROBE_INTERVAL
            return self.ids, True
        return tuple(i for i in self.ids if i not in self.left_out), False

    def update(self, asked: tuple[int, ...], got: dict[int, int],
               bench_after: int = BENCH_AFTER) -> list[tuple[bool, str]]:
        """Record who answered; returns what changed, (left out?, message) a servo.
        bench_after: misses in a row that leave a servo out (FAST_BENCH_AFTER for
        Fast Sync Read, where a silent servo costs the others nothing)."""
        news = []
        for dxl_id in asked:
            if dxl_id in got:
                self._misses[dxl_id] = 0
                if dxl_id in self.left_out:
                    self.left_out.discard(dxl_id)
                    news.append((False, f"servo id {dxl_id} answers again"))
                continue
            self._misses[dxl_id] += 1
            if self._misses[dxl_id] >= bench_after and dxl_id not in self.left_out:
                if not self.left_out:
                    self.probe_at = self._now + PROBE_INTERVAL
                self.left_out.add(dxl_id)
                news.append((True, f"servo id {dxl_id} stopped answering: reading the others "
                                   f"without waiting for it, asking it again every {PROBE_INTERVAL} s"))
        return news
