"""PositionReads' Fast Sync Read cycle on a pty, the simulated chain's own bytes (untimed)
answering at the other end: the next request is on the line before the reply in hand is
parsed, and the reader gives the CPU up for a moment after writing it — on a pty the
written bytes reach the other end only when the writer's CPU is free."""
from __future__ import annotations

import contextlib
import os
import select
import struct
import threading
import time
import tty
import types

import pytest

from devices import dynamixel_reads
from devices import protocol2 as p2
from devices.dynamixel_port import BlockingPortHandler, QuickPacketHandler
from devices.dynamixel_reads import HAND_OVER_S, PositionReads
from devices.sim.bus import SimDynamixelBus
from devices.source import Counters


class Chain(threading.Thread):
    """The servos at the pty's master end: every read of it is one request, answered at
    once with the simulated bus's bytes."""

    def __init__(self, bus: SimDynamixelBus, master: int) -> None:
        super().__init__(daemon=True)
        self.bus, self.master = bus, master
        self.requests: list[bytes] = []
        self._changed = threading.Condition()
        self._done = threading.Event()

    def run(self) -> None:
        while not self._done.is_set():
            if select.select([self.master], [], [], 0.05)[0]:
                data = os.read(self.master, 4096)
                with self._changed:
                    self.requests.append(data)
                    self._changed.notify_all()
                os.write(self.master, self.bus.process(data))

    def heard(self, n: int) -> list[bytes]:
        """The requests once there are n (a bound of 10 s, for a machine under load)."""
        with self._changed:
            self._changed.wait_for(lambda: len(self.requests) >= n, timeout=10)
            return list(self.requests)

    def stop(self) -> None:
        self._done.set()
        self.join()


class Cycles:
    """What the reads did: the requests the chain had heard at each hand-over sleep, and
    the cycles that timed out (on a loaded machine the chain, a thread of this process,
    can miss a reply's deadline of some 10 ms; each makes the next cycle write afresh)."""

    def __init__(self) -> None:
        self.hand_overs: list[list[bytes]] = []
        self.timeouts = 0

    def written(self) -> int:
        """Requests the reader has written at a hand-over: the one before each reply in
        hand, the first cycle's and one after each timeout."""
        return len(self.hand_overs) + 1 + self.timeouts

    def whole(self, reads: PositionReads, ids: tuple[int, ...], n: int = 3):
        """Yield (asked, positions) of n cycles that came back."""
        for _ in range(50):
            answer = reads.fast(ids)
            if answer is None:
                self.timeouts += 1
                continue
            yield answer
            n -= 1
            if n == 0:
                return
        raise AssertionError(f"{self.timeouts} cycles of 50 timed out: {reads.counters}")


@contextlib.contextmanager
def reads_on_a_pty(ids: tuple[int, ...], cycles: Cycles, monkeypatch):
    """PositionReads through BlockingPortHandler on a pty's slave, the chain on its master;
    each hand-over sleep records the requests the chain has heard by then."""
    bus = SimDynamixelBus()
    for i in ids:
        bus.add_servo(i, firmware=46, position=1000 + i)
    master, slave = os.openpty()
    tty.setraw(master)
    chain = Chain(bus, master)
    chain.start()
    port = BlockingPortHandler(os.ttyname(slave))
    assert port.setBaudRate(1_000_000)

    def sleep(seconds: float) -> None:
        if seconds == HAND_OVER_S:       # the request just written is on the line
            cycles.hand_overs.append(chain.heard(cycles.written() + 1))
        time.sleep(seconds)

    monkeypatch.setattr(dynamixel_reads, "time", types.SimpleNamespace(monotonic=time.monotonic, sleep=sleep))
    try:
        yield PositionReads(port, QuickPacketHandler(), Counters())
    finally:
        port.closePort()
        chain.stop()
        os.close(master)
        os.close(slave)


def fast_sync_read_ids(request: bytes) -> tuple[int, ...]:
    packet = p2.parse_packet(request)
    assert packet.crc_ok and packet.dxl_id == p2.BROADCAST_ID
    assert packet.instruction == p2.FAST_SYNC_READ
    assert struct.unpack_from("<HH", packet.params) == (132, 4)      # Present Position
    return tuple(packet.params[4:])


def test_the_next_request_is_out_before_the_reader_sleeps_and_parses(monkeypatch):
    ids = tuple(range(1, 17))
    cycles = Cycles()
    with reads_on_a_pty(ids, cycles, monkeypatch) as reads:
        for k, (asked, got) in enumerate(cycles.whole(reads, ids), 1):
            assert asked == ids and got.items() <= {i: 1000 + i for i in ids}.items()
            # one hand-over a cycle, after the next request was written: the chain has
            # heard it, a whole Fast Sync Read of every id, before this reply was parsed
            assert len(cycles.hand_overs) == k
            heard = cycles.hand_overs[-1]
            assert len(heard) == cycles.written()
            assert all(fast_sync_read_ids(r) == ids for r in heard)


@pytest.mark.parametrize("n", [1, 2])
def test_a_reply_shorter_on_the_wire_than_ten_hand_overs_is_not_slept_on(n, monkeypatch):
    """1 or 2 servos at 1 Mbps: a reply of 160 or 240 µs; a sleep beside it could keep its
    last byte waiting for the reader, so none."""
    ids = tuple(range(1, n + 1))
    cycles = Cycles()
    with reads_on_a_pty(ids, cycles, monkeypatch) as reads:
        for asked, got in cycles.whole(reads, ids):
            assert asked == ids and got.items() <= {i: 1000 + i for i in ids}.items()
    assert cycles.hand_overs == []
