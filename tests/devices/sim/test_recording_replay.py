"""Closing the loop: a take recorded from the simulated Dynamixel armature (the real SDK on a
pty), replayed as a device would send it — serial frames on loop:// and on a pty into a
SerialArmature, servo positions of a simulated chain into a DynamixelArmature — comes back
through the calibration as the angles that were recorded, within one encoder step."""
import math
import threading

import numpy as np
import pytest
import serial

from devices.armature_file import load_armature
from devices.calibration import Calibration, ChannelCalibration
from devices.dynamixel import DynamixelArmature
from devices.reader import Reader
from devices.serial_armature import SerialArmature
from devices.sim.bus import SimDynamixelBus
from devices.sim.chain_follow import follow_take, take_positions
from devices.sim.take_pty import replay_to_serial, serve_take_pty
from devices.sim.take_raw import raw_stream
from shared import ROOT, at_realtime, served_apart, wait_until
from takes.errors import TakeError
from takes.format import Take
from takes.reader import read_take
from takes.recorder import Recorder

DEMO = ROOT / "config" / "characters" / "kid" / "demo.take.jsonl"
JOINTS = ("elbow", "knee", "neck", "wrist")
IDS = (1, 2, 3, 4)
STEP = 360 / 4096                    # one encoder step, degrees
CAL = Calibration((
    ChannelCalibration("elbow", 2048, 1, units_per_turn=4096, id=1),
    ChannelCalibration("knee", 1024, -1, units_per_turn=4096, id=2),
    ChannelCalibration("neck", 4000, 1, units_per_turn=4096, id=3),     # crosses the seam
    ChannelCalibration("wrist", 3000, -1, units_per_turn=4096, id=4, limits=(-30.0, 30.0)),
))


def in_thread(fn, *args, **kw):
    """loop:// holds 4096 bytes, like a real port's buffers: the sender waits for the reader."""
    result = []
    thread = threading.Thread(target=lambda: result.append(fn(*args, **kw)), daemon=True)
    thread.start()
    return thread, result


def synthetic(t: float) -> dict[int, int]:
    """A performer moving the armature: every joint swings, the neck across 4095 -> 0."""
    s = math.sin(2 * math.pi * 1.5 * t)
    return {1: round(2048 + 700 * s), 2: round(1024 - 300 * s), 3: round(4000 + 250 * s) % 4096,
            4: round(3000 + 500 * s)}          # beyond the wrist's limits: clamped in the take


def sim_chain(positions=None) -> SimDynamixelBus:
    bus = SimDynamixelBus()
    for i in IDS:
        bus.add_servo(i, firmware=46, position=2048)
    if positions is not None:
        bus.follow(positions)
    return bus


def read_through(bus, calibration, until):
    """Angles (degrees) and raw values the reader gets from the chain, through the SDK,
    until(raw values so far) is true."""
    angles, raws = [], []

    def tap(sample, a):
        angles.append(np.degrees(a))
        raws.append(sample.values)

    # served here, not apart: a test's follow() may set an Event this process waits on
    with at_realtime(bus.serve_pty()) as port:
        ids = [c.id for c in calibration.channels]
        source = DynamixelArmature(port, ids, channels=calibration.joints)
        with Reader(source, calibration, on_sample=tap):
            wait_until(lambda: until(raws))
    return np.array(angles), raws


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A take of the synthetic motion, recorded as `puppet live --record` does."""
    path = tmp_path_factory.mktemp("rec") / "sim.take.jsonl"
    bus = sim_chain(synthetic)
    with served_apart(bus) as port:
        source = DynamixelArmature(port, IDS, channels=JOINTS)
        reader = Reader(source, CAL)
        recorder = Recorder.for_reader(path, reader, {"character": "test"})
        reader.on_sample = recorder.on_sample
        with reader:
            wait_until(lambda: recorder.duration >= 0.8 and recorder.frames >= 200)
        recorder.close()
    take = read_take(path)
    assert take.warnings == () and take.calibration == CAL and take.raw is not None
    assert take.header["device"] == {"kind": "dynamixel", "port": port}
    return take


def test_the_recorded_take_moved_every_joint(recorded):
    span = recorded.q.max(axis=0) - recorded.q.min(axis=0)
    assert np.all(span > 20)
    assert recorded.q[:, 3].max() == 30.0 and recorded.q[:, 3].min() == -30.0     # limits


def test_frames_on_loop_come_back_as_the_recorded_angles(recorded):
    port = serial.serial_for_url("loop://", timeout=0.1)
    arm = SerialArmature(port, channels=recorded.joints)
    arm.open()
    sender, result = in_thread(replay_to_serial, recorded, port, realtime=False)
    tracker = recorded.calibration.tracker()
    got = []
    while len(got) < recorded.frames:
        sample = arm.read(1.0)
        assert sample is not None, f"{len(got)} of {recorded.frames} frames came back"
        got.append(np.degrees(tracker.update(sample.values)))
    sender.join(5)
    sent, = result
    assert sent == recorded.frames
    assert arm.counters.errors == 0 and list(arm.info) == [f"puppet replay of sim: {sent} frames"]
    np.testing.assert_allclose(got, recorded.q, atol=STEP)


def test_a_take_played_on_a_pty_is_a_serial_armature(recorded):
    """serve_take_pty: a virtual armature any serial client (puppet live --port) can open."""
    angles, times = [], []
    with serve_take_pty(recorded, realtime=True, speed=2.0, start=False) as pty:
        source = SerialArmature(pty.path, channels=recorded.joints)
        tap = lambda s, a: (angles.append(np.degrees(a)), times.append(s.t))  # noqa: E731
        with Reader(source, recorded.calibration, on_sample=tap):
            pty.start()
            wait_until(lambda: len(angles) >= recorded.frames)
        assert pty.done.is_set() and pty.frames == recorded.frames
    assert source.counters.errors == 0
    np.testing.assert_allclose(angles, recorded.q, atol=STEP)


def test_the_take_turns_the_servos_of_a_simulated_chain(recorded):
    """Into the simulated bus as servo positions, read by the real SDK: each reading is
    a recorded sample (held until the next is due), in the recorded order."""
    full, _, _ = raw_stream(recorded)
    rows = [tuple(r) for r in full.tolist()]
    positions, past_end = take_positions(recorded, speed=1.0), threading.Event()

    def follow(t):
        if t > recorded.duration:
            past_end.set()                # from here on every servo holds the last sample
        return positions(t)

    angles, raws = read_through(sim_chain(follow), recorded.calibration,
                                until=lambda r: past_end.is_set() and r and r[-1] == rows[-1])
    where: dict[tuple, list[int]] = {}
    for i, row in enumerate(rows):
        where.setdefault(row, []).append(i)
    k, matched, late = 0, [], 0
    for values in raws:
        if None in values:
            continue                      # a reply the loaded machine missed: not a reading
        assert values in where, f"reading {values} is not a recorded sample"
        ahead = [i for i in where[values] if i >= k]
        if ahead:
            k = ahead[0]
        else:                             # a late reply from the cycle before: counted, not fatal
            late += 1
        matched.append(ahead[0] if ahead else where[values][-1])
    assert late <= 0.01 * len(matched)                   # in the recorded order
    assert rows[k] == rows[-1]                           # to the end of the take
    assert len(set(matched)) > 20
    whole = [i for i, v in enumerate(raws) if None not in v]
    np.testing.assert_allclose(angles[whole], recorded.q[matched], atol=STEP)


def test_a_take_without_raw_values_goes_through_the_calibrations_inverse():
    """The kid's demo take has angles only: the sim armature's file turns them into ticks."""
    demo = read_take(DEMO)
    armature = load_armature(ROOT / "config" / "armatures" / "sim.toml")
    cal = armature.calibration
    port = serial.serial_for_url("loop://", timeout=0.1)
    arm = SerialArmature(port, channels=cal.joints)
    arm.open()
    in_thread(replay_to_serial, demo, port, realtime=False, calibration=cal)
    tracker = cal.tracker()
    got = [np.degrees(tracker.update(arm.read(1.0).values)) for _ in range(demo.frames)]
    want, missing = demo.columns(cal.joints)
    lo = [c.limits[0] if c.limits else -np.inf for c in cal.channels]
    hi = [c.limits[1] if c.limits else np.inf for c in cal.channels]
    assert missing == []
    np.testing.assert_allclose(got, np.clip(want, lo, hi), atol=STEP / 2 + 1e-9)


def test_positions_hold_each_sample_and_loop():
    cal = Calibration((ChannelCalibration("a", 0, 1, units_per_turn=4096, id=7),))
    take = Take.from_arrays(["a"], [0.0, 0.1, 0.2], [[0.0], [90.0], [180.0]], calibration=cal)
    at = take_positions(take, loop=True)
    assert [at(t)[7] for t in (0.0, 0.05, 0.1, 0.25, 0.32, 0.41)] == [0, 0, 1024, 2048, 0, 1024]
    assert take_positions(take, speed=2.0)(0.1)[7] == 2048
    bus = SimDynamixelBus()
    bus.add_servo(7, firmware=46, position=3000)
    slow = Take.from_arrays(["a"], [0.0, 100.0], [[45.0], [90.0]], calibration=cal)
    follow_take(bus, slow)                        # the first sample, for 100 s
    angles, raws = read_through(bus, cal, until=lambda r: len(r) >= 3)
    assert raws[-1] == (512,) and angles[-1] == pytest.approx([45.0])


def test_replay_needs_raw_values_or_a_calibration():
    take = Take.from_arrays(["a"], [0.0], [[1.0]])
    with pytest.raises(TakeError, match="^take: has no raw values and no calibration to make them from"):
        replay_to_serial(take, serial.serial_for_url("loop://"), realtime=False)
