"""Protocol 2.0 on the wire: the CRC, byte stuffing and packet framing the simulated bus
speaks, checked against published vectors and against the official SDK's own code."""
from __future__ import annotations

import pytest
from dynamixel_sdk.protocol2_packet_handler import Protocol2PacketHandler
from hypothesis import given
from hypothesis import strategies as st

from devices import protocol2 as p2

SDK = Protocol2PacketHandler()
# bytes rich in the stuffing pattern and its pieces, so FF FF FD turns up often, and often
# more than once in one body
wire_bytes = st.lists(st.sampled_from([b"\x00", b"\x01", b"\xfd", b"\xff", b"\x55", b"\x84",
                                       b"\xff\xff\xfd"]), max_size=40).map(b"".join)


def sdk_crc(data: bytes) -> int:
    """The official SDK's CRC, not ours: an independent check of the bytes we build."""
    return SDK.updateCRC(0, list(data), len(data))


def test_crc_check_value():
    assert p2.crc16(b"123456789") == 0xFEE8


@given(st.binary(max_size=300))
def test_crc_agrees_with_the_sdk(data):
    assert p2.crc16(data) == SDK.updateCRC(0, list(data), len(data))


@given(st.binary(max_size=100), st.binary(max_size=100))
def test_crc_runs_on_across_pieces(a, b):
    assert p2.crc16(b, p2.crc16(a)) == p2.crc16(a + b)


def test_packets_of_the_protocol_manual():
    # ping id 1, its answer from an XM430-W210 (model 1030, firmware 38), read of 132
    assert p2.build_packet(1, p2.PING).hex(" ") == "ff ff fd 00 01 03 00 01 19 4e"
    assert p2.build_status(1, 0, bytes([0x06, 0x04, 0x26])).hex(" ") == \
        "ff ff fd 00 01 07 00 55 00 06 04 26 65 5d"
    assert p2.build_packet(1, p2.READ, bytes([0x84, 0, 4, 0])).hex(" ") == \
        "ff ff fd 00 01 07 00 02 84 00 04 00 1d 15"


@given(wire_bytes)
def test_stuffing_round_trip(body):
    stuffed = p2.stuff(body)
    assert p2.unstuff(stuffed) == body
    # after stuffing, every FF FF FD is followed by FD: nothing in the body looks like a header
    at = stuffed.find(b"\xff\xff\xfd")
    while at >= 0:
        assert stuffed[at + 3:at + 4] == b"\xfd"
        at = stuffed.find(b"\xff\xff\xfd", at + 4)


def test_a_body_with_the_header_pattern_twice_is_stuffed_twice():
    # a WRITE of goal position 0xFDFFFF00 to id 1, then of 0x01FDFFFF...: two FF FF FD in one body
    params = bytes([0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0xFF, 0xFF, 0xFD, 0x01])
    packet = p2.build_packet(1, p2.WRITE, params)
    assert packet[:8].hex(" ") == "ff ff fd 00 01 0f 00 03"            # LEN 15: 10 + 2 + 3
    assert packet[8:-2].hex(" ") == "74 00 ff ff fd fd 00 ff ff fd fd 01"
    assert packet == _sdk_packet(1, p2.WRITE, params)
    assert sdk_crc(packet[:-2]) == packet[-2] | packet[-1] << 8
    assert p2.parse_packet(packet).params == params
    (got,) = p2.PacketReader().feed(b"\x00\xff" + packet)             # found in a stream, too
    assert got.params == params and got.crc_ok


def _sdk_packet(dxl_id: int, instruction: int, params: bytes) -> bytes:
    """The bytes the SDK's txPacket would write: its addStuffing, header and updateCRC."""
    n = len(params) + 3
    packet = [0xFF, 0xFF, 0xFD, 0x00, dxl_id, n & 0xFF, n >> 8, instruction, *params, 0, 0]
    packet = SDK.addStuffing(packet)
    total = (packet[5] | packet[6] << 8) + 7
    crc = SDK.updateCRC(0, packet, total - 2)
    packet[total - 2:total] = [crc & 0xFF, crc >> 8]
    return bytes(packet[:total])


@given(st.integers(0, 253), st.sampled_from([p2.PING, p2.READ, p2.WRITE, p2.STATUS]), wire_bytes)
def test_packets_are_built_as_the_sdk_builds_them(dxl_id, instruction, params):
    packet = p2.build_packet(dxl_id, instruction, params)
    assert packet == _sdk_packet(dxl_id, instruction, params)
    parsed = p2.parse_packet(packet)
    assert (parsed.dxl_id, parsed.instruction, parsed.params, parsed.crc_ok) == \
        (dxl_id, instruction, params, True)
    # and the SDK's removeStuffing gives the same parameters back -- where it can: it removes
    # in place and looks back at bytes it has already moved, so an FD FD after a removed FD
    # can fool it (params FF FF FD FF FD FD come back as FF FF FD FF FD F8)
    stuffed = packet[8:-2]
    if stuffed.count(b"\xfd\xfd") == stuffed.count(b"\xff\xff\xfd\xfd"):
        unstuffed = bytes(SDK.removeStuffing(list(packet)))
        assert unstuffed[8:8 + len(params)] == params


def test_status_error_and_data():
    status = p2.parse_packet(p2.build_status(7, p2.ERR_ACCESS, b"\x01\x02"))
    assert (status.error, status.data) == (p2.ERR_ACCESS, b"\x01\x02")


def test_a_wrong_crc_is_reported_not_hidden():
    packet = bytearray(p2.build_packet(3, p2.PING))
    packet[-1] ^= 0xFF
    assert p2.parse_packet(bytes(packet)).crc_ok is False


def test_parse_refuses_what_is_not_a_packet():
    with pytest.raises(ValueError):
        p2.parse_packet(b"\x00" * 12)
    with pytest.raises(ValueError):
        p2.parse_packet(p2.build_packet(1, p2.PING)[:-1])


def test_fast_status_blocks_carry_running_crcs():
    blocks = [(0, 3, b"\xa6\x00\x00\x00"), (0, 7, b"\x1f\x08\x00\x00")]
    packet = p2.build_fast_status(blocks)
    assert packet[4] == p2.BROADCAST_ID and packet[7] == p2.STATUS
    assert len(packet) == 8 + 2 * (4 + 4)                        # 8 + N·(L + 4)
    assert packet[:8].hex(" ") == "ff ff fd 00 fe 11 00 55"        # LEN 17 = 1 + 2 (4 + 4)
    assert (packet[8:14], packet[16:22]) == (b"\x00\x03\xa6\x00\x00\x00", b"\x00\x07\x1f\x08\x00\x00")
    assert sdk_crc(packet[:14]) == packet[14] | packet[15] << 8    # first block's CRC
    assert sdk_crc(packet[:-2]) == packet[-2] | packet[-1] << 8    # the packet's own


def _fast_reply(values, silent, hit):
    """A Fast Sync Read reply as the host receives it: the servos in `silent` leave their
    block out; hit maps a servo to (byte index in its block, xor) spoiled on the way."""
    n = len(values)
    line = bytearray(p2.fast_header(n, 4))
    crc = p2.crc16(line)
    for dxl_id, value in enumerate(values, 1):
        if dxl_id in silent:
            continue
        block = bytes((0, dxl_id)) + value.to_bytes(4, "little", signed=True)
        crc = p2.crc16(block, crc)
        block += bytes((crc & 0xFF, crc >> 8))
        crc = p2.crc16(block[-2:], crc)
        if dxl_id in hit:
            at, xor = hit[dxl_id]
            block = block[:at] + bytes((block[at] ^ xor,)) + block[at + 1:]
        line += block
    return bytes(line)


fast_cases = st.integers(2, 16).flatmap(lambda n: st.tuples(
    st.lists(st.integers(-2**31, 2**31 - 1), min_size=n, max_size=n),
    st.sets(st.integers(1, n)),
    st.dictionaries(st.integers(1, n), st.tuples(st.sampled_from([0, 2, 3, 4, 5, 6, 7]),
                                                st.integers(1, 255)), max_size=4)))


@given(fast_cases, st.binary(max_size=6))
def test_fast_reply_blocks_stand_on_their_own(case, noise):
    """Each servo's block of a Fast Sync Read reply is checked by itself: a silent or
    spoiled servo costs only its own value; no spoiled value ever gets through."""
    values, silent, hit = case
    ids = tuple(range(1, len(values) + 1))
    raw = noise + _fast_reply(values, silent, hit)
    got = p2.parse_fast_reply(raw, ids, 4)
    present = [i for i in ids if i not in silent]
    hit_present = {i for i in hit if i not in silent and hit[i][0] != 1}     # byte 1 is the id
    assert {i: int.from_bytes(d, "little", signed=True) for i, d in got.data.items()} == \
        {i: values[i - 1] for i in present if i not in hit}
    assert len(got.bad) == len(hit_present) + len([i for i in hit if i not in silent and hit[i][0] == 1])
    if ids[-1] in present and hit.get(ids[-1], (0,))[0] != 1:
        assert got.ended                                 # the last block is in: stop waiting
    if ids[-1] in silent and all(at != 1 for at, _ in hit.values()):
        assert not got.ended
    if not hit and not silent:
        assert p2.fast_blocks_ok(raw, len(noise), len(ids))
    if hit_present:
        assert not p2.fast_blocks_ok(noise + _fast_reply(values, set(), hit), len(noise), len(ids))


packet_lists = st.lists(st.tuples(st.integers(0, 253), st.sampled_from([p2.PING, p2.READ, p2.STATUS]),
                                  wire_bytes), min_size=1, max_size=5)


@given(packet_lists, st.data())
def test_reader_reassembles_packets_split_anywhere(packets, data):
    stream = b"".join(p2.build_packet(*p) for p in packets)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=8)))
    reader, got = p2.PacketReader(), []
    for a, b in zip([0] + cuts, cuts + [len(stream)]):
        got += reader.feed(stream[a:b])
    assert [(p.dxl_id, p.instruction, p.params) for p in got] == packets
    assert all(p.crc_ok for p in got)


@given(st.binary(max_size=40).filter(lambda g: b"\xff\xff\xfd" not in g), packet_lists)
def test_reader_skips_noise_before_a_header(noise, packets):
    stream = noise + b"".join(p2.build_packet(*p) for p in packets)
    got = p2.PacketReader().feed(stream)
    assert [(p.dxl_id, p.instruction, p.params) for p in got] == packets


def test_reader_skips_a_header_look_alike_with_an_absurd_length():
    noise = b"\xff\xff\xfd\x00\x01\xff\xff"          # LEN 65535: no such packet
    got = p2.PacketReader().feed(noise + p2.build_packet(2, p2.PING))
    assert [(p.dxl_id, p.instruction) for p in got] == [(2, p2.PING)]


# -- the SDK's packet handler with its CRC and stuffing made cheap: the same bytes --------

from dynamixel_sdk import Protocol2PacketHandler  # noqa: E402
from hypothesis import given as _given  # noqa: E402
from hypothesis import strategies as _st  # noqa: E402

from devices.dynamixel_port import QuickPacketHandler  # noqa: E402


@_given(_st.binary(max_size=300), _st.integers(0, 0xFFFF))
def test_quick_crc_is_the_sdks(data, start):
    assert QuickPacketHandler().updateCRC(start, list(data), len(data)) == \
        Protocol2PacketHandler().updateCRC(start, list(data), len(data))


@_given(_st.lists(_st.sampled_from([0xFF, 0xFD, 0x00, 0x01, 0x84]), max_size=40))
def test_quick_stuffing_is_the_sdks(params):
    body = [0x82] + params                          # instruction and parameters
    length = len(body) + 2
    packet = [0xFF, 0xFF, 0xFD, 0x00, 0xFE, length & 0xFF, length >> 8] + body + [0, 0]
    assert QuickPacketHandler().addStuffing(list(packet)) == Protocol2PacketHandler().addStuffing(list(packet))


# -- what the mutation run (tools/mutation.py protocol2) found untested -------------------

def test_long_packets_carry_the_high_byte_of_their_length():
    params = bytes(range(256)) * 2                       # a 512-byte bulk write: LEN 515
    packet = p2.build_packet(2, p2.BULK_WRITE, params)
    assert packet[5:7] == (len(packet) - 7).to_bytes(2, "little") and packet[6] >= 1
    assert packet == _sdk_packet(2, p2.BULK_WRITE, params)
    (got,) = p2.PacketReader().feed(packet)
    assert got.params == params and got.crc_ok
    blocks = [(0, i, bytes(range(40))) for i in range(1, 8)]   # a fast read of 40 bytes from 7
    fast = p2.build_fast_status(blocks)
    assert fast[5] | fast[6] << 8 == len(fast) - 7 == 1 + 7 * 44
    assert sdk_crc(fast[:-2]) == fast[-2] | fast[-1] << 8


def test_the_longest_packet_the_sdk_takes_is_read_and_a_longer_one_is_noise():
    longest = p2.build_packet(1, p2.WRITE, bytes(1024 - 3))       # LEN 1024 = RXPACKET_MAX_LEN
    assert [len(p.raw) for p in p2.PacketReader().feed(longest)] == [1031]
    too_long = bytearray(longest)
    too_long[5:7] = (1025).to_bytes(2, "little")
    reader = p2.PacketReader()
    assert reader.feed(bytes(too_long) + bytes(10) + p2.build_packet(2, p2.PING))[0].dxl_id == 2


def test_a_status_packet_by_default_reports_no_error_and_no_data():
    status = p2.parse_packet(p2.build_status(4))
    assert (status.error, status.data, status.params) == (0, b"", b"\x00")


def test_parse_keeps_the_raw_bytes_and_refuses_a_wrong_header_or_length():
    packet = p2.build_packet(1, p2.READ, bytes([0x84, 0, 4, 0]))
    assert p2.parse_packet(packet).raw == packet
    with pytest.raises(ValueError, match="no FF FF FD 00 header"):
        p2.parse_packet(b"\xfe" + packet[1:])                      # long enough, wrong header
    with pytest.raises(ValueError, match="length field 7 does not match 13 bytes"):
        p2.parse_packet(packet[:-1])


def test_the_reader_counts_the_noise_it_throws_away():
    reader = p2.PacketReader()
    assert reader.feed(b"\x01\x02\x03") == [] and reader.skipped == 3
    assert reader.feed(b"\x04\xff") == [] and reader.skipped == 4      # FF may start a header
    assert reader.feed(b"\xff") == [] and reader.skipped == 4
    ping = p2.build_packet(5, p2.PING)
    assert [p.dxl_id for p in reader.feed(ping[2:])] == [5] and reader.skipped == 4
    look_alike = b"\xff\xff\xfd\x01\x00\x00\x00"                  # FF FF FD, then not 00
    assert reader.feed(look_alike + ping)[0].dxl_id == 5 and reader.skipped == 11
