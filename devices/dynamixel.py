"""An armature of Dynamixel servos (torque off, turned by hand) read through the official
dynamixel-sdk, Protocol 2.0: every cycle reads Present Position (132, 4 bytes) of all ids
in one Fast Sync Read, or one Sync Read where the servos cannot answer the fast one
(devices.dynamixel_reads); `puppet scan` finds what is on a port (scan())."""
from __future__ import annotations

import contextlib
import logging
import os
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Sequence

import dynamixel_sdk as sdk
import serial

from devices.dynamixel_models import model_name, supports_fast_read
from devices.dynamixel_port import BlockingPortHandler, QuickPacketHandler
from devices.dynamixel_reads import BENCH_AFTER, FAST_BENCH_AFTER, PositionReads, Roster
from devices.errors import DeviceError
from devices.port_source import PortSource, hold_port, port_error, release_port, url_problem
from devices.source import Sample, Status

if TYPE_CHECKING:
    from devices.opener import Setup

log = logging.getLogger(__name__)

ADDR_FIRMWARE, ADDR_RETURN_DELAY, ADDR_TORQUE = 6, 9, 64
SCAN_BAUDS = (57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000)
# what a port that went away raises inside the SDK: pyserial's errors, the OS's, and
# termios.error from tcflush in clearPort() (where there is termios: not on Windows)
try:
    from termios import error as _termios_error
    PORT_ERRORS: tuple[type[BaseException], ...] = (serial.SerialException, OSError, _termios_error)
except ImportError:
    PORT_ERRORS = (serial.SerialException, OSError)


class DynamixelArmature(PortSource):
    """DynamixelArmature(port, ids, baudrate=1_000_000, channels=None, fast=None).

    `port`: the adapter's device; a /dev/serial/by-id/… path keeps its name when the
    cable is pulled and plugged back (ttyUSB0 may come back as ttyUSB1).
    `ids`: the servo ids in channel order; `channels` their names (default "id1", …).
    `fast`: None decides from the firmware (and a first failed attempt), True/False forces
    Fast Sync Read on or off. `port_class`: the SDK PortHandler class to open the port
    with (the benchmark compares the SDK's own busy-waiting one).
    After open(), `models` and `firmware` map id -> value and `warnings` lists what the
    performer should fix (a Return Delay Time that is not 0, a slow USB latency timer)."""

    kind = "dynamixel"
    reopen_errors = (DeviceError, *PORT_ERRORS)

    def __init__(self, port: str, ids: Iterable[int], baudrate: int = 1_000_000, *,
                 channels: Sequence[str] | None = None, fast: bool | None = None,
                 port_class: type[sdk.PortHandler] = BlockingPortHandler) -> None:
        super().__init__()
        self.port_name, self.baudrate = port, baudrate
        self.port_label = port
        self.ids = tuple(int(i) for i in ids)
        if not self.ids or len(set(self.ids)) != len(self.ids) or not all(0 <= i <= 252 for i in self.ids):
            raise DeviceError(f"Dynamixel ids {list(self.ids)}: need distinct ids in 0-252")
        self.channels = tuple(channels) if channels is not None else tuple(f"id{i}" for i in self.ids)
        if len(self.channels) != len(self.ids):
            raise DeviceError(f"Dynamixel port {port}: {len(self.channels)} channel names "
                              f"for {len(self.ids)} ids")
        self.warnings: list[str] = []
        self.models: dict[int, int] = {}
        self.firmware: dict[int, int] = {}
        self.mode = "sync"                    # "fast": Fast Sync Read, "sync": Sync Read
        self._force_fast = fast
        self._port_class = port_class
        self._fast_proven = False             # a fast read has succeeded on this bus
        self._ph = QuickPacketHandler()
        self._port: sdk.PortHandler | None = None
        self._reads: PositionReads | None = None
        self._roster = Roster(self.ids)
        self._seq = 0
        self._hold: int | None = None         # the port's lock (devices.port_source.hold_port)

    # -- opening -----------------------------------------------------------------------

    @classmethod
    def from_spec(cls, target: str | None, setup: Setup) -> DynamixelArmature:
        """`dynamixel:PORT` (alone: the armature file's port), the file's servos and baud."""
        armature = setup.need_armature(cls.kind)
        return cls(armature.port_or(target), armature.servo_ids, armature.device.baud,
                   channels=armature.channel_names)

    @property
    def address(self) -> str:
        return self.port_name

    def open(self) -> None:
        """Open the port, find every servo, turn torque off. DeviceError when the port
        cannot be opened or a servo does not answer (naming it, the port and the baud)."""
        self.warnings.clear()
        try:
            self._open_port()
            self._check_servos()
        except PORT_ERRORS as exc:
            self._drop_port()
            raise DeviceError(f"Dynamixel port {self.port_name}: cannot open it: {port_error(exc)}") from None
        except DeviceError:
            self._drop_port()
            raise
        latency = getattr(self._port, "latency_ms", 0.0)
        if latency > 2:
            self._warn(f"the adapter holds bytes back up to {latency:g} ms (USB latency timer): "
                       f"{_latency_advice(self.port_name)} for fast reads")
        fast_ok = all(supports_fast_read(self.models[i], self.firmware.get(i, 0)) for i in self.ids)
        self.mode = "fast" if (fast_ok if self._force_fast is None else self._force_fast) else "sync"
        self.status = Status.CONNECTED

    def _open_port(self) -> None:
        """A fresh PortHandler every time: after an I/O error the SDK's is_using flag
        stays set and every later call would answer COMM_PORT_BUSY."""
        _check_url(self.port_name)
        if self._hold is None:
            self._hold = hold_port(self.port_name)     # PortBusy: another program has it
        port = self._port_class(self.port_name)
        self._port = port
        if not port.setBaudRate(self.baudrate):       # opens the port at that rate
            raise DeviceError(f"Dynamixel port {self.port_name}: {self.baudrate} baud is not a "
                              f"rate the SDK can set")
        self._reads = PositionReads(port, self._ph, self.counters)

    def _check_servos(self) -> None:
        port, ph = self._port, self._ph
        missing = []
        for dxl_id in self.ids:
            model, result, _ = _tries(lambda: ph.ping(port, dxl_id), lambda r: r[1])
            if result == sdk.COMM_SUCCESS:
                self.models[dxl_id] = model
            else:
                missing.append(dxl_id)
        if missing:
            which = f"servo id {missing[0]} does not" if len(missing) == 1 else \
                f"servo ids {', '.join(map(str, missing))} do not"
            raise DeviceError(f"Dynamixel port {self.port_name} at {self.baudrate} baud: {which} "
                              f"answer (check the id, its baud rate and the cable; "
                              f"`puppet scan {self.port_name}` lists what is there)")
        for dxl_id in self.ids:
            # torque off: the performer moves the servo by hand
            result, error = _tries(lambda: ph.write1ByteTxRx(port, dxl_id, ADDR_TORQUE, 0),
                                   lambda r: r[0])
            if result != sdk.COMM_SUCCESS or error & 0x7F:
                self._warn(f"servo id {dxl_id}: could not turn its torque off")
            data, result, _ = _tries(lambda: ph.readTxRx(port, dxl_id, ADDR_FIRMWARE, 4),
                                     lambda r: r[1])        # Firmware (6) .. Return Delay (9)
            if result == sdk.COMM_SUCCESS and len(data) == 4:
                self.firmware[dxl_id] = data[0]
                delay = data[ADDR_RETURN_DELAY - ADDR_FIRMWARE]
                if delay:
                    self._warn(f"servo id {dxl_id}: Return Delay Time is {delay} ({2 * delay} µs); "
                               f"0 reads fastest: `puppet scan {self.port_name} --zero-return-delay` "
                               f"sets it")

    def _warn(self, message: str) -> None:
        if message not in self.warnings:
            self.warnings.append(message)
        log.warning("%s: %s", self.port_name, message)

    def close(self) -> None:
        self._drop_port()
        self.status = Status.CLOSED

    def _drop_port(self) -> None:
        port, self._port = self._port, None
        if port is not None and port.ser is not None:
            try:
                port.closePort()
            except PORT_ERRORS:
                pass
        release_port(self._hold)
        self._hold = None

    # -- reading -----------------------------------------------------------------------

    @property
    def waits(self) -> int:
        """Fast Sync Read cycles since the port was opened that waited out a silence."""
        return self._reads.waits if self._reads is not None else 0

    def read(self, timeout: float) -> Sample | None:
        """One cycle: the positions of all servos (None where one did not answer). None
        when nothing answered, the port is away (then it is reopened every 0.5 s) or closed.
        A cycle waits at most its packet timeout (wire time plus a few ms)."""
        if self.status is Status.CLOSED:
            return None
        deadline = time.monotonic() + timeout
        if self.status is Status.RECONNECTING and not self._try_reopen(deadline):
            return None
        try:
            got = self._cycle(deadline)
        except PORT_ERRORS as exc:
            self._lost(exc)
            return None
        if not got:
            return None
        sample = Sample(time.monotonic(), self._seq, tuple(got.get(i) for i in self.ids))
        self._seq += 1
        self.counters.samples += 1
        return sample

    def _cycle(self, deadline: float) -> dict[int, int]:
        now = time.monotonic()
        ids, probe = self._roster.asked(now)
        if not ids:                       # every servo left out: wait for the next probe
            time.sleep(max(0.0, min(self._roster.probe_at, deadline) - now))
            return {}
        reads = self._reads
        assert reads is not None, "read only while connected"
        # a probe asks everyone: in a Fast Sync Read a silent servo costs nothing
        asked, got = (ids, reads.sync(ids)) if probe and self.mode != "fast" else self._read(reads, ids)
        bench_after = FAST_BENCH_AFTER if self.mode == "fast" else BENCH_AFTER
        for left_out, news in self._roster.update(asked, got, bench_after):
            if left_out:
                self._warn(news)
            else:
                log.info("%s: %s", self.port_name, news)
        return got

    def _read(self, reads: PositionReads, ids: tuple[int, ...]
              ) -> tuple[tuple[int, ...], dict[int, int]]:
        """(the ids this cycle's answers are for, their positions)."""
        if self.mode == "fast":
            answer = reads.fast(ids)
            if answer is not None:
                self.mode, self._fast_proven = "fast", True
                return answer
            if self._fast_proven:
                # a lost reply, or a bus gone quiet: Sync Read would fare no better (and a
                # servo that cannot answer fast still leaves the others' blocks)
                return ids, {}
            # nothing came back from servos never read fast: they may not know it
            self.counters.count("fast_read")
            got = reads.sync(ids)
            if got:
                self.mode = "sync"        # it never worked and Sync Read does: they cannot
                self._warn("the servos do not answer Fast Sync Read: reading with Sync Read")
            return ids, got
        return ids, reads.sync(ids)

    # -- losing the port and finding it again (the rest is devices.port_source) -------

    def _connect(self) -> None:
        self._open_port()


def _latency_advice(port_name: str) -> str:
    if os.name == "nt":
        return (f"set Latency Timer to 1 ms in Device Manager ({port_name}: Properties, "
                f"Port Settings, Advanced)")
    device = os.path.basename(os.path.realpath(port_name))
    return f"write 1 to /sys/bus/usb-serial/devices/{device}/latency_timer"


def _tries(call: Callable[[], Any], result_of: Callable[[Any], int], n: int = 3) -> Any:
    """call() until result_of(its answer) is COMM_SUCCESS, at most n times: one lost or
    garbled packet at open should not make a servo "missing"."""
    for _ in range(n):
        answer = call()
        if result_of(answer) == sdk.COMM_SUCCESS:
            break
    return answer


# -- finding servos --------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Found:
    dxl_id: int
    model_number: int
    firmware: int
    baudrate: int
    return_delay: int | None = None   # Return Delay Time (address 9), 2 µs units; None: unread

    @property
    def model(self) -> str:
        return model_name(self.model_number)


def scan(port: str, bauds: Iterable[int] = SCAN_BAUDS,
         progress: Callable[[int, list[Found] | None], object] | None = None) -> list[Found]:
    """Broadcast ping at each baud rate: every servo that answers, by baud then id, with its
    Return Delay Time. `progress(baud, found_at_that_baud)` is called before each rate is
    tried (found None) and after it. DeviceError when the port cannot be opened."""
    found: list[Found] = []
    with _scan_port(port) as (handler, ph):
        for baud in bauds:
            if progress is not None:
                progress(baud, None)
            _set_baud(handler, port, baud)
            answers, _ = ph.broadcastPing(handler)
            handler.is_using = False
            here = [Found(i, model, fw, baud, _read_return_delay(handler, ph, i))
                    for i, (model, fw) in sorted(answers.items())]
            found += here
            if progress is not None:
                progress(baud, here)
    return found


def zero_return_delay(port: str, servos: Iterable[Found]) -> list[int]:
    """Set each servo's Return Delay Time to 0 (an EEPROM register: torque off first, as it
    is in puppetry); the ids that now read back 0."""
    done = []
    with _scan_port(port) as (handler, ph):
        for f in servos:
            _set_baud(handler, port, f.baudrate)
            _tries(lambda: ph.write1ByteTxRx(handler, f.dxl_id, ADDR_TORQUE, 0), lambda r: r[0])
            _tries(lambda: ph.write1ByteTxRx(handler, f.dxl_id, ADDR_RETURN_DELAY, 0), lambda r: r[0])
            if _read_return_delay(handler, ph, f.dxl_id) == 0:
                done.append(f.dxl_id)
    return done


def _check_url(port: str) -> None:
    """A network port's URL that pyserial would refuse in words of its own (socket://h:1?x)."""
    problem = url_problem(port)
    if problem:
        raise DeviceError(f"Dynamixel port {port}: {problem}")


@contextlib.contextmanager
def _scan_port(port: str) -> Iterator[tuple[BlockingPortHandler, Any]]:
    _check_url(port)
    hold = None
    handler = BlockingPortHandler(port)
    try:
        hold = hold_port(port)                 # a show reading the port is not disturbed
        yield handler, sdk.PacketHandler(2.0)
    except PORT_ERRORS as exc:
        raise DeviceError(f"Dynamixel port {port}: cannot open it: {port_error(exc)}") from None
    finally:
        if handler.ser is not None:
            try:
                handler.closePort()
            except PORT_ERRORS:
                pass
        release_port(hold)


def _set_baud(handler: BlockingPortHandler, port: str, baud: int) -> None:
    if handler.baudrate != baud or handler.ser is None:
        if not handler.setBaudRate(baud):
            raise DeviceError(f"Dynamixel port {port}: {baud} baud is not a rate the SDK can set")



def _read_return_delay(handler: BlockingPortHandler, ph: Any, dxl_id: int) -> int | None:
    value, result, _ = _tries(lambda: ph.read1ByteTxRx(handler, dxl_id, ADDR_RETURN_DELAY), lambda r: r[1])
    handler.is_using = False
    return int(value) if result == sdk.COMM_SUCCESS else None
