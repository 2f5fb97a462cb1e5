"""The simulated chain: byte for byte through process(), and through the real
dynamixel-sdk over a pseudo-terminal exactly as it would drive a USB adapter."""
from __future__ import annotations

import contextlib
import os
import struct

import dynamixel_sdk as sdk
import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

from devices import protocol2 as p2
from devices.sim.bus import SimDynamixelBus
from shared import sdk_port_handler, served_apart

IDS = range(1, 17)


def chain(n: int = 16, **servo) -> SimDynamixelBus:
    bus = SimDynamixelBus()
    for i in range(1, n + 1):
        bus.add_servo(i, position=100 * i, **servo)
    return bus


def answers(bus: SimDynamixelBus, dxl_id: int, instruction: int, params: bytes = b"") -> list[p2.Packet]:
    return p2.PacketReader().feed(bus.process(p2.build_packet(dxl_id, instruction, params)))


def read_params(address: int, length: int) -> bytes:
    return struct.pack("<HH", address, length)


# -- byte for byte ---------------------------------------------------------------------

def test_ping_answer_is_the_manuals():
    bus = SimDynamixelBus()
    bus.add_servo(1)                      # XM430-W210, firmware 38
    assert bus.process(bytes.fromhex("fffffd0001030001194e")).hex() == "fffffd000107005500060426655d"


def test_broadcast_ping_answers_every_servo_in_id_order():
    bus = SimDynamixelBus()
    for i in (9, 2, 5):
        bus.add_servo(i, model_number=1060, firmware=46)
    got = answers(bus, p2.BROADCAST_ID, p2.PING)
    assert [(p.dxl_id, p.error, p.data) for p in got] == [(i, 0, b"\x24\x04\x2e") for i in (2, 5, 9)]


def test_read_write_and_the_control_table():
    bus = chain(2)
    (status,) = answers(bus, 2, p2.WRITE, struct.pack("<HB", 65, 1))          # LED on
    assert status.error == 0 and bus.servo(2).get("led") == 1
    (status,) = answers(bus, 2, p2.READ, read_params(0, 11))
    model, fw, dxl_id, baud, delay, drive = struct.unpack("<H4xBBBBB", status.data)
    assert (model, fw, dxl_id, baud, delay, drive) == (1030, 38, 2, 3, 0, 0)


def test_present_position_is_signed_multi_turn_with_drive_mode_and_homing_offset():
    bus = chain(1)
    for ticks in (0, 4095, -1, -123_456, 1_000_000):
        bus.set_position(1, ticks)
        (status,) = answers(bus, 1, p2.READ, read_params(132, 4))
        assert struct.unpack("<i", status.data) == (ticks,)
    bus.set_position(1, 1000)
    answers(bus, 1, p2.WRITE, struct.pack("<HB", 10, 1))                      # reverse mode
    answers(bus, 1, p2.WRITE, struct.pack("<Hi", 20, 50))                     # homing offset
    (status,) = answers(bus, 1, p2.READ, read_params(132, 4))
    assert struct.unpack("<i", status.data) == (-1000 + 50,)


def test_writes_the_servo_refuses():
    bus = chain(1)
    (status,) = answers(bus, 1, p2.WRITE, struct.pack("<Hi", 132, 5))          # read-only
    assert status.error == p2.ERR_ACCESS
    answers(bus, 1, p2.WRITE, struct.pack("<HB", 64, 1))                      # torque on
    (status,) = answers(bus, 1, p2.WRITE, struct.pack("<HB", 9, 0))            # EEPROM
    assert status.error == p2.ERR_ACCESS
    (status,) = answers(bus, 1, p2.READ, read_params(140, 20))                 # past the table
    assert status.error == p2.ERR_ACCESS


def test_reboot_returns_ram_to_power_on_values():
    bus = chain(1)
    answers(bus, 1, p2.WRITE, struct.pack("<HB", 64, 1))
    (status,) = answers(bus, 1, p2.REBOOT)
    assert status.error == 0 and bus.servo(1).get("torque_enable") == 0


def test_writing_the_id_moves_the_servo_and_the_old_id_answers():
    bus = chain(1)
    (status,) = answers(bus, 1, p2.WRITE, struct.pack("<HB", 7, 42))
    assert (status.dxl_id, status.error) == (1, 0)
    assert answers(bus, 1, p2.PING) == []
    assert [p.dxl_id for p in answers(bus, 42, p2.PING)] == [42]


def test_unknown_instruction_gets_the_instruction_error():
    bus = chain(1)
    (status,) = answers(bus, 1, 0x77)
    assert status.error == p2.ERR_INSTRUCTION
    assert answers(bus, p2.BROADCAST_ID, 0x77) == []


def test_bad_crc_gets_the_crc_error_and_a_broadcast_gets_silence():
    bus = chain(1)
    packet = bytearray(p2.build_packet(1, p2.READ, read_params(132, 4)))
    packet[-2] ^= 0x01
    (status,) = p2.PacketReader().feed(bus.process(bytes(packet)))
    assert (status.dxl_id, status.error, status.data) == (1, p2.ERR_CRC, b"")
    broadcast = bytearray(p2.build_packet(p2.BROADCAST_ID, p2.PING))
    broadcast[-1] ^= 0x01
    assert bus.process(bytes(broadcast)) == b""


def test_a_servo_that_is_not_there_stays_silent():
    assert chain(2).process(p2.build_packet(9, p2.PING)) == b""


@settings(max_examples=60)
@given(st.data())
def test_packets_split_across_writes_are_reassembled(data):
    bus = chain(3)
    stream = b"".join([
        p2.build_packet(1, p2.PING),
        p2.build_packet(p2.BROADCAST_ID, p2.SYNC_READ, read_params(132, 4) + bytes([1, 2, 3])),
        p2.build_packet(2, p2.WRITE, struct.pack("<HB", 65, 1)),
        p2.build_packet(3, p2.READ, read_params(0, 3)),
    ])
    whole = chain(3).process(stream)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=10)))
    pieces = [stream[a:b] for a, b in zip([0] + cuts, cuts + [len(stream)])]
    assert b"".join(bus.process(piece) for piece in pieces) == whole
    assert len(p2.PacketReader().feed(whole)) == 1 + 3 + 1 + 1


@given(st.binary(max_size=30).filter(lambda g: b"\xff\xff\xfd" not in g))
def test_noise_before_a_header_is_skipped(noise):
    bus = chain(1)
    assert bus.process(noise + p2.build_packet(1, p2.PING)) == chain(1).process(p2.build_packet(1, p2.PING))


def test_sync_and_bulk_read_answer_in_the_order_asked():
    bus = chain(4)
    got = answers(bus, p2.BROADCAST_ID, p2.SYNC_READ, read_params(132, 4) + bytes([3, 1, 4]))
    assert [(p.dxl_id, struct.unpack("<i", p.data)[0]) for p in got] == [(3, 300), (1, 100), (4, 400)]
    bulk = b"".join(struct.pack("<BHH", i, a, n) for i, a, n in ((2, 132, 4), (4, 7, 1)))
    got = answers(bus, p2.BROADCAST_ID, p2.BULK_READ, bulk)
    assert [(p.dxl_id, p.data) for p in got] == [(2, struct.pack("<i", 200)), (4, b"\x04")]


def test_fast_sync_read_is_one_packet_of_blocks():
    bus = chain(3, firmware=46)
    reply = bus.process(p2.build_packet(p2.BROADCAST_ID, p2.FAST_SYNC_READ,
                                        read_params(132, 4) + bytes([1, 2, 3])))
    assert len(reply) == 8 + 3 * (4 + 4)
    blocks = [reply[8 + 8 * k: 8 + 8 * k + 6] for k in range(3)]
    assert [(b[0], b[1], struct.unpack("<i", b[2:])[0]) for b in blocks] == \
        [(0, 1, 100), (0, 2, 200), (0, 3, 300)]
    crc = sdk.Protocol2PacketHandler().updateCRC(0, list(reply[:-2]), len(reply) - 2)
    assert crc == reply[-2] | reply[-1] << 8                       # the SDK's CRC, not ours


def test_old_firmware_does_not_answer_fast_sync_read():
    bus = chain(3, firmware=38)
    assert bus.process(p2.build_packet(p2.BROADCAST_ID, p2.FAST_SYNC_READ,
                                       read_params(132, 4) + bytes([1, 2, 3]))) == b""


def test_status_return_level_keeps_writes_quiet_but_pings_answered():
    bus = chain(1)
    answers(bus, 1, p2.WRITE, struct.pack("<HB", 68, 0))
    assert answers(bus, 1, p2.WRITE, struct.pack("<HB", 65, 1)) == []
    assert answers(bus, 1, p2.READ, read_params(132, 4)) == []
    assert len(answers(bus, 1, p2.PING)) == 1


def test_faults_drop_corrupt_and_garble():
    bus = chain(3)
    sync = p2.build_packet(p2.BROADCAST_ID, p2.SYNC_READ, read_params(132, 4) + bytes([1, 2, 3]))
    bus.drop_replies(2)
    assert [p.dxl_id for p in p2.PacketReader().feed(bus.process(sync))] == [1, 3]
    bus.clear_faults()
    bus.corrupt_crc(3)
    assert [(p.dxl_id, p.crc_ok) for p in p2.PacketReader().feed(bus.process(sync))] == \
        [(1, True), (2, True), (3, False)]
    bus.clear_faults()
    bus.inject_garbage(b"\x13\x37")
    reply = bus.process(p2.build_packet(1, p2.PING))
    assert reply.startswith(b"\x13\x37") and p2.PacketReader().feed(reply)[0].dxl_id == 1
    assert not bus.process(p2.build_packet(1, p2.PING)).startswith(b"\x13\x37")   # once


def test_follow_plays_a_motion_through_reads():
    bus = chain(2)
    bus.follow(lambda t: {1: -5000, 2: 7})
    got = answers(bus, p2.BROADCAST_ID, p2.SYNC_READ, read_params(132, 4) + bytes([1, 2]))
    assert [struct.unpack("<i", p.data)[0] for p in got] == [-5000, 7]
    bus.follow(None)
    bus.set_position(1, 11)
    (status,) = answers(bus, 1, p2.READ, read_params(132, 4))
    assert struct.unpack("<i", status.data) == (11,)


def test_add_servo_refuses_a_duplicate_id():
    bus = chain(1)
    with pytest.raises(ValueError):
        bus.add_servo(1)


# -- through the real SDK, over a pty ----------------------------------------------------

@contextlib.contextmanager
def sdk_port(bus: SimDynamixelBus, baud: int = 1_000_000):
    with served_apart(bus) as path:
        port = sdk_port_handler(path)
        assert port.setBaudRate(baud)
        try:
            yield port, sdk.PacketHandler(2.0)
        finally:
            port.closePort()


def test_sdk_ping_read_write_over_the_pty():
    bus = chain(16, firmware=46)
    with sdk_port(bus) as (port, ph):
        assert ph.ping(port, 16) == (1030, sdk.COMM_SUCCESS, 0)
        assert ph.ping(port, 17)[1] == sdk.COMM_RX_TIMEOUT
        assert ph.write1ByteTxRx(port, 5, 64, 1) == (sdk.COMM_SUCCESS, 0)
        assert ph.read1ByteTxRx(port, 5, 64) == (1, sdk.COMM_SUCCESS, 0)
        assert ph.write1ByteTxRx(port, 5, 9, 3) == (sdk.COMM_SUCCESS, p2.ERR_ACCESS)  # torque on
        bus.set_position(7, -2)
        value, result, _ = ph.read4ByteTxRx(port, 7, 132)
        assert (result, value) == (sdk.COMM_SUCCESS, 2**32 - 2)      # the SDK reads unsigned


def test_sdk_broadcast_ping_finds_all_sixteen():
    bus = chain(16, firmware=46)
    with sdk_port(bus) as (port, ph):
        found, result = ph.broadcastPing(port)
    assert result == sdk.COMM_SUCCESS and found == {i: [1030, 46] for i in IDS}


@pytest.mark.parametrize("fast", [False, True])
def test_sdk_sync_and_fast_sync_read_of_sixteen(fast):
    bus = chain(16, firmware=46)
    with sdk_port(bus) as (port, ph):
        group = sdk.GroupSyncRead(port, ph, 132, 4)
        for i in IDS:
            group.addParam(i)
        for i in IDS:
            bus.set_position(i, (-1) ** i * 1000 * i)
        result = group.fastSyncRead() if fast else group.txRxPacket()
        assert result == sdk.COMM_SUCCESS
        got = [group.getData(i, 132, 4) for i in IDS]
    assert got == [((-1) ** i * 1000 * i) % 2**32 for i in IDS]


def test_sdk_fast_bulk_read():
    bus = chain(3, firmware=46)
    with sdk_port(bus) as (port, ph):
        group = sdk.GroupBulkRead(port, ph)
        group.addParam(1, 132, 4)
        group.addParam(3, 7, 1)
        assert group.fastBulkRead() == sdk.COMM_SUCCESS
        assert (group.getData(1, 132, 4), group.getData(3, 7, 1)) == (100, 3)


def test_sdk_at_another_baud_hears_nothing():
    bus = chain(2)                          # the servos are set to 1 Mbps
    with sdk_port(bus, 57_600) as (port, ph):
        assert ph.ping(port, 1)[1] == sdk.COMM_RX_TIMEOUT


def test_emulated_wire_timing_still_answers():
    bus = SimDynamixelBus(timing=True)
    for i in IDS:
        bus.add_servo(i, firmware=46, return_delay=10, position=i)
    with sdk_port(bus) as (port, ph):
        group = sdk.GroupSyncRead(port, ph, 132, 4)
        for i in IDS:
            group.addParam(i)
        assert group.fastSyncRead() == sdk.COMM_SUCCESS
        assert [group.getData(i, 132, 4) for i in IDS] == list(IDS)


def test_unplug_and_replug_behind_the_same_path():
    bus = chain(1)
    with served_apart(bus) as path:
        first = os.path.realpath(path)
        port = sdk.PortHandler(path)
        assert port.openPort()
        bus.unplug()
        assert not os.path.exists(path)
        with pytest.raises((serial.SerialException, OSError)):   # the host's I/O now fails
            port.ser.write(p2.build_packet(1, p2.PING))
        port.ser.close()
        bus.replug()
        assert os.path.exists(path)
        again = sdk_port_handler(path)      # a fresh handler: the old one is stuck "in use"
        assert again.openPort()
        ph = sdk.PacketHandler(2.0)
        assert ph.ping(again, 1)[1] == sdk.COMM_SUCCESS
        again.closePort()
    assert first.startswith("/dev/pts/")
