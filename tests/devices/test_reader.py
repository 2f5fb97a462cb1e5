"""The reader thread end to end: a SerialArmature on loop:// (or a pty) -> calibration ->
filter -> PoseBus and the on_sample tap."""
import math
import os
import threading
import time

import numpy as np
import pytest
import serial

from devices.calibration import Calibration, ChannelCalibration, FilterSettings
from devices.reader import PoseBus, Reader
from devices.serial_armature import SerialArmature
from devices.serial_protocol import encode_frame
from devices.source import Source, Status
from shared import wait_until

CAL = Calibration((
    ChannelCalibration("neck", rest=2048, units_per_turn=4096),
    ChannelCalibration("elbow_l", rest=2048, direction=-1, units_per_turn=4096, limits=(-90.0, 90.0)),
    ChannelCalibration("knee_r", rest=512, raw_range=(0, 1023), angle_range=(-135.0, 135.0)),
))


@pytest.fixture
def loop_reader():
    port = serial.serial_for_url("loop://", timeout=0.1)
    taps = []
    reader = Reader(SerialArmature(port, channels=CAL.joints), CAL,
                    on_sample=lambda s, a: taps.append((s, a)))
    yield reader, port, taps
    reader.stop()


def test_the_bus_starts_at_the_rest_pose():
    bus = PoseBus(CAL.joints)
    pose, t, seq = bus.latest()
    assert bus.joints == ("neck", "elbow_l", "knee_r") and pose.tolist() == [0.0, 0.0, 0.0] and seq == 0


def test_samples_flow_to_the_bus_and_the_tap_in_order(loop_reader):
    reader, port, taps = loop_reader
    reader.start()
    assert reader.running and reader.source.status is Status.CONNECTED
    frames = [(2048 + 1024, 2048 + 4000, 512), (2048 + 1024, 2048 + 4000, 1023), (1024, 2048, 0)]
    port.write(b"".join(encode_frame(f) for f in frames))
    wait_until(lambda: reader.bus.latest()[2] == 3)
    angles, t_arrival, seq = reader.bus.latest()
    pose = dict(zip(reader.bus.joints, angles.tolist()))
    assert t_arrival <= time.monotonic()
    assert not angles.flags.writeable and angles is taps[-1][1]   # shared: read-only
    # unfiltered channels: exact calibrated angles (no file settings, no default given)
    assert pose["neck"] == pytest.approx(-math.pi / 2)
    assert pose["elbow_l"] == pytest.approx(0.0)
    assert pose["knee_r"] == pytest.approx(math.radians(-512 * 270 / 1023))
    assert [s.values for s, _ in taps] == frames
    assert [s.seq for s, _ in taps] == [0, 1, 2]
    # elbow: 4000 ticks past rest is 96 ticks short of a turn the other way, clamped at the limit
    np.testing.assert_allclose(np.degrees(taps[0][1]), [90.0, 96 * 360 / 4096, 0.0], atol=1e-9)
    stats = reader.stats()
    assert stats.samples == 3 and stats.errors == 0 and stats.status is Status.CONNECTED


def test_the_filter_smooths_a_jittery_joint():
    port = serial.serial_for_url("loop://", timeout=0.1)
    cal = Calibration((ChannelCalibration("neck", rest=2048, units_per_turn=4096,
                                          filter=FilterSettings(mincutoff=1.0, beta=0.0)),))
    taps = []
    with Reader(SerialArmature(port, channels=1), cal, on_sample=lambda s, a: taps.append(a[0])) as reader:
        port.write(b"".join(encode_frame([2048 + (40 if k % 2 else -40)]) for k in range(60)))
        wait_until(lambda: len(taps) == 60)
    raw_swing = 80 * 2 * math.pi / 4096
    assert max(taps[30:]) - min(taps[30:]) < raw_swing / 2
    assert reader.source.status is Status.CLOSED     # stop() closed it


def test_default_filter_settings_cover_channels_the_file_leaves_unfiltered():
    port = serial.serial_for_url("loop://", timeout=0.1)
    cal = Calibration((ChannelCalibration("neck", rest=2048, units_per_turn=4096),
                       ChannelCalibration("jaw", rest=2048, units_per_turn=4096)))
    seen = []
    reader = Reader(SerialArmature(port, channels=2), cal, filter_settings={"mincutoff": 1.0, "beta": 0.0},
                    on_sample=lambda s, a: seen.append(a))
    with reader:
        port.write(encode_frame([2048, 2048]) + encode_frame([2048 + 512, 2048 + 512]))
        wait_until(lambda: len(seen) == 2)
    assert seen[1][0] == seen[1][1]
    assert 0 < seen[1][0] < math.pi / 4          # smoothed, not the raw 45°


def test_a_failing_tap_is_counted_and_the_thread_goes_on(loop_reader):
    reader, port, taps = loop_reader

    def tap(sample, angles):
        if sample.seq == 1:
            raise RuntimeError("disk full")
        taps.append(sample.seq)

    reader.on_sample = tap
    reader.start()
    port.write(b"".join(encode_frame([2048, 2048, k]) for k in range(4)))
    wait_until(lambda: taps == [0, 2, 3])
    stats = reader.stats()
    assert reader.running and stats.callback_errors == 1
    assert "disk full" in stats.last_error and reader.bus.latest()[2] == 4


def test_frames_that_do_not_fit_the_calibration_are_counted():
    port = serial.serial_for_url("loop://", timeout=0.1)
    reader = Reader(SerialArmature(port), CAL)      # the armature sends 2 values, not 3
    reader.start()
    port.write(encode_frame([1, 2]) + encode_frame([3, 4]))
    wait_until(lambda: reader.source.counters.detail.get("calibration") == 2)
    assert reader.running and reader.bus.latest()[2] == 0
    reader.stop()


class BrokenSource(Source):
    """A source with a bug: read() raises. The show must go on."""

    def open(self):
        self.status = Status.CONNECTED
        self.calls = 0

    def read(self, timeout):
        self.calls += 1
        if self.calls % 2:
            raise ValueError("bug")
        time.sleep(0.001)
        return None


def test_a_source_that_raises_does_not_end_the_thread():
    reader = Reader(BrokenSource(), CAL).start()
    wait_until(lambda: reader.source.calls >= 4)
    assert reader.running and reader.source.counters.detail["source"] >= 2
    reader.stop()
    assert not reader.running and reader.source.status is Status.CLOSED


def test_latest_is_consistent_while_the_thread_publishes():
    bus = PoseBus(("a", "b"))
    done = threading.Event()

    def publish():
        k = 0
        while not done.is_set():
            k += 1
            bus.publish(np.array([k, k], dtype=float), float(k))

    th = threading.Thread(target=publish)
    th.start()
    try:
        last = 0
        for _ in range(20000):
            pose, t, seq = bus.latest()
            assert pose[0] == pose[1] == t and seq >= last
            last = seq
    finally:
        done.set()
        th.join()


def test_a_frame_waiting_for_a_newer_pose_gets_it_the_moment_it_is_published():
    bus = PoseBus(("a",))
    bus.publish(np.array([1.0]), 1.0)
    got = []
    waiter = threading.Thread(target=lambda: got.append(bus.wait_newer(1, timeout=None)), daemon=True)
    waiter.start()
    bus.publish(np.array([2.0]), 2.0)
    waiter.join(30.0)                                       # no timeout: only the publish wakes it
    assert not waiter.is_alive()
    assert [(pose[0], t, seq) for pose, t, seq in got] == [(2.0, 2.0, 2)]


def test_waiting_for_a_newer_pose_ends_with_the_latest_when_none_comes():
    bus = PoseBus(("a",))
    bus.publish(np.array([1.0]), 1.0)
    assert bus.wait_newer(1, timeout=0.01)[2] == 1
    assert bus.wait_newer(0, timeout=30.0)[2] == 1          # already newer: no wait


def test_reconnects_show_in_the_stats(tmp_path):
    link = str(tmp_path / "ttyACM0")

    def plug():
        master, slave = os.openpty()
        if os.path.lexists(link):
            os.unlink(link)
        os.symlink(os.ttyname(slave), link)
        os.close(slave)
        return master

    master = plug()
    reader = Reader(SerialArmature(link, channels=CAL.joints), CAL).start()
    try:
        os.write(master, encode_frame([2048, 2048, 512]))
        wait_until(lambda: reader.bus.latest()[2] == 1)
        os.close(master)
        wait_until(lambda: reader.stats().status is Status.RECONNECTING)
        master = plug()
        wait_until(lambda: reader.stats().reconnects == 1)
        os.write(master, encode_frame([2048, 2048, 1023]))
        wait_until(lambda: reader.bus.latest()[2] == 2)
        stats = reader.stats()
        assert stats.status is Status.CONNECTED and stats.detail["disconnect"] == 1
        assert dict(zip(reader.bus.joints, reader.bus.latest()[0]))["knee_r"] == pytest.approx(math.radians(135 * 511 / 1023 * 2))
    finally:
        reader.stop()
        os.close(master)


def _realtime_allowed() -> bool:
    """May a thread of this process go on SCHED_FIFO here? (asked from a throwaway thread)"""
    from devices.realtime import realtime_thread

    got = []
    t = threading.Thread(target=lambda: got.append(realtime_thread(1)))
    t.start()
    t.join()
    return got[0] is not None


def _policy_of(thread: threading.Thread) -> int:
    return os.sched_getscheduler(thread.native_id) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)


@pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="no POSIX scheduling here")
def test_a_realtime_reader_reads_on_sched_fifo_where_allowed_and_others_do_not():
    allowed = _realtime_allowed()
    plain = Reader(SerialArmature(serial.serial_for_url("loop://", timeout=0.1), channels=CAL.joints), CAL)
    fast = Reader(SerialArmature(serial.serial_for_url("loop://", timeout=0.1), channels=CAL.joints), CAL,
                  realtime=10)
    with plain, fast:
        wait_until(lambda: fast.realtime_granted or not allowed)   # the thread asks as it starts
        assert _policy_of(plain._thread) == os.SCHED_OTHER and not plain.realtime_granted
        if not allowed:
            pytest.skip("this system does not allow SCHED_FIFO (not root, no rtprio limit)")
        assert fast.realtime_granted
        assert _policy_of(fast._thread) == os.SCHED_FIFO
        assert os.sched_getparam(fast._thread.native_id).sched_priority == 10
    assert os.sched_getscheduler(0) == os.SCHED_OTHER       # the test's own thread is untouched
