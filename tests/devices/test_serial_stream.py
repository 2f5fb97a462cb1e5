"""What a serial armature's board says (its "#" lines, a line length that does not fit the
armature file), through pyserial's loop:// port, and a reader that falls behind, over socket://."""
import socket
import struct
import time

import pytest
import serial

from devices.serial_armature import PENDING_MAX, SerialArmature
from devices.serial_protocol import encode_frame
from devices.source import Status


def board(channels):
    port = serial.serial_for_url("loop://", timeout=0.1)
    arm = SerialArmature(port, channels=channels)
    arm.open()
    return arm, port


def drain(arm, timeout=0.2):
    out = []
    while (s := arm.read(timeout)) is not None:
        out.append(s)
    return out


def test_the_firmwares_lines_are_news_once_each_in_order():
    arm, port = board(2)
    port.write(b"#puppet_armature v1 sensor=pot channels=2\n" + encode_frame([1, 2]) + b"# channel 1: no magnet \n")
    assert [s.values for s in drain(arm)] == [(1, 2)]
    assert arm.take_news() == ["firmware: puppet_armature v1 sensor=pot channels=2",
                               "firmware: channel 1: no magnet"]
    assert arm.take_news() == []                       # each said once
    port.write(b"#again\n")
    drain(arm)
    assert arm.take_news() == ["firmware: again"]
    arm.close()


def test_a_burst_of_firmware_lines_keeps_the_last_eight():
    arm, port = board(1)
    port.write(b"".join(b"#line %d\n" % k for k in range(11)) + encode_frame([5]))
    assert [s.values for s in drain(arm)] == [(5,)]
    assert arm.take_news() == [f"firmware: line {k}" for k in range(3, 11)]
    arm.close()


@pytest.mark.parametrize("channels, sent, words", [
    (3, [1, 2], "the board sends 2 values a line; the file has 3 channels"),
    (1, [1, 2], "the board sends 2 values a line; the file has 1 channel"),
    (2, [7], "the board sends 1 value a line; the file has 2 channels"),
])
def test_a_board_sending_another_number_of_values_is_said_after_three_lines(channels, sent, words):
    arm, port = board(channels)
    port.write(encode_frame(range(channels)) + encode_frame(sent) * 2)
    drain(arm)
    assert arm.take_news() == [] and arm.last_error == ""       # two lines could be noise
    port.write(encode_frame(sent))
    drain(arm)
    assert arm.take_news() == [words] and arm.last_error == words
    port.write(encode_frame(sent) * 5)
    drain(arm)
    assert arm.take_news() == []                                # said once, not every line
    assert arm.counters.detail["count"] == 8
    arm.close()


def test_after_good_frames_two_wrong_lines_are_not_yet_a_wrong_board_the_third_is():
    arm, port = board(3)
    port.write(encode_frame([1, 2, 3]))
    drain(arm)                                  # good frames, in a chunk of their own
    port.write(encode_frame([1, 2]) * 2)
    drain(arm)
    assert arm.take_news() == [] and arm.last_error == ""
    port.write(encode_frame([1, 2]))
    drain(arm)
    assert arm.take_news() == ["the board sends 2 values a line; the file has 3 channels"]
    arm.close()


def test_a_board_wrong_from_its_first_line_is_said_after_three_counted_lines():
    arm, port = board(3)
    port.write(encode_frame([1, 2]) * 3)       # the first may be a torn line: forgiven, not counted
    drain(arm)
    assert arm.take_news() == [] and arm.counters.detail == {"count": 2}
    port.write(encode_frame([1, 2]))
    drain(arm)
    assert arm.take_news() == ["the board sends 2 values a line; the file has 3 channels"]
    arm.close()


def test_good_lines_between_wrong_ones_are_not_a_wrong_board():
    arm, port = board(3)
    port.write(encode_frame([1, 2, 3]))
    for _ in range(4):                  # a wrong line now and then, among good ones
        port.write(encode_frame([1, 2]) + encode_frame([1, 2, 3]))
        drain(arm)
    port.write(encode_frame([1, 2]))
    drain(arm)
    assert arm.take_news() == [] and arm.last_error == ""
    assert arm.counters.detail["count"] == 5
    arm.close()


def test_each_reopening_forgives_one_torn_first_line():
    from devices.serial_protocol import LineParser

    parser = LineParser(3, fresh=True)
    for k in (1, 2):                    # the port opened, then opened again after a loss
        assert parser.feed(b"3,456\n" + encode_frame([1, 2, 3])) == [(1, 2, 3)]
        assert parser.skipped == k and parser.dropped == {}
        parser.reset(fresh=True)


def network_armature():
    server = socket.create_server(("127.0.0.1", 0))
    arm = SerialArmature(f"socket://127.0.0.1:{server.getsockname()[1]}", channels=2)
    arm.open()
    peer, _ = server.accept()
    return server, peer, arm


def test_a_quiet_network_armature_is_read_cleanly_when_it_speaks_again():
    server, peer, arm = network_armature()
    try:
        for _ in range(3):
            assert arm.read(0.05) is None               # nothing came: nothing made up
        peer.sendall(encode_frame([4, 5]))
        assert arm.read(5.0).values == (4, 5)
        assert arm.counters.errors == 0 and arm.counters.detail == {}
    finally:
        arm.close()
        peer.close()
        server.close()


def test_a_network_armature_that_hangs_up_says_so():
    server, peer, arm = network_armature()
    try:
        peer.sendall(encode_frame([4, 5]))
        assert arm.read(5.0).values == (4, 5)
        peer.close()
        assert arm.read(0.2) is None                    # less than the wait before reopening
        assert arm.status is Status.RECONNECTING and arm.last_error == "the connection was closed"
    finally:
        arm.close()
        server.close()


def test_a_reader_that_falls_behind_keeps_the_newest_frames_and_counts_the_rest():
    fcntl, termios = pytest.importorskip("fcntl"), pytest.importorskip("termios")   # FIONREAD: not Windows
    server = socket.create_server(("127.0.0.1", 0))
    arm = SerialArmature(f"socket://127.0.0.1:{server.getsockname()[1]}", channels=1)
    arm.open()
    peer, _ = server.accept()
    try:
        extra = 5
        stream = b"".join(encode_frame([k]) for k in range(PENDING_MAX + extra))
        peer.sendall(stream)
        # all of it waiting at the armature's end before the first read, as when the reader
        # was held up: it comes in as one chunk
        deadline = time.monotonic() + 30
        while struct.unpack("i", fcntl.ioctl(arm._socket_fd, termios.FIONREAD, b"\0" * 4))[0] < len(stream):
            assert time.monotonic() < deadline
            time.sleep(0.01)
        got = drain(arm)
        assert [s.values[0] for s in got] == list(range(extra, PENDING_MAX + extra))
        assert [s.seq for s in got] == list(range(PENDING_MAX))
        assert arm.counters.detail == {"overrun": extra}
        assert arm.counters.samples == PENDING_MAX
    finally:
        arm.close()
        peer.close()
        server.close()


def test_wrong_lines_before_a_good_one_are_forgotten_by_the_next_chunk():
    arm, port = board(3)
    port.write(encode_frame([1, 2, 3]))
    drain(arm)
    port.write(encode_frame([1, 2]) * 3 + encode_frame([1, 2, 3]))    # three wrong, then good
    drain(arm)
    port.write(b"#still here\n")
    drain(arm)
    assert arm.take_news() == ["firmware: still here"] and arm.last_error == ""
    arm.close()
