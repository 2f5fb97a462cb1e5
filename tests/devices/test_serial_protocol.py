"""The protocol v1 line parser: what comes out of a byte stream, whatever the stream holds."""
import re
from functools import reduce

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from devices.serial_protocol import (
    CHECKSUM,
    COUNT,
    MAX_LINE,
    NOT_INT,
    TOO_LONG,
    LineParser,
    checksum_hex,
    encode_frame,
    xor8,
)

CH = 16

# An independent reading of the grammar, to tell a garbage line that happens to be a
# valid frame from one that is not.
FRAME_RE = re.compile(rb"(-?[0-9]+(?:,-?[0-9]+)*)(?:\*([0-9A-Fa-f]{2}))?\r?")

frames16 = st.lists(st.tuples(*[st.integers(-5000, 70000)] * CH), max_size=20)


def is_frame(line: bytes, channels: int) -> bool:
    m = FRAME_RE.fullmatch(line)
    if not m or len(line.rstrip(b"\r")) > MAX_LINE:
        return False
    if m.group(2) is not None and int(m.group(2), 16) != reduce(lambda a, b: a ^ b, m.group(1), 0):
        return False
    return m.group(1).count(b",") + 1 == channels


def feed_in_chunks(parser, data, cuts):
    out, start = [], 0
    for cut in sorted(c % (len(data) + 1) for c in cuts) + [len(data)]:
        out += parser.feed(data[start:cut])
        start = max(start, cut)
    return out


def test_checksum_is_the_xor_of_the_bytes_before_the_star():
    assert checksum_hex(b"GPGGA,123") == b"%02X" % reduce(lambda a, b: a ^ b, b"GPGGA,123")
    assert LineParser().feed(b"1,2,3*" + checksum_hex(b"1,2,3") + b"\r\n") == [(1, 2, 3)]
    assert LineParser().feed(b"1,2,3*" + checksum_hex(b"1,2,3").lower() + b"\n") == [(1, 2, 3)]


@given(st.binary(max_size=600))
def test_xor8_matches_a_byte_loop(data):
    assert xor8(data) == reduce(lambda a, b: a ^ b, data, 0)


def test_each_kind_of_bad_line_is_dropped_and_counted():
    p = LineParser(channels=3)
    stream = (b"1,2,3\n"
              b"1,2,3*00\n"            # wrong checksum
              b"1,2,3*4\n"             # one hex digit
              b"1,2\n"                 # too few values
              b"1,2,3,4\n"             # too many
              b"1,x,3\n" b"1, 2,3\n" b"1,+2,3\n" b"1,2_0,3\n" b"1,,3\n" b"1,2-,3\n"
              + b"9" * (MAX_LINE + 1) + b"\n"
              + b"4,5,6\r\n")
    assert p.feed(stream) == [(1, 2, 3), (4, 5, 6)]
    assert p.dropped == {CHECKSUM: 2, COUNT: 2, NOT_INT: 6, TOO_LONG: 1}


def test_info_lines_are_kept_not_framed_and_blank_lines_ignored():
    p = LineParser()
    assert p.feed(b"#puppet_armature v1 channels=3\r\n\r\n\n1,2,3\n#rate=200\n") == [(1, 2, 3)]
    assert list(p.info) == ["puppet_armature v1 channels=3", "rate=200"]
    assert p.dropped == {}


def test_the_first_good_frame_fixes_the_count():
    p = LineParser()
    assert p.feed(b"1,2\n1,2,3\n3,4\n") == [(1, 2), (3, 4)]
    assert p.channels == 2 and p.dropped == {COUNT: 1}


def test_an_over_long_line_is_dropped_whole_even_across_chunks():
    p = LineParser(channels=2)
    assert p.feed(b"1,2\n" + b"7," * 100) == [(1, 2)]
    assert p.feed(b"7," * 100) == []             # still inside the long line: nothing kept
    assert p.feed(b"7," * 100) == []
    assert p.feed(b"7,7\n3,4\n") == [(3, 4)]      # its tail is not mistaken for a frame
    assert p.feed(b"5,6\n") == [(5, 6)]           # and the stream goes on after it
    assert p.dropped == {TOO_LONG: 1}
    assert len(p._buf) == 0


def test_a_line_of_exactly_the_limit_passes():
    body = b",".join([b"1"] * 100)
    body = body + b"," + b"1" * (MAX_LINE - len(body) - 4)
    line = body + b"*" + checksum_hex(body)
    assert len(line) == MAX_LINE
    assert len(LineParser().feed(line + b"\r\n")) == 1


def test_the_longest_line_is_kept_while_its_newline_is_on_its_way_and_a_longer_one_counted_at_once():
    body = b"0" * (MAX_LINE - 6) + b"1,2"
    line = body + b"*" + checksum_hex(body)
    assert len(line) == MAX_LINE
    p = LineParser(channels=2)
    assert p.feed(line + b"\r") == [] and p.feed(b"\n") == [(1, 2)]     # "\r" then "\n" a read later
    assert p.feed(b"1" * (MAX_LINE + 2)) == [] and p.dropped == {TOO_LONG: 1}   # said before its end


def test_a_firmware_line_that_is_not_utf8_is_kept_readable():
    p = LineParser(channels=1)
    assert p.feed(b"#board \xff\xfe v2\n5\n") == [(5,)]
    assert list(p.info) == ["board \ufffd\ufffd v2"]


def test_a_checksum_that_is_not_one_is_a_checksum_error():
    body = b"1,2*ab"
    p = LineParser(channels=2)
    assert p.feed(body + b"*" + checksum_hex(body) + b"\n"   # two stars: the first starts the checksum
                  + b"*7f\n"                                   # a checksum alone
                  + b"1,2*zz\n"                                # not hex
                  + b"1,2\n") == [(1, 2)]
    assert p.dropped == {CHECKSUM: 3}


def test_a_torn_line_spoils_only_itself():
    p = LineParser(channels=3)
    assert p.feed(encode_frame([1, 2, 3])[:5] + encode_frame([4, 5, 6]) + encode_frame([7, 8, 9])) \
        == [(7, 8, 9)]
    assert sum(p.dropped.values()) == 1


def test_a_fresh_stream_trusts_its_first_line_only_with_a_checksum():
    # A port opened mid-stream: "4,56" may be the tail of "1234,56".
    p = LineParser(channels=2, fresh=True)
    assert p.feed(b"4,56\n1,2\n") == [(1, 2)]
    assert p.skipped == 1 and p.dropped == {}
    p = LineParser(fresh=True)
    assert p.feed(encode_frame([4, 56]) + b"1,2\n") == [(4, 56), (1, 2)]
    assert p.skipped == 0


@settings(max_examples=300)
@given(frames16, st.data())
def test_garbage_lines_between_frames_never_make_a_frame(frames, data):
    """Any bytes, cut into lines and interleaved with valid frames: exactly the valid
    frames come out, in order, however the stream is chunked."""
    garbage = data.draw(st.lists(st.lists(st.binary(max_size=300), max_size=3), min_size=len(frames) + 1,
                                 max_size=len(frames) + 1))
    stream = b""
    for i, lines in enumerate(garbage):
        for line in lines:
            for piece in line.split(b"\n"):
                assume(not is_frame(piece, CH))
            stream += line + b"\n"
        if i < len(frames):
            stream += encode_frame(frames[i], checksum=data.draw(st.booleans()))
    cuts = data.draw(st.lists(st.integers(0, 10**6), max_size=8))
    assert feed_in_chunks(LineParser(channels=CH), stream, cuts) == frames


@given(frames16, st.lists(st.integers(0, 10**6), max_size=10))
def test_chunking_never_changes_the_frames(frames, cuts):
    stream = b"".join(encode_frame(f) for f in frames)
    assert feed_in_chunks(LineParser(), stream, cuts) == frames


@given(frames16, st.data())
def test_any_corrupted_checksummed_frame_is_never_passed_on_as_another(frames, data):
    """Flip bits inside a frame's values: with its checksum the change is caught."""
    assume(frames)
    i = data.draw(st.integers(0, len(frames) - 1))
    good = encode_frame(frames[i])
    pos = data.draw(st.integers(0, good.index(b"*") - 1))
    bit = data.draw(st.integers(0, 7))
    bad = bytearray(good)
    bad[pos] ^= 1 << bit
    assume(b"\n" not in bad[:-1])
    stream = b"".join(encode_frame(f) for f in frames[:i]) + bytes(bad) + \
        b"".join(encode_frame(f) for f in frames[i + 1:])
    assert LineParser(channels=CH).feed(stream) == frames[:i] + frames[i + 1:]
