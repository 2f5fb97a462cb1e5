"""SerialArmature through real pyserial ports: loop:// and a pty standing in for a USB cable."""
import os
import re
import termios
import threading
import time

import numpy as np
import pytest
import serial
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from devices.errors import DeviceError
from devices.port_source import REOPEN_INTERVAL, PortSource, port_error
from devices.serial_armature import SerialArmature
from devices.serial_protocol import encode_frame
from devices.source import Status

FOUR_VALUES = re.compile(rb"-?[0-9]+(,-?[0-9]+){3}(\*..)?\r?")


def read_all(arm, timeout=0.2):
    out = []
    while (s := arm.read(timeout)) is not None:
        out.append(s)
    return out


@pytest.fixture
def loop():
    port = serial.serial_for_url("loop://", timeout=0.1)
    arm = SerialArmature(port, channels=("neck", "elbow_l", "knee_r"))
    arm.open()
    yield arm, port
    arm.close()


def test_frames_come_out_as_samples_in_order(loop):
    arm, port = loop
    port.write(encode_frame([1, 2, 3]) + encode_frame([4, 5, 6]) + encode_frame([7, 8, 9], checksum=False))
    samples = read_all(arm)
    assert [s.values for s in samples] == [(1, 2, 3), (4, 5, 6), (7, 8, 9)]
    assert [s.seq for s in samples] == [0, 1, 2]
    assert all(s.t <= time.monotonic() for s in samples)
    assert arm.counters.samples == 3 and arm.counters.errors == 0
    assert arm.status is Status.CONNECTED


def test_bad_lines_are_counted_by_kind_and_reading_goes_on(loop):
    arm, port = loop
    port.write(encode_frame([1, 2, 3]) + b"1,2,3*00\n" + b"1,2\n" + b"x" * 300 + b"\n"
               + b"#firmware v1\n" + b"1,q,3\n" + encode_frame([4, 5, 6]))
    assert [s.values for s in read_all(arm)] == [(1, 2, 3), (4, 5, 6)]
    assert arm.counters.detail == {"checksum": 1, "count": 1, "too_long": 1, "not_int": 1}
    assert arm.counters.errors == 4
    assert list(arm.info) == ["firmware v1"]


def test_read_waits_at_most_its_timeout_and_returns_none():
    arm = SerialArmature("loop://", channels=2)
    arm.open()
    try:
        t0 = time.monotonic()
        assert arm.read(0.05) is None
        assert time.monotonic() - t0 < 5          # returned, did not hang
        arm.port.write(b"1,")                      # half a frame is not a sample yet
        assert arm.read(0.05) is None
        arm.port.write(b"2*" + encode_frame([1, 2])[4:6] + b"\n")
        assert arm.read(0.5).values == (1, 2)
    finally:
        arm.close()
    assert arm.status is Status.CLOSED and arm.read(0.01) is None


def test_channel_count_and_names_come_from_the_first_good_frame():
    arm = SerialArmature("loop://")
    arm.open()
    arm.port.write(encode_frame([5, 6, 7, 8]) + encode_frame([1, 2]))
    assert [s.values for s in read_all(arm)] == [(5, 6, 7, 8)]
    assert arm.channels == ("ch0", "ch1", "ch2", "ch3")
    assert arm.counters.detail == {"count": 1}
    arm.close()


def test_a_read_that_does_not_wait_gets_a_frame_already_there(loop):
    arm, port = loop
    port.write(encode_frame([1, 2, 3]) + encode_frame([4, 5, 6]))
    assert arm.read(0.0).values == (1, 2, 3) and arm.read(0.0).values == (4, 5, 6)


def test_channel_names_from_the_armature_file_stay_once_frames_come(loop):
    arm, port = loop
    port.write(encode_frame([1, 2, 3]))
    assert [s.values for s in read_all(arm)] == [(1, 2, 3)]
    assert arm.channels == ("neck", "elbow_l", "knee_r")


def test_an_armature_on_a_port_already_open_is_named_by_that_port(loop):
    arm, _ = loop
    assert arm.address == "loop://" and arm.port_label == "serial port loop://"


def test_a_channel_count_names_the_channels_and_holds_from_the_first_line():
    arm = SerialArmature("loop://", channels=2)
    assert arm.channels == ("ch0", "ch1")
    arm.open()
    # the first line may be torn (it goes silently); the next of 3 values is wrong all the same
    arm.port.write(encode_frame([1, 2, 3]) * 2 + encode_frame([4, 5]))
    assert [s.values for s in read_all(arm)] == [(4, 5)]
    assert arm.counters.detail == {"count": 1}
    arm.close()


def test_the_port_is_opened_at_the_armature_files_baud():
    arm = SerialArmature("loop://", channels=1, baudrate=57600)
    arm.open()
    assert arm.port.baudrate == 57600
    arm.close()


@pytest.mark.parametrize("url, words", [
    ("socket://localhost", "no port"), ("/nonexistent/ttyACM0", "cannot open it"),
    ("loop://?x", "not a port name or a URL pyserial understands (socket://HOST:PORT, loop://, a device path)"),
])
def test_a_port_that_cannot_be_opened_stays_closed_and_reads_nothing(url, words):
    arm = SerialArmature(url, channels=1)
    with pytest.raises(DeviceError) as err:
        arm.open()
    assert str(err.value).startswith(f"serial port {url}: ") and words in str(err.value)
    assert arm.status is Status.CLOSED and arm.read(0.01) is None and arm.status is Status.CLOSED
    assert arm.counters.detail == {}


def test_news_not_taken_keeps_the_last_64(loop):
    arm, port = loop
    for k in range(70):
        port.write(b"#line %d\n" % k)
        read_all(arm, 0.01)
    assert arm.take_news() == [f"firmware: line {k}" for k in range(6, 70)]


def test_an_absent_port_is_a_device_error_naming_it(tmp_path):
    missing = str(tmp_path / "ttyACM9")
    with pytest.raises(DeviceError, match=f"serial port {missing}: cannot open it: No such file"):
        SerialArmature(missing).open()
    with pytest.raises(DeviceError, match="socket://127.0.0.1:9"):
        SerialArmature("socket://127.0.0.1:9").open()


@settings(max_examples=25, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(*[st.integers(0, 4095)] * 4), max_size=8),
       st.lists(st.binary(max_size=40), min_size=9, max_size=9))
def test_garbage_through_the_port_never_makes_a_sample(frames, garbage):
    for g in garbage:
        for piece in g.split(b"\n"):
            assume(not FOUR_VALUES.fullmatch(piece))   # a garbage line that is a frame is a frame
    port = serial.serial_for_url("loop://", timeout=0.1)
    arm = SerialArmature(port, channels=4)
    arm.open()
    stream = b""
    for g, f in zip(garbage, frames + [None]):
        stream += g + b"\n" + (encode_frame(f) if f is not None else b"")
    port.write(stream)
    assert [s.values for s in read_all(arm, 0.05)] == frames
    arm.close()


# -- a pty: the port vanishes (cable pulled) and comes back -----------------------------

class FakeUsb:
    """A pty behind a stable name, like /dev/serial/by-id/…: unplug() closes the device
    side; plug() makes a new pty and points the name at it."""

    def __init__(self, path):
        self.path = str(path)
        self.master = None
        self.plug()

    def plug(self):
        self.master, slave = os.openpty()
        target = os.ttyname(slave)
        os.close(slave)
        tmp = self.path + ".new"
        os.symlink(target, tmp)
        os.replace(tmp, self.path)

    def unplug(self):
        os.close(self.master)
        self.master = None

    def send(self, data):
        os.write(self.master, data)

    def close(self):
        if self.master is not None:
            self.unplug()


@pytest.fixture
def usb(tmp_path):
    dev = FakeUsb(tmp_path / "ttyACM0")
    yield dev
    dev.close()


def wait_for(predicate, arm, limit=5.0):
    t0 = time.monotonic()
    while not predicate():
        assert time.monotonic() - t0 < limit, "gave up waiting"
        arm.read(0.05)


def reading(usb):
    """A two-channel armature on the fake USB port, its first frame read."""
    arm = SerialArmature(usb.path, channels=2)
    arm.open()
    usb.send(encode_frame([1, 2]))
    assert arm.read(1.0).values == (1, 2)
    return arm


def test_a_vanished_port_reconnects_by_itself(usb, caplog):
    arm = reading(usb)
    usb.unplug()
    wait_for(lambda: arm.status is Status.RECONNECTING, arm)    # read() never raised
    assert arm.counters.detail.get("disconnect") == 1
    # why, in words, for the HUD and the terminal: one warning naming the port
    assert arm.last_error and "could not open port" not in arm.last_error
    (lost,) = [r.getMessage() for r in caplog.records if "lost the port" in r.getMessage()]
    assert lost == f"serial port {usb.path}: lost the port ({arm.last_error}); reopening every 0.5 s"
    for _ in range(3):
        assert arm.read(0.05) is None                           # still away: no sample, no error
    usb.plug()
    wait_for(lambda: arm.status is Status.CONNECTED, arm)
    assert arm.counters.reconnects == 1
    usb.send(encode_frame([3, 4]) + encode_frame([5, 6]))
    got = [s for s in read_all(arm, 0.5)]
    assert [s.values for s in got] == [(3, 4), (5, 6)]
    assert [s.seq for s in got] == [1, 2]                      # numbering goes on
    arm.close()


def test_opening_mid_stream_drops_the_torn_first_line_silently(usb):
    arm = SerialArmature(usb.path, channels=3)
    arm.open()
    usb.send(b"3,456\n" + encode_frame([1, 2, 3]))     # the tail of "12,3,456"
    assert [s.values for s in read_all(arm, 0.5)] == [(1, 2, 3)]
    assert arm.counters.errors == 0
    arm.close()


def test_a_cable_out_for_two_seconds_comes_back(usb):
    arm = reading(usb)
    usb.unplug()
    os.remove(usb.path)                       # unplugged: the name goes, as /dev/ttyACM0 does
    out_until = time.monotonic() + 2.0        # four reopen attempts fail meanwhile
    while time.monotonic() < out_until:
        assert arm.read(0.05) is None
        assert arm.status is not Status.CLOSED, "gave up on the port"
    assert arm.status is Status.RECONNECTING
    assert "No such file" in arm.last_error   # why, in words, for the HUD
    assert arm.counters.detail.get("disconnect") == 1 and arm.counters.reconnects == 0
    usb.plug()
    wait_for(lambda: arm.status is Status.CONNECTED, arm)
    usb.send(encode_frame([3, 4]))
    assert arm.read(1.0).values == (3, 4)
    assert arm.counters.reconnects == 1 and arm.counters.detail.get("disconnect") == 1
    arm.close()


def test_unplugged_twice_it_comes_back_twice_and_says_so(usb, caplog):
    arm = reading(usb)
    for k in (1, 2):
        usb.unplug()
        wait_for(lambda: arm.status is Status.RECONNECTING, arm)
        usb.plug()
        wait_for(lambda: arm.status is Status.CONNECTED, arm)
        assert (arm.counters.reconnects, arm.counters.detail["disconnect"]) == (k, k)
    back = [r.getMessage() for r in caplog.records if "back" in r.getMessage()]
    assert back == [f"serial port {usb.path}: port is back"] * 2
    arm.close()


class CableOut(PortSource):
    """A port that stays away: every attempt to reopen it fails, and is timed."""
    port_label = "test port"

    def __init__(self):
        super().__init__()
        self.attempts = []

    def _connect(self):
        self.attempts.append(time.monotonic())
        raise FileNotFoundError(2, "No such file or directory")

    def _drop_port(self):
        pass


def test_a_port_that_stays_away_is_tried_again_every_half_second_not_in_a_busy_loop():
    src = CableOut()
    lost_at = time.monotonic()
    src._lost(OSError(5, "Input/output error"))
    assert src.last_error == "Input/output error" and src.status is Status.RECONNECTING
    while time.monotonic() < lost_at + 1.3:
        assert src._try_reopen(time.monotonic() + 0.05) is False
    gaps = np.diff([lost_at] + src.attempts)
    assert 1 <= len(src.attempts) <= 2 and np.all(gaps >= REOPEN_INTERVAL - 0.01)
    assert src.status is Status.RECONNECTING and src.last_error == "No such file or directory"


def test_port_errors_are_said_in_words():
    try:
        serial.Serial("/dev/ttyNOWHERE9")
    except serial.SerialException as exc:
        assert port_error(exc) == "No such file or directory"     # not pyserial's repetition
    assert port_error(termios.error(5, "Input/output error")) == "Input/output error"
    assert port_error(serial.SerialException("device reports readiness to read\n    but returned no data")) \
        == "device reports readiness to read but returned no data"
    assert port_error(serial.SerialException()) == "SerialException"    # no message: its kind


def test_read_waits_for_a_frame_that_is_on_its_way(loop):
    arm, port = loop
    late = threading.Timer(0.2, lambda: port.write(encode_frame([7, 8, 9])))
    late.start()
    try:
        sample = arm.read(10.0)                  # comes back with the frame, not empty-handed
    finally:
        late.cancel()
    assert sample is not None and sample.values == (7, 8, 9)
def test_a_network_armature_over_socket_reads_whole_chunks_and_survives_a_hangup():
    """socket:// through pyserial's own handler against a real TCP peer: frames split
    anywhere, an over-long line between them, then the peer hanging up."""
    import socket

    server = socket.create_server(("127.0.0.1", 0))
    arm = SerialArmature(f"socket://127.0.0.1:{server.getsockname()[1]}", channels=3)
    arm.open()
    peer, _ = server.accept()
    try:
        frames = [encode_frame([k, -k, 7]) for k in range(200)]
        stream = b"".join(frames[:100]) + b"9" * 5000 + b"\n" + b"".join(frames[100:])
        for at in range(0, len(stream), 997):          # pieces that cut lines anywhere
            peer.sendall(stream[at:at + 997])
        got = read_all(arm)
        assert [s.values for s in got] == [(k, -k, 7) for k in range(200)]
        assert arm.counters.detail == {"too_long": 1}
        # whole chunks, not a couple of bytes a call: frames that came in one piece share
        # its arrival time
        assert len({s.t for s in got}) < len(got) / 4
        peer.close()
        assert arm.read(0.5) is None
        assert arm.status is Status.RECONNECTING
    finally:
        arm.close()
        server.close()


def test_the_read_that_finds_the_port_back_returns_the_frames_that_follow(usb):
    """One read(), not a loop of them: the read that reopens the port goes on to wait for
    the frames the board sends once it is back."""
    arm = reading(usb)
    usb.unplug()
    wait_for(lambda: arm.status is Status.RECONNECTING, arm)
    usb.plug()
    sending = threading.Event()

    def board():                         # a board streams: a frame every 20 ms until read
        while not sending.wait(0.02):
            try:
                usb.send(encode_frame([8, 9]))
            except OSError:
                return

    streamer = threading.Thread(target=board, daemon=True)
    streamer.start()
    try:
        sample = arm.read(10.0)
    finally:
        sending.set()
        streamer.join()
    assert sample is not None and sample.values == (8, 9)
    assert arm.status is Status.CONNECTED and arm.counters.reconnects == 1
    arm.close()
