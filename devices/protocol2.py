"""Dynamixel Protocol 2.0 as it travels on the wire: CRC-16, byte stuffing, building and
parsing packets. The simulated bus (devices.sim.bus) speaks through it and the tests check
it against the official SDK; the live reader itself talks through dynamixel-sdk.

Packet: FF FF FD 00 | ID | LEN_L LEN_H | INST | params | CRC_L CRC_H, LEN = len(params) + 3
after stuffing. A status packet has INST 0x55 and its first parameter is the error byte."""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC
MAX_PACKET = 1024          # the SDK's RXPACKET_MAX_LEN: longer LEN fields are line noise

# instructions
PING, READ, WRITE, REG_WRITE, ACTION, FACTORY_RESET = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
REBOOT, CLEAR, STATUS = 0x08, 0x10, 0x55
SYNC_READ, SYNC_WRITE, FAST_SYNC_READ = 0x82, 0x83, 0x8A
BULK_READ, BULK_WRITE, FAST_BULK_READ = 0x92, 0x93, 0x9A

# error numbers carried in bits 0-6 of a status packet's error byte; bit 7 is the
# hardware alert ("read Hardware Error Status")
ERR_RESULT_FAIL, ERR_INSTRUCTION, ERR_CRC = 1, 2, 3
ERR_DATA_RANGE, ERR_DATA_LENGTH, ERR_DATA_LIMIT, ERR_ACCESS = 4, 5, 6, 7
ERR_ALERT = 0x80

_STUFF_FROM, _STUFF_TO = b"\xff\xff\xfd", b"\xff\xff\xfd\xfd"


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


def _crc_table2(table: tuple[int, ...]) -> list[int]:
    """The state after two bytes: the register is 16 bits wide, so two bytes b0 b1 from
    state c give table2[c ^ (b0 << 8 | b1)], half the steps of the byte table."""
    one = np.array(table, dtype=np.uint32)
    hi = one[np.arange(65536, dtype=np.uint32) >> 8]
    table2: list[int] = (((hi << 8) & 0xFFFF)
                         ^ one[(hi >> 8) ^ (np.arange(65536, dtype=np.uint32) & 0xFF)]).tolist()
    return table2


_CRC_TABLE = _crc_table()
_CRC_TABLE2 = _crc_table2(_CRC_TABLE)


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16/BUYPASS: polynomial 0x8005, initial value 0, no reflection, no final xor."""
    table2 = _CRC_TABLE2
    for word in struct.unpack_from(f">{len(data) // 2}H", data):
        crc = table2[crc ^ word]
    if len(data) & 1:
        crc = ((crc << 8) & 0xFFFF) ^ _CRC_TABLE[(crc >> 8) ^ data[-1]]
    return crc


def stuff(body: bytes) -> bytes:
    """Insert an extra FD after every FF FF FD, so the body never looks like a header.
    The pattern cannot overlap itself (it starts with FF and ends with FD), so one
    left-to-right replace is exactly the protocol's rule."""
    return body.replace(_STUFF_FROM, _STUFF_TO)


def unstuff(body: bytes) -> bytes:
    """Inverse of stuff() for any body stuff() produced."""
    return body.replace(_STUFF_TO, _STUFF_FROM)


def build_packet(dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction (or status) packet, stuffed, with its CRC."""
    body = stuff(bytes((instruction,)) + bytes(params))
    length = len(body) + 2
    head = HEADER + bytes((dxl_id, length & 0xFF, length >> 8))
    packet = head + body
    crc = crc16(packet)
    return packet + bytes((crc & 0xFF, crc >> 8))


def build_status(dxl_id: int, error: int = 0, params: bytes = b"") -> bytes:
    return build_packet(dxl_id, STATUS, bytes((error,)) + bytes(params))


def build_fast_status(blocks: list[tuple[int, int, bytes]]) -> bytes:
    """The one status packet a fast sync/bulk read gets: id FE, then per servo in turn
    ERR ID DATA CRC, where each CRC covers the whole packet up to the end of its block
    (the last block's CRC is the packet's own). Not byte-stuffed: each servo appends
    its block behind the previous one, and the SDK parses it at fixed offsets without
    removing stuffing (protocol2_packet_handler.rxPacket with fast_option)."""
    length = 1 + sum(len(data) + 4 for _, _, data in blocks)
    packet = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, STATUS)))
    crc = crc16(packet)
    for error, dxl_id, data in blocks:
        block = bytes((error, dxl_id)) + bytes(data)
        crc = crc16(block, crc)               # the CRC runs on: no need to start over
        packet += block + bytes((crc & 0xFF, crc >> 8))
        crc = crc16(packet[-2:], crc)
    return bytes(packet)


@dataclass(frozen=True, slots=True)
class Packet:
    dxl_id: int
    instruction: int
    params: bytes              # unstuffed; for a status packet params[0] is the error byte
    crc_ok: bool = True
    raw: bytes = b""           # the bytes as they came off the wire

    @property
    def error(self) -> int:
        return self.params[0] if self.instruction == STATUS and self.params else 0

    @property
    def data(self) -> bytes:
        """A status packet's parameters after the error byte."""
        return self.params[1:] if self.instruction == STATUS else self.params


def parse_packet(raw: bytes) -> Packet:
    """One whole packet (header to CRC) -> Packet; ValueError if it is not one."""
    if len(raw) < 10 or raw[:4] != HEADER:
        raise ValueError("not a Protocol 2.0 packet: no FF FF FD 00 header")
    length = raw[5] | raw[6] << 8
    if len(raw) != 7 + length or length < 3:
        raise ValueError(f"packet length field {length} does not match {len(raw)} bytes")
    crc_ok = crc16(raw[:-2]) == (raw[-2] | raw[-1] << 8)
    return Packet(raw[4], raw[7], unstuff(raw[8:-2]), crc_ok, bytes(raw))


class PacketReader:
    """Reassembles packets from a byte stream that arrives in arbitrary pieces, skipping
    whatever is not a packet (line noise, a torn packet, an echo). feed() returns the
    packets completed by the new bytes, including those whose CRC is wrong (crc_ok=False):
    the servo answers those with the CRC error."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.skipped = 0              # bytes thrown away while hunting for a header

    def reset(self) -> None:
        self._buf.clear()

    def feed(self, data: bytes) -> list[Packet]:
        buf = self._buf
        buf += data
        out: list[Packet] = []
        while True:
            start = buf.find(HEADER[:3])
            if start < 0:
                keep = 2 if buf.endswith(b"\xff\xff") else 1 if buf.endswith(b"\xff") else 0
                self._skip(len(buf) - keep)
                return out
            self._skip(start)
            if len(buf) < 7:
                return out
            length = buf[5] | buf[6] << 8
            if buf[3] != 0x00 or not 3 <= length <= MAX_PACKET:
                self._skip(1)                 # FF FF FD that is not a header: look further
                continue
            if len(buf) < 7 + length:
                return out
            out.append(parse_packet(bytes(buf[:7 + length])))
            del buf[:7 + length]

    def _skip(self, n: int) -> None:
        if n:
            del self._buf[:n]
            self.skipped += n


@dataclass(slots=True)
class FastBlocks:
    """What one Fast Sync Read reply told, servo by servo (parse_fast_reply)."""
    data: dict[int, bytes]        # id -> its data, for the blocks whose CRC is right and error 0
    bad: list[int]                # ids whose block arrived with a wrong CRC (or a garbled id)
    errors: list[int]             # ids that answered with an error number
    ended: bool                   # the last id's block is in: nothing more will come


def fast_header(n: int, length: int) -> bytes:
    """The 8 bytes a Fast Sync Read reply of n blocks of `length` data bytes starts with."""
    size = 1 + n * (length + 4)
    return HEADER + bytes((BROADCAST_ID, size & 0xFF, size >> 8, STATUS))


def fast_blocks_ok(raw: bytes, at: int, n: int) -> bool:
    """Whether the n blocks of 4 data bytes after the header at `at` all carry the CRC
    their servo computed: the common case, checked in one pass of the two-byte table
    (the whole-reply CRC alone would not do: a servo that heard a bad byte on the line
    runs its CRC on over it). Blocks are 8 bytes, so every field falls on a word."""
    table2, crc = _CRC_TABLE2, crc16(raw[at:at + 8])
    words = iter(struct.unpack_from(f">{4 * n}H", raw, at + 8))
    for w0, w1, w2, w3 in zip(words, words, words, words):
        crc = table2[table2[table2[crc ^ w0] ^ w1] ^ w2]
        if crc != ((w3 & 0xFF) << 8 | w3 >> 8):
            return False
        crc = table2[crc ^ w3]
    return True


def parse_fast_reply(raw: bytes, ids: tuple[int, ...], length: int) -> FastBlocks:
    """Every block of a Fast Sync Read reply that can be trusted, each on its own.

    A block is ERR ID DATA CRC, and its CRC covers the packet from the header to the
    end of its data as its servo heard the line, so one block can be checked without
    the others being right: the CRC state before it is the previous block's CRC run on
    over that CRC's own two bytes. When the previous block was bad, that state is one of
    a few: its stated CRC was right (its data was hit), the CRC its data gives was right
    (its CRC bytes were hit), or the servos heard the same bad bytes the host did.
    A silent servo leaves its block out and the next one follows directly (the reply is
    shorter than its LEN field says); a block whose id is not the one expected next is
    garbled, and counts as the next id's bad block."""
    out = FastBlocks({}, [], [], False)
    header = fast_header(len(ids), length)
    at = raw.find(header)
    if at < 0:
        return out
    index = {dxl_id: k for k, dxl_id in enumerate(ids)}
    states, pos, k, size = [crc16(header)], at + 8, 0, length + 4
    while pos + size <= len(raw) and k < len(ids):
        block = raw[pos:pos + size]
        stated, body = block[-2] | block[-1] << 8, block[:-2]
        ran = [crc16(body, s) for s in states]
        if stated in ran and block[1] in index:
            k = index[block[1]]                     # the CRC vouches for the id byte
            if block[0] & 0x7F:
                out.errors.append(ids[k])
            else:
                out.data[ids[k]] = body[2:]
            states = [crc16(block[-2:], stated)]
        else:
            # its id, if that is one still to come; else a garbled id: the next servo's
            if index.get(block[1], -1) >= k:
                k = index[block[1]]
            out.bad.append(ids[k])
            states = list(dict.fromkeys([crc16(block[-2:], stated)]
                                        + [crc16(bytes((c & 0xFF, c >> 8)), c) for c in ran]
                                        + [crc16(block[-2:], c) for c in ran]))[:8]
        k += 1
        pos += size
    out.ended = k >= len(ids)
    return out
