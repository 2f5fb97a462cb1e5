"""DynamixelArmature and `puppet scan` against the simulated chain on a pty, through the
real dynamixel-sdk: what a performer's show relies on — positions arrive, faults become
None and counts rather than exceptions, a pulled cable comes back by itself."""
from __future__ import annotations

import contextlib
import time

import pytest

from devices.dynamixel import DynamixelArmature
from devices.dynamixel_reads import BENCH_AFTER, FAST_BENCH_AFTER, PROBE_INTERVAL, Roster
from devices.errors import DeviceError
from devices.sim.bus import SimDynamixelBus
from devices.source import Status
from puppet.cli import main
from shared import as_the_reader, served_apart

IDS = tuple(range(1, 17))


def chain(firmware: int = 46, **servo) -> SimDynamixelBus:
    bus = SimDynamixelBus()
    for i in IDS:
        bus.add_servo(i, firmware=firmware, position=10 * i, **servo)
    return bus


def open_armature(arm: DynamixelArmature, tries: int = 3) -> None:
    """arm.open(), tried again when a servo did not answer: on a loaded machine a pty's
    bytes can come later than a ping's timeout (about 10 ms) three pings running — the
    machine's doing, not the armature's. Each test's point is what comes after opening;
    what opening says of a servo that is not there is tested on its own."""
    for left in range(tries - 1, -1, -1):
        try:
            arm.open()
            return
        except DeviceError as exc:
            if left == 0 or "answer" not in str(exc):
                raise


@contextlib.contextmanager
def armature(bus: SimDynamixelBus, ids=IDS, **kw):
    with served_apart(bus) as path, as_the_reader():
        arm = DynamixelArmature(path, ids, **kw)
        open_armature(arm)
        try:
            yield arm
        finally:
            arm.close()


def whole_sample(arm: DynamixelArmature, within: float = 5.0):
    """The next sample in which every servo answered (a servo left out after a fault is
    asked again every 0.5 s; a loaded machine may make the simulator miss a deadline)."""
    end = time.monotonic() + within
    while time.monotonic() < end:
        sample = arm.read(0.5)
        if sample is not None and None not in sample.values:
            return sample
    raise AssertionError(f"no whole sample in {within} s: {arm.counters}")


@pytest.mark.parametrize("firmware, mode", [(46, "fast"), (38, "sync")])
def test_positions_come_out_signed_in_channel_order(firmware, mode):
    bus = chain(firmware)
    ticks = {i: (-1) ** i * 4096 * i + 7 for i in IDS}       # negative and many turns
    ticks[15] = 0x00FDFFFF                 # its bytes FF FF FD 00 get stuffed on the wire
    ticks[16] = -2**31
    with armature(bus) as arm:
        assert arm.mode == mode and arm.status is Status.CONNECTED
        for i, t in ticks.items():
            bus.set_position(i, t)
        sample = whole_sample(arm)
        assert sample.values == tuple(ticks[i] for i in IDS)
        assert arm.channels == tuple(f"id{i}" for i in IDS)


def test_samples_are_numbered_and_stamped_on_arrival():
    with armature(chain()) as arm:
        before = time.monotonic()
        samples, end = [], before + 10.0
        while len(samples) < 5 and time.monotonic() < end:
            # a cycle nothing answered is None and numbers nothing (a loaded machine can
            # make the simulator miss a deadline; the next cycle goes on from there)
            sample = arm.read(0.5)
            if sample is not None:
                samples.append(sample)
        assert [s.seq for s in samples] == [0, 1, 2, 3, 4]
        assert all(before <= a.t <= b.t <= time.monotonic() for a, b in zip(samples, samples[1:]))
        assert arm.counters.samples == 5


def test_channels_in_the_order_of_the_ids_given():
    bus = chain()
    with armature(bus, ids=(5, 2, 9), channels=("neck", "elbow", "knee")) as arm:
        assert whole_sample(arm).values == (50, 20, 90)
        assert arm.channels == ("neck", "elbow", "knee")


def test_open_turns_torque_off_and_warns_of_a_return_delay():
    bus = chain()
    bus.servo(4).set("torque_enable", 1)
    bus.servo(6).set("return_delay_time", 250)
    with armature(bus) as arm:
        assert bus.servo(4).get("torque_enable") == 0
        assert len(arm.warnings) == 1 and "servo id 6" in arm.warnings[0] and "250" in arm.warnings[0]
        assert arm.models == {i: 1030 for i in IDS} and arm.firmware == {i: 46 for i in IDS}


def test_a_missing_id_at_open_names_it_the_port_and_the_baud():
    bus = chain()
    with served_apart(bus) as path:
        arm = DynamixelArmature(path, (1, 2, 40))
        with pytest.raises(DeviceError) as err:
            arm.open()
    message = str(err.value)
    assert "id 40" in message and path in message and "1000000" in message and "\n" not in message


def test_an_absent_port_is_a_device_error():
    with pytest.raises(DeviceError, match="/no/such/port.*cannot open"):
        DynamixelArmature("/no/such/port", IDS).open()


def test_servos_without_fast_sync_read_are_read_with_sync_read():
    bus = chain(firmware=38)
    with armature(bus, fast=True) as arm:       # told to try it: the first attempt fails
        assert whole_sample(arm).values == tuple(10 * i for i in IDS)
        assert arm.mode == "sync"
        assert any("Fast Sync Read" in w for w in arm.warnings)


def after_fault(arm: DynamixelArmature, within: float = 5.0) -> None:
    """Take the answer to the request already on the bus: with Fast Sync Read the next
    request goes out as soon as a reply is in, so it was answered before the fault. On a
    loaded machine that answer may come later than one read's timeout: wait for it."""
    end = time.monotonic() + within
    while arm.read(0.5) is None and time.monotonic() < end:
        pass


@pytest.mark.parametrize("firmware, bench_after", [(46, FAST_BENCH_AFTER), (38, BENCH_AFTER)])
def test_a_silent_servo_is_none_and_counted_the_others_still_read(firmware, bench_after):
    bus = chain(firmware)
    with armature(bus) as arm:
        whole_sample(arm)
        bus.drop_replies(5)
        after_fault(arm)
        samples = [s for s in (arm.read(0.5) for _ in range(bench_after + 2)) if s is not None]
        assert len(samples) > bench_after / 2                # a loaded machine may lose some
        assert all(s.values[4] is None for s in samples)
        # the others keep reading (any() and not all(): a loaded machine may delay one)
        assert any(s.values[:4] + s.values[5:] == tuple(10 * i for i in IDS if i != 5)
                   for s in samples)
        # left out after bench_after misses in a row (after BENCH_AFTER if a starved
        # simulator sent the reads back to Sync Read meanwhile)
        assert arm.counters.detail["timeout"] >= BENCH_AFTER
        assert "servo id 5 stopped answering" in arm.warnings[-1]
        bus.clear_faults()                    # it is asked again within half a second
        assert whole_sample(arm).values[4] == 50


def test_a_servo_that_stopped_answering_no_longer_holds_up_the_others():
    bus = chain(38)
    with armature(bus) as arm:
        whole_sample(arm)
        bus.drop_replies(9)
        samples = [s for s in (arm.read(0.5) for _ in range(20)) if s is not None]
        assert len(samples) > 10 and all(s.values[8] is None for s in samples)   # a loaded machine may lose some
        # left out after BENCH_AFTER misses: later cycles do not wait out its timeout
        # (only a probe every 0.5 s asks it again)
        assert BENCH_AFTER <= arm.counters.detail["timeout"] < 10
        assert any(s.values[:8] == (10, 20, 30, 40, 50, 60, 70, 80) for s in samples[-5:])


def test_a_silent_servo_costs_a_fast_sync_read_no_wait_unless_it_is_the_last():
    bus = chain()
    with armature(bus) as arm:
        whole_sample(arm)
        bus.drop_replies(9)
        after_fault(arm)
        samples = [s for s in (arm.read(0.5) for _ in range(20)) if s is not None]
        assert len(samples) > 10 and all(s.values[8] is None and s.values[9] == 100 for s in samples)
        assert arm.waits == 0 and not arm.warnings     # the reply ends with id 16: no wait
        bus.clear_faults()
        bus.drop_replies(16)
        after_fault(arm)
        samples = [arm.read(0.5) for _ in range(FAST_BENCH_AFTER + 10)]
        samples = [s for s in samples if s is not None]      # a loaded machine may lose one
        assert len(samples) > FAST_BENCH_AFTER
        assert all(s.values[15] is None and s.values[14] == 150 for s in samples)
        # each reply without its last block waits out a short silence, until id 16 is
        # left out of the cycle; then the reply ends with id 15 again and nothing waits
        # (but a probe of everyone every PROBE_INTERVAL)
        assert 0 < arm.waits <= FAST_BENCH_AFTER + 1
        assert "servo id 16 stopped answering" in arm.warnings[-1]
        waits, t0 = arm.waits, time.monotonic()
        for _ in range(20):
            arm.read(0.5)
        assert arm.waits - waits <= 1 + (time.monotonic() - t0) / PROBE_INTERVAL


def test_a_reply_that_came_while_the_reader_was_away_is_read():
    """A reader kept off the CPU past a cycle's packet timeout (a loaded machine, no
    real-time priority) or a caller busy between reads finds the reply in when it looks:
    it is that cycle's sample, not a timeout, and no fall-back to Sync Read."""
    with armature(chain()) as arm:
        whole_sample(arm)          # with Fast Sync Read the next request is on the bus now
        timeouts = arm.counters.detail.get("timeout", 0)
        time.sleep(0.1)            # far past its packet timeout: the reply came meanwhile
        assert arm.read(0.5).values == tuple(10 * i for i in IDS)
        assert arm.counters.detail.get("timeout", 0) == timeouts and arm.mode == "fast"


def test_bad_blocks_cost_only_their_own_servo():
    """Line noise on a share of a Fast Sync Read's blocks: every value that arrives is
    right, a bad block loses only its own servo in that cycle, and nobody is left out."""
    bus = chain()
    with armature(bus) as arm:
        whole_sample(arm)
        bus.corrupt_crc(p=0.05)
        bus.drop_replies(p=0.05)
        after_fault(arm)
        samples = [arm.read(0.5) for _ in range(300)]
        samples = [s for s in samples if s is not None]      # a loaded machine may lose one
        assert len(samples) > 250
        assert all(v in (None, 10 * i) for s in samples for i, v in zip(IDS, s.values))
        assert sum(v is None for s in samples for v in s.values) > 0.05 * len(samples) * len(IDS)
        assert arm.counters.detail["crc"] > 0 and arm.counters.detail["timeout"] > 0
        assert not arm.warnings and arm.waits < 0.15 * 300


def test_roster_leaves_out_and_asks_again():
    roster = Roster((1, 2, 3))
    for k in range(BENCH_AFTER):
        ids, probe = roster.asked(now=0.0)
        assert (ids, probe) == ((1, 2, 3), False)
        news = roster.update(ids, {1: 0, 3: 0})
    assert news == [(True, news[0][1])] and "servo id 2" in news[0][1]
    assert roster.asked(now=0.1) == ((1, 3), False)
    assert roster.asked(now=PROBE_INTERVAL) == ((1, 2, 3), True)      # a probe: everyone
    assert roster.update((1, 2, 3), {1: 0, 2: 5, 3: 0}) == [(False, "servo id 2 answers again")]
    assert roster.asked(now=PROBE_INTERVAL + 0.01) == ((1, 2, 3), False)


@pytest.mark.parametrize("firmware", [46, 38])
def test_crc_faults_are_none_and_counted_without_an_exception(firmware):
    bus = chain(firmware)
    with armature(bus) as arm:
        whole_sample(arm)
        bus.corrupt_crc(3, 11)
        after_fault(arm)
        samples = [s for s in (arm.read(0.5) for _ in range(6)) if s is not None]
        assert len(samples) >= 2                          # a loaded machine may lose some
        assert all(s.values[2] is None and s.values[10] is None for s in samples)
        assert any(s.values[3] == 40 for s in samples)
        assert arm.counters.detail["crc"] >= 2
        bus.clear_faults()
        assert whole_sample(arm).values[2] == 30


def test_noise_on_the_line_is_skipped():
    bus = chain(38)
    with armature(bus) as arm:
        bus.inject_garbage(b"\xff\x00\xff\xff\xfd\x13", repeat=True)
        assert whole_sample(arm).values == tuple(10 * i for i in IDS)


def test_the_whole_bus_silent_gives_no_sample():
    bus = chain()
    with armature(bus) as arm:
        bus.drop_replies()
        assert arm.read(0.5) is None
        assert arm.status is Status.CONNECTED


def test_unplug_and_replug_mid_stream():
    bus = chain()
    with armature(bus) as arm:
        whole_sample(arm)
        bus.unplug()
        assert arm.read(0.5) is None                   # no exception: the show goes on
        assert arm.status is Status.RECONNECTING
        assert arm.read(0.1) is None and arm.status is Status.RECONNECTING
        bus.set_position(1, -77)
        bus.replug()
        deadline = time.monotonic() + 10
        while arm.status is not Status.CONNECTED and time.monotonic() < deadline:
            arm.read(0.2)
        assert arm.status is Status.CONNECTED
        assert whole_sample(arm).values[0] == -77
        assert arm.counters.reconnects == 1 and arm.counters.detail["disconnect"] == 1


def test_closed_armature_reads_nothing():
    with armature(chain()) as arm:
        pass
    assert arm.status is Status.CLOSED and arm.read(0.1) is None


def test_follow_makes_the_simulator_a_virtual_armature():
    bus = chain()
    bus.follow(lambda t: {i: 1000 + i for i in IDS})
    with armature(bus) as arm:
        assert whole_sample(arm).values == tuple(1000 + i for i in IDS)


def test_bad_ids_are_refused_up_front():
    with pytest.raises(DeviceError):
        DynamixelArmature("/dev/null", (1, 1))
    with pytest.raises(DeviceError):
        DynamixelArmature("/dev/null", (1, 2), channels=("a",))


# -- puppet scan -------------------------------------------------------------------------

def test_scan_finds_the_servos_with_model_firmware_and_baud(capsys):
    bus = SimDynamixelBus()
    bus.add_servo(1, model_number=1060, firmware=46, baud=57_600)
    bus.add_servo(2, firmware=38)
    bus.add_servo(3, model_number=9999, firmware=40)
    with served_apart(bus) as path:
        status = main(["scan", path, "--baud", "57600", "--baud", "1000000"])
    out = capsys.readouterr().out.splitlines()
    assert status == 0
    rows = [line.split()[:5] for line in out[1:]]       # then the return delay
    assert rows == [["1", "1060", "XL430-W250", "46", "57600"],
                    ["2", "1030", "XM430-W210", "38", "1000000"],
                    ["3", "9999", "?", "40", "1000000"]]


def test_scan_of_an_absent_port_is_one_line_and_status_2(capsys):
    assert main(["scan", "/no/such/port", "--baud", "1000000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "/no/such/port" in err


def test_scan_of_an_empty_bus_says_so(capsys):
    with served_apart(SimDynamixelBus()) as path:
        assert main(["scan", path, "--baud", "1000000"]) == 1
    assert "no Dynamixel servo answered" in capsys.readouterr().out
