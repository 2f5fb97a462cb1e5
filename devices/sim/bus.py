"""A simulated Dynamixel chain that answers real Protocol 2.0 bytes, so every test (and a
demo without hardware) drives it through the official SDK as it would a USB adapter.

    bus = SimDynamixelBus()
    for i in range(1, 17):
        bus.add_servo(i, position=2048)
    with bus.serve_pty() as port:        # a path the SDK's PortHandler opens like /dev/ttyUSB0
        ...

process(data) is the whole chain as a function: the bytes a host writes in, the bytes the
servos would answer out. serve_pty() puts it on a pseudo-terminal; the path it yields is
a symlink the bus owns, so unplug() (the pty goes away: the host gets I/O errors) and
replug() (a fresh pty behind the same path) behave like pulling and reconnecting the USB
cable. follow(fn) turns the chain into a virtual armature: fn(t) -> {id: ticks} is asked
for positions whenever a read arrives."""
from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import random
import select
import shutil
import tempfile
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable, Iterator

from devices import protocol2 as p2
from devices.sim.servo import SimServo

try:                      # POSIX only: where there are no ptys, serve_tcp() (devices.sim.bus_tcp)
    import termios
    import tty
except ImportError:
    termios = tty = None      # type: ignore[assignment]

log = logging.getLogger(__name__)
Chunk = tuple[float, bytes]      # (return delay before it, bytes): one servo's turn on the wire
_READS = (p2.READ, p2.SYNC_READ, p2.FAST_SYNC_READ, p2.BULK_READ, p2.FAST_BULK_READ)
_CHANGES_IDS = (p2.WRITE, p2.ACTION, p2.SYNC_WRITE, p2.BULK_WRITE, p2.FACTORY_RESET)


@dataclass(slots=True)
class _Fault:
    ids: frozenset[int] | None          # None: every servo
    p: float

    def hits(self, dxl_id: int, rng: random.Random) -> bool:
        return (self.ids is None or dxl_id in self.ids) and (self.p >= 1.0 or rng.random() < self.p)


class SimDynamixelBus:
    """A chain of SimServo answering Protocol 2.0.

    `baud`: the line rate. None: the rate the host set on the pty (servos configured for
    another rate do not hear it, as on a real bus); with process() alone every servo hears.
    `timing`: hold each answer back for the time it would take on the wire: 10 bits a
    byte for the request and the reply, plus each servo's Return Delay Time (2 µs units)."""

    def __init__(self, *, baud: int | None = None, timing: bool = False, seed: int = 0) -> None:
        self.baud = baud
        self.timing = timing
        self._chain: list[SimServo] = []
        self._by_id: dict[int, SimServo] = {}
        self._lock = threading.RLock()
        self._reader = p2.PacketReader()
        self._rng = random.Random(seed)
        self._follow: Callable[[float], dict[int, int]] | None = None
        self._follow_t0 = 0.0
        self._drop: list[_Fault] = []
        self._crc: list[_Fault] = []
        self._garbage, self._garbage_repeat = b"", False
        self._server: _PtyServer | None = None
        self.requests = 0                 # whole packets received, good or bad

    # -- building the chain ------------------------------------------------------------

    def add_servo(self, dxl_id: int, model_number: int = 1030, firmware: int = 38,
                  position: int = 0, *, return_delay: int = 0, baud: int = 1_000_000) -> SimServo:
        """Plug in a servo. return_delay in 2 µs units (factory 250; 0 as a puppet wants it),
        baud its configured rate (factory 57600; 1 Mbps here, as an armature is set up)."""
        with self._lock:
            if dxl_id in self._by_id:
                raise ValueError(f"servo id {dxl_id} is already on the bus")
            servo = SimServo(dxl_id, model_number, firmware, position,
                             return_delay=return_delay, baud=baud)
            self._chain.append(servo)
            self._rekey()
            return servo

    def servo(self, dxl_id: int) -> SimServo:
        with self._lock:
            return self._by_id[dxl_id]

    def set_position(self, dxl_id: int, ticks: int) -> None:
        """Turn a servo's shaft to `ticks` (multi-turn, may be negative)."""
        with self._lock:
            self._by_id[dxl_id].shaft = int(ticks)

    def follow(self, fn: Callable[[float], dict[int, int]] | None) -> None:
        """Let positions follow fn(t) -> {id: ticks}, t in seconds since this call, asked
        once per read request; ids it leaves out keep their last position. None stops it."""
        with self._lock:
            self._follow, self._follow_t0 = fn, time.monotonic()

    # -- faults ------------------------------------------------------------------------

    def drop_replies(self, *ids: int, p: float = 1.0) -> None:
        """The servos (all when no id is given) stay silent, each reply with probability p."""
        with self._lock:
            self._drop.append(_Fault(frozenset(ids) if ids else None, p))

    def corrupt_crc(self, *ids: int, p: float = 1.0) -> None:
        """The servos' replies (all when no id is given) arrive with a wrong CRC."""
        with self._lock:
            self._crc.append(_Fault(frozenset(ids) if ids else None, p))

    def inject_garbage(self, data: bytes = b"\x00\xff\xff\x13\xfd\x42", repeat: bool = False) -> None:
        """Line noise in front of the next reply (every reply with repeat=True)."""
        with self._lock:
            self._garbage, self._garbage_repeat = bytes(data), repeat

    def clear_faults(self) -> None:
        with self._lock:
            self._drop.clear()
            self._crc.clear()
            self._garbage, self._garbage_repeat = b"", False

    # -- the chain as a function ----------------------------------------------------------

    def process(self, data: bytes) -> bytes:
        """The bytes a host writes -> exactly the bytes the chain answers. Packets split
        across calls are reassembled; noise before a header is skipped."""
        return b"".join(chunk for _, chunks in self.exchanges(data, self.baud)
                        for _, chunk in chunks)

    def exchanges(self, data: bytes, line_baud: int | None = None,
                  now: float | None = None) -> list[tuple[int, list[Chunk]]]:
        """Like process(), keeping the shape timing needs: per complete request its length
        in bytes and the answers, one chunk per servo turn with its return delay."""
        now = time.monotonic() if now is None else now
        with self._lock:
            out = []
            for packet in self._reader.feed(data):
                self.requests += 1
                chunks = self._answer(packet, line_baud, now)
                if chunks and self._garbage:
                    chunks.insert(0, (0.0, self._garbage))
                    if not self._garbage_repeat:
                        self._garbage = b""
                out.append((len(packet.raw), chunks))
            return out

    def reset_line(self) -> None:
        """Forget a half-received packet (the cable was pulled in the middle of it)."""
        with self._lock:
            self._reader.reset()

    def _rekey(self) -> None:
        self._by_id = {s.dxl_id: s for s in self._chain}

    def _answer(self, packet: p2.Packet, line_baud: int | None, now: float) -> list[Chunk]:
        if packet.instruction == p2.STATUS:         # another device talking: not for us
            return []
        hearing = {i: s for i, s in self._by_id.items() if line_baud is None or s.baud == line_baud}
        if packet.instruction in _READS and self._follow is not None:
            self._apply_follow(self._follow, now)
        if packet.dxl_id == p2.BROADCAST_ID:
            if not packet.crc_ok:
                return []                          # nobody may answer a broadcast: silence
            chunks = _broadcast(self, packet, hearing, now)
        else:
            servo = hearing.get(packet.dxl_id)
            if servo is None:
                return []
            if not packet.crc_ok:
                return self._reply(servo, p2.ERR_CRC, level=0)
            chunks = _unicast(self, servo, packet, now)
        if packet.instruction in _CHANGES_IDS:
            self._rekey()
        return chunks

    def _apply_follow(self, follow: Callable[[float], dict[int, int]], now: float) -> None:
        for dxl_id, ticks in follow(now - self._follow_t0).items():
            servo = self._by_id.get(dxl_id)
            if servo is not None:
                servo.shaft = int(ticks)

    def _reply(self, servo: SimServo, error: int, data: bytes = b"", level: int = 2,
               as_id: int | None = None) -> list[Chunk]:
        """A status packet, unless Status Return Level or a fault keeps the servo quiet.
        level: 0 ping, 1 read, 2 everything else (the X-series levels)."""
        if servo.status_return_level < level or self._hit(self._drop, servo.dxl_id):
            return []
        packet = p2.build_status(servo.dxl_id if as_id is None else as_id, error, data)
        if self._hit(self._crc, servo.dxl_id):
            packet = _spoil_crc(packet, len(packet) - 2)
        return [(servo.return_delay_s, packet)]

    def _hit(self, faults: list[_Fault], dxl_id: int) -> bool:
        return any(f.hits(dxl_id, self._rng) for f in faults)

    def _fast_reply(self, entries: list[tuple[int, int, int]], hearing: dict[int, SimServo],
                    now: float) -> list[Chunk]:
        """Fast sync/bulk read: one packet the listed servos build in turn, each appending
        its block (ERR ID DATA CRC) behind what it heard on the line and running the CRC
        on over it. A silent servo leaves its block out, so the next one follows at once
        and the packet is shorter than its LEN field says; the first servo that answers
        starts the packet with its header. A corrupted block is spoiled on its way to the
        host only: the servos after it heard it right."""
        blocks, present, delay = [], [], 0.0
        for dxl_id, address, length in entries:
            servo = hearing.get(dxl_id)
            error, data = servo.read(address, length, now) if servo else (0, b"")
            blocks.append((error, dxl_id, data.ljust(length, b"\0")))
            present.append(servo is not None and servo.fast_read and servo.status_return_level >= 1
                           and not self._hit(self._drop, dxl_id))
        if not any(present):
            return []
        size = 1 + sum(len(data) + 4 for _, _, data in blocks)
        header = p2.HEADER + bytes((p2.BROADCAST_ID, size & 0xFF, size >> 8, p2.STATUS))
        crc, pieces = p2.crc16(header), [header]
        for (error, dxl_id, data), here in zip(blocks, present):
            if not here:
                continue
            block = bytes((error, dxl_id)) + data
            crc = p2.crc16(block, crc)
            piece = block + bytes((crc & 0xFF, crc >> 8))
            crc = p2.crc16(piece[-2:], crc)
            pieces.append(_spoil_crc(piece, len(piece) - 2) if self._hit(self._crc, dxl_id) else piece)
            delay += hearing[dxl_id].return_delay_s
        # one packet: it reaches the host when its last byte does
        return [(delay, b"".join(pieces))]

    # -- on a pseudo-terminal ---------------------------------------------------------

    @contextlib.contextmanager
    def serve_pty(self, link: str | None = None) -> Iterator[str]:
        """Serve the chain on a pseudo-terminal (raw mode, a thread with select) and yield
        its path: a symlink (`link`, or one in a fresh temporary directory) to the pty's
        slave. unplug() and replug() act on it while the block runs."""
        if termios is None:
            raise RuntimeError("no pseudo-terminals here: serve the bus with serve_tcp()")
        tmpdir = None
        if link is None:
            tmpdir = tempfile.mkdtemp(prefix="simdxl-")
            link = os.path.join(tmpdir, "ttyDXL0")
        server = _PtyServer(self, link)
        self._server = server
        try:
            server.start()
            yield link
        finally:
            server.stop()
            self._server = None
            if tmpdir:
                shutil.rmtree(tmpdir, ignore_errors=True)

    def serve_tcp(self, port: int = 0) -> contextlib.AbstractContextManager[str]:
        """Serve the chain on 127.0.0.1:port, yielding its socket:// URL (devices.sim.bus_tcp):
        where there are no ptys (Windows). unplug() and replug() act on it as on a pty."""
        from devices.sim.bus_tcp import serve_tcp
        return serve_tcp(self, port)

    def unplug(self) -> None:
        """Pull the cable: the pty closes, the host's reads and writes fail, the path vanishes."""
        self._require_server().request("unplug")

    def replug(self) -> None:
        """Plug it back: a new pty behind the same path; the servos kept their state."""
        self._require_server().request("replug")

    def _require_server(self) -> _PtyServer:
        if self._server is None:
            raise RuntimeError("unplug()/replug() need the bus served: use serve_pty()")
        return self._server


def _spoil_crc(packet: bytes, at: int) -> bytes:
    return packet[:at] + bytes((packet[at] ^ 0x5A, packet[at + 1] ^ 0xA5)) + packet[at + 2:]


def _u16(data: bytes, at: int) -> int:
    return data[at] | data[at + 1] << 8


def _unicast(bus: SimDynamixelBus, servo: SimServo, packet: p2.Packet, now: float) -> list[Chunk]:
    inst, params = packet.instruction, packet.params
    if inst == p2.PING:
        model = servo.get("model_number")
        return bus._reply(servo, 0, bytes((model & 0xFF, model >> 8, servo.table[6])), level=0)
    if inst == p2.READ:
        if len(params) != 4:
            return bus._reply(servo, p2.ERR_DATA_LENGTH, level=1)
        error, data = servo.read(_u16(params, 0), _u16(params, 2), now)
        return bus._reply(servo, error, data, level=1)
    if inst in (p2.WRITE, p2.REG_WRITE):
        if len(params) < 3:
            return bus._reply(servo, p2.ERR_DATA_LENGTH)
        old_id = servo.dxl_id             # a write to ID is still answered by the old one
        write = servo.write if inst == p2.WRITE else servo.reg_write
        return bus._reply(servo, write(_u16(params, 0), params[2:]), as_id=old_id)
    if inst == p2.ACTION:
        servo.action()
        return bus._reply(servo, 0)
    if inst == p2.REBOOT:
        reply = bus._reply(servo, 0)
        servo.reboot()
        return reply
    if inst == p2.FACTORY_RESET:
        old_id = servo.dxl_id
        error = servo.factory_reset(params[0] if len(params) == 1 else -1)
        return bus._reply(servo, error, as_id=old_id)
    if inst == p2.CLEAR:
        if params != b"\x01\x44\x58\x4c\x22":
            return bus._reply(servo, p2.ERR_DATA_RANGE)
        servo.clear_multi_turn()
        return bus._reply(servo, 0)
    return bus._reply(servo, p2.ERR_INSTRUCTION, level=0)   # unknown here, or needs broadcast


def _broadcast(bus: SimDynamixelBus, packet: p2.Packet, hearing: dict[int, SimServo],
               now: float) -> list[Chunk]:
    inst, params = packet.instruction, packet.params
    servos = [hearing[i] for i in sorted(hearing)]
    if inst == p2.PING:
        return [c for s in servos for c in _unicast(bus, s, packet, now)]
    if inst in (p2.SYNC_READ, p2.FAST_SYNC_READ):
        if len(params) < 5:
            return []
        address, length = _u16(params, 0), _u16(params, 2)
        entries = [(i, address, length) for i in params[4:]]
    elif inst in (p2.BULK_READ, p2.FAST_BULK_READ):
        entries = [(params[k], _u16(params, k + 1), _u16(params, k + 3))
                   for k in range(0, len(params) - 4, 5)]
    else:
        _broadcast_write(servos, hearing, inst, params)
        return []
    if inst in (p2.FAST_SYNC_READ, p2.FAST_BULK_READ):
        return bus._fast_reply(entries, hearing, now)
    chunks: list[Chunk] = []
    for dxl_id, address, length in entries:
        servo = hearing.get(dxl_id)
        if servo is not None:
            chunks += bus._reply(servo, *servo.read(address, length, now), level=1)
    return chunks


def _broadcast_write(servos: list[SimServo], hearing: dict[int, SimServo], inst: int,
                     params: bytes) -> None:
    """Instructions every servo obeys without answering."""
    if inst in (p2.WRITE, p2.REG_WRITE) and len(params) >= 3:
        for s in servos:
            (s.write if inst == p2.WRITE else s.reg_write)(_u16(params, 0), params[2:])
    elif inst == p2.ACTION:
        for s in servos:
            s.action()
    elif inst == p2.REBOOT:
        for s in servos:
            s.reboot()
    elif inst == p2.FACTORY_RESET and len(params) == 1:
        for s in servos:
            s.factory_reset(params[0])
    elif inst == p2.CLEAR and params == b"\x01\x44\x58\x4c\x22":
        for s in servos:
            s.clear_multi_turn()
    elif inst == p2.SYNC_WRITE and len(params) >= 4:
        address, length = _u16(params, 0), _u16(params, 2)
        for k in range(4, len(params) - length, length + 1):
            if params[k] in hearing:
                hearing[params[k]].write(address, params[k + 1:k + 1 + length])
    elif inst == p2.BULK_WRITE:
        k = 0
        while k + 5 <= len(params):
            dxl_id, address, length = params[k], _u16(params, k + 1), _u16(params, k + 3)
            if dxl_id in hearing:
                hearing[dxl_id].write(address, params[k + 5:k + 5 + length])
            k += 5 + length


def _baud_of_speed() -> dict[int, int]:
    table: dict[int, int] = {}
    for name in dir(termios) if termios is not None else ():
        if name.startswith("B") and name[1:].isdigit():
            table[getattr(termios, name)] = int(name[1:])
    return table


_BAUD_OF_SPEED = _baud_of_speed()
_SPIN = 0.0003            # s before an emulated answer is due when the server stops sleeping


def _precise_timers() -> None:
    """Let this thread wake within ~1 µs of its deadlines rather than Linux's default
    50 µs timer slack: the emulated wire should not be slower than the real one."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(29, 1, 0, 0, 0)      # PR_SET_TIMERSLACK


class _PtyServer:
    """The thread that answers on the pty. unplug/replug are done by the thread itself
    (asked through a pipe) so no descriptor is closed under its select()."""

    def __init__(self, bus: SimDynamixelBus, link: str) -> None:
        self.bus, self.link = bus, link
        self.master = self.slave = -1
        self._wake_r, self._wake_w = os.pipe()
        self._asks: deque[tuple[str, threading.Event]] = deque()
        # with timing: (when due, bytes, whether the host waits on it to finish a cycle)
        self._pending: deque[tuple[float, bytes, bool]] = deque()
        self._wire_free = 0.0
        self._running = False
        self._thread = threading.Thread(target=self._run, name="simdxl-pty", daemon=True)

    def start(self) -> None:
        self._plug()
        self._running = True
        self._thread.start()

    def stop(self) -> None:
        self.request("stop")
        self._thread.join()
        os.close(self._wake_r)
        os.close(self._wake_w)

    def request(self, what: str) -> None:
        done = threading.Event()
        self._asks.append((what, done))
        if self._thread.is_alive():
            os.write(self._wake_w, b"!")
            if done.wait(5.0):
                return
        self._serve_asks()                # the thread is gone: do it here

    def _plug(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)            # no echo, no line editing until the host opens it
        os.set_blocking(self.master, False)
        tmp = f"{self.link}.{os.getpid()}.new"
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        os.symlink(os.ttyname(self.slave), tmp)
        os.replace(tmp, self.link)        # atomic: the path is never missing while plugged
        self.bus.reset_line()
        self._pending.clear()

    def _unplug(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.link)
        for fd in (self.master, self.slave):
            if fd >= 0:
                os.close(fd)
        self.master = self.slave = -1
        self._pending.clear()

    def _line_baud(self) -> int | None:
        if self.bus.baud is not None:
            return self.bus.baud
        try:
            return _BAUD_OF_SPEED.get(termios.tcgetattr(self.slave)[4])
        except termios.error:
            return None

    def _run(self) -> None:
        if self.bus.timing:
            _precise_timers()
        while self._running:
            watch = [self._wake_r] + ([self.master] if self.master >= 0 else [])
            wait = None
            if self._pending:
                due, _, last = self._pending[0]
                wait = due - time.monotonic() - (_SPIN if last else 0.0)
                if wait <= 0:
                    # select() wakes some 50-100 µs late; the last stretch before the
                    # answer that completes an exchange is spun, so it leaves when the
                    # emulated wire would deliver it (earlier pieces may be a little late)
                    while time.monotonic() < due:
                        pass
                    self._deliver_due()
                    continue
            ready, _, _ = select.select(watch, [], [], wait)
            # a servo hears a request when its last byte is in: when this thread wakes
            # for it, not after the thread's own read of it
            woke = time.monotonic()
            try:
                if self._wake_r in ready:
                    os.read(self._wake_r, 64)
                    self._serve_asks()
                if self.master >= 0 and self.master in ready:
                    self._receive(woke)
                self._deliver_due()
            except Exception:             # a bad follow() function, say: keep serving
                log.exception("simulated bus: error while answering")

    def _serve_asks(self) -> None:
        while self._asks:
            what, done = self._asks.popleft()
            if what in ("unplug", "stop") and self.master >= 0:
                self._unplug()
            if what == "replug" and self.master < 0:
                self._plug()
            if what == "stop":
                self._running = False
            done.set()

    def _receive(self, now: float) -> None:
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:                   # EIO: no slave side open; wait for one
            time.sleep(0.001)
            return
        self._answer(data, now)

    def _answer(self, data: bytes, now: float) -> None:
        """Queue (or with no timing, send) the chain's answers to what the host wrote,
        which was all in at `now`."""
        line_baud = self._line_baud()
        for request_len, chunks in self.bus.exchanges(data, line_baud, now):
            if not self.bus.timing:
                self._send(b"".join(c for _, c in chunks))
                continue
            byte_time = 10.0 / (line_baud or 1_000_000)
            t = max(now, self._wire_free) + request_len * byte_time
            for k, (delay, chunk) in enumerate(chunks):
                t += delay + len(chunk) * byte_time
                self._pending.append((t, chunk, k == len(chunks) - 1))
            self._wire_free = t

    def _deliver_due(self) -> None:
        now = time.monotonic()
        while self._pending and self._pending[0][0] <= now:
            self._send(self._pending.popleft()[1])

    def _send(self, data: bytes) -> None:
        if data and self.master >= 0:
            try:
                os.write(self.master, data)
            except OSError:               # the host is not reading: like bytes lost on the line
                pass
