"""Recording in the reader thread and playing back: the Recorder writes what the device
sent, survives a full disk and SIGKILL; ReplaySource plays a take at its own pace."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
import serial

from devices.calibration import Calibration, ChannelCalibration
from devices.reader import Reader
from devices.replay_source import ReplaySource
from devices.serial_armature import SerialArmature
from devices.serial_protocol import encode_frame
from shared import ROOT, wait_until
from takes.errors import TakeError
from takes.format import Take
from takes.reader import read_take
from takes.recorder import Recorder, next_take_path

JOINTS = ("a", "b", "c")


def motion(n=200, rate=1000.0):
    t = np.arange(n) / rate
    q = np.stack([30 * np.sin(2 * np.pi * t), 10 * t, -45 + 0 * t], axis=1)
    return Take.from_arrays(JOINTS, t, q, rate_hz=rate)


def record(take, path, speed=1.0, **header):
    """Play `take` through a reader into a Recorder, as `puppet live --record` would."""
    source = ReplaySource(take, speed=speed)
    reader = Reader(source, source.calibration)
    recorder = Recorder.for_reader(path, reader, header)
    reader.on_sample = recorder.on_sample
    with reader:
        wait_until(lambda: source.ended and recorder.frames == take.frames)
    recorder.close()
    return recorder


# -- the recorder ------------------------------------------------------------------------

def test_every_sample_is_recorded_in_order_with_its_angles(tmp_path):
    take = motion()
    recorder = record(take, tmp_path / "r.take.jsonl", speed=4.0, character="kid")
    assert recorder.error is None and not recorder.recording
    got = read_take(recorder.path)
    assert got.complete and got.warnings == () and got.frames == take.frames
    np.testing.assert_allclose(got.q, take.q, atol=1e-4)
    # the take's own pace, divided by the replay speed
    np.testing.assert_allclose(got.t, take.t / 4.0, atol=1e-6)
    assert got.header["character"] == "kid" and got.header["device"]["kind"] == "replay"
    assert got.raw is None and got.calibration is None       # a replay of angles: no device


def test_a_device_take_keeps_raw_values_and_the_calibration(tmp_path):
    cal = Calibration(tuple(ChannelCalibration(j, rest, d, units_per_turn=4096)
                            for j, rest, d in zip(JOINTS, (2048, 2048, 0), (1, -1, 1))))
    frames = [(2048 + k, 2048 - 2 * k, (4090 + k) % 4096) for k in range(50)]   # c crosses the seam
    port = serial.serial_for_url("loop://", timeout=0.1)
    source = SerialArmature(port, channels=JOINTS)
    reader = Reader(source, cal)
    recorder = Recorder.for_reader(tmp_path / "dev.take.jsonl", reader)
    reader.on_sample = recorder.on_sample
    with reader:
        port.write(b"".join(encode_frame(f) for f in frames))
        wait_until(lambda: recorder.frames == len(frames))
    recorder.close()
    got = read_take(recorder.path)
    np.testing.assert_array_equal(got.raw, frames)
    assert got.calibration == cal and got.header["device"]["kind"] == "serial"
    step = 360 / 4096
    np.testing.assert_allclose(got.q[:, 0], np.arange(50) * step, atol=1e-4)
    np.testing.assert_allclose(got.q[:, 1], np.arange(50) * 2 * step, atol=1e-4)
    np.testing.assert_allclose(got.q[:, 2], (np.arange(50) - 6) * step, atol=1e-4)   # unwrapped


def test_markers_land_between_the_samples_they_were_set_at(tmp_path):
    source = ReplaySource(motion(400), speed=1.0)
    reader = Reader(source, source.calibration)
    recorder = Recorder.for_reader(tmp_path / "m.take.jsonl", reader)
    reader.on_sample = recorder.on_sample
    with reader:
        wait_until(lambda: recorder.frames >= 100)
        recorder.marker("here")
        seen = recorder.frames
        wait_until(lambda: source.ended)
    recorder.close()
    got = read_take(recorder.path)
    (mark,) = got.markers
    assert mark.label == "here" and got.t[seen - 1] - 0.002 <= mark.t <= got.t[-1]


def test_take_paths_are_numbered_and_never_reused(tmp_path):
    folder = tmp_path / "takes"
    first = next_take_path(folder)
    assert first == folder / "take-0001.take.jsonl"
    Recorder(first, JOINTS).close()
    (folder / "take-0007.take.jsonl").write_text("")
    (folder / "notes.txt").write_text("")
    assert next_take_path(folder) == folder / "take-0008.take.jsonl"
    with pytest.raises(TakeError, match=f"^{re.escape(str(first))}: already exists; a take is never overwritten$"):
        Recorder(first, JOINTS)
    assert read_take(first).frames == 0


# -- write failures: the recording stops, the show goes on -----------------------------

def live_recording(path):
    source = ReplaySource(motion(1000), loop=True)
    reader = Reader(source, source.calibration)
    recorder = Recorder.for_reader(path, reader)
    reader.on_sample = recorder.on_sample
    return reader.start(), recorder


@pytest.mark.parametrize("fault", ["disk full", "descriptor closed"])
def test_a_write_error_stops_the_recording_and_the_reader_goes_on(tmp_path, fault, caplog):
    reader, recorder = live_recording(tmp_path / "w.take.jsonl")
    try:
        wait_until(lambda: recorder.frames >= 50)
        fd = recorder._writer._fd
        if fault == "disk full":          # the kernel's own ENOSPC, on the take's descriptor
            full = os.open("/dev/full", os.O_WRONLY)
            os.dup2(full, fd)
            os.close(full)
        else:
            os.close(fd)
        wait_until(lambda: recorder.error is not None)
        kept = recorder.frames
        seq = reader.bus.latest()[2]
        wait_until(lambda: reader.bus.latest()[2] > seq + 20)     # the poses keep coming
        assert reader.running and reader.callback_errors == 0
        assert not recorder.recording and recorder.frames == kept
        reason = "No space left on device" if fault == "disk full" else "Bad file descriptor"
        assert reason in recorder.error and str(recorder.path) in recorder.error
        assert "\n" not in recorder.error
        assert [r.getMessage() for r in caplog.records if r.levelname == "ERROR"] == [recorder.error]
        recorder.close()                  # still safe
        recorder.marker("after")
    finally:
        reader.stop()
    if fault == "descriptor closed":
        got = read_take(recorder.path)    # what was written before the fault is kept:
        assert not got.complete           # all but the lines still queued (≤ 10 ms of them)
        assert 0 < kept - 30 <= got.frames <= kept


FILL_A_TMPFS = textwrap.dedent("""
    import json, sys, time
    sys.path[:0] = [sys.argv[2], sys.argv[2] + "/tests"]     # the repository, and tests/ for shared
    from tests.takes.test_recording import live_recording, wait_until
    from takes.reader import read_take
    reader, recorder = live_recording(sys.argv[1] + "/full.take.jsonl")
    wait_until(lambda: recorder.error is not None, 60)
    seq = reader.bus.latest()[2]
    wait_until(lambda: reader.bus.latest()[2] > seq + 20)
    running = reader.running
    reader.stop()
    take = read_take(recorder.path)
    print(json.dumps({"error": recorder.error, "running": running, "frames": take.frames,
                      "kept": recorder.frames, "warnings": take.warnings}))
""")


@pytest.mark.skipif(not shutil.which("unshare"), reason="needs unshare(1)")
def test_a_full_disk_stops_the_recording_with_a_message(tmp_path):
    """A real tmpfs of 128 KiB, mounted in a mount namespace of its own."""
    probe = subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o size=128k tmpfs {tmp_path}"],
                           capture_output=True)
    if probe.returncode != 0:
        pytest.skip("cannot mount a tmpfs here: " + probe.stderr.decode().strip())
    script = f'mount -t tmpfs -o size=128k tmpfs {tmp_path} && exec "$0" -c "$1" {tmp_path} {ROOT}'
    out = subprocess.run(["unshare", "-m", "sh", "-c", script, sys.executable, FILL_A_TMPFS],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert "No space left on device" in result["error"] and result["running"]
    assert result["frames"] > 100                      # the take up to the full disk opens
    # all but the lines queued when the disk filled (at most FLUSH_INTERVAL of samples)
    assert result["kept"] - 30 <= result["frames"] <= result["kept"]


RECORD_UNTIL_KILLED = textwrap.dedent("""
    import sys
    sys.path[:0] = [sys.argv[2], sys.argv[2] + "/tests"]     # the repository, and tests/ for shared
    from tests.takes.test_recording import live_recording
    reader, recorder = live_recording(sys.argv[1])
    tap = reader.on_sample
    def report(sample, angles):
        tap(sample, angles)
        if recorder.frames % 10 == 0:
            print(recorder.duration, flush=True)
    reader.on_sample = report
    sys.stdin.read()
""")


def test_sigkill_mid_take_loses_at_most_the_last_quarter_second(tmp_path):
    path = tmp_path / "killed.take.jsonl"
    child = subprocess.Popen([sys.executable, "-c", RECORD_UNTIL_KILLED, str(path), str(ROOT)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        reports = 0
        for line in child.stdout:
            reports += 1
            if reports == 60:                      # 0.6 s of recording
                break
        os.kill(child.pid, signal.SIGKILL)
        reported = [float(x) for x in [line, *child.stdout.read().split()]]
        child.wait(timeout=10)
    finally:
        child.kill()
    assert child.returncode == -signal.SIGKILL
    take = read_take(path)
    assert not take.complete and any("no end line" in w for w in take.warnings)
    assert take.duration >= max(reported) - 0.25
    np.testing.assert_allclose(take.q, motion(1000).columns(JOINTS)[0][np.arange(take.frames) % 1000],
                               atol=1e-4)


# -- playing back ----------------------------------------------------------------------

def drain(source, n, timeout=5.0):
    out = []
    end = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < end:
        s = source.read(0.1)
        if s is not None:
            out.append(s)
    return out


def test_replay_is_paced_by_the_takes_own_timestamps():
    take = Take.from_arrays(["a"], [0.0, 0.01, 0.03, 0.035], [[1.0], [2.0], [3.0], [4.0]])
    with ReplaySource(take, speed=2.0) as source:
        got = drain(source, 4)
        assert source.read(0.05) is None and source.ended
    assert [s.values for s in got] == [(1.0,), (2.0,), (3.0,), (4.0,)]
    assert [s.seq for s in got] == [0, 1, 2, 3]
    np.testing.assert_allclose([s.t - got[0].t for s in got], [0, 0.005, 0.015, 0.0175], atol=1e-9)


def test_a_looping_replay_comes_round_after_one_sample_interval():
    take = Take.from_arrays(["a"], [0.0, 0.01, 0.02], [[1.0], [2.0], [3.0]])
    with ReplaySource(take, loop=True) as source:
        got = drain(source, 7)
    assert [s.values[0] for s in got] == [1, 2, 3, 1, 2, 3, 1]
    np.testing.assert_allclose([s.t - got[0].t for s in got], np.arange(7) * 0.01, atol=1e-9)
    assert source.passes == 2


def test_the_reader_publishes_the_recorded_angles():
    take = motion(50)
    source = ReplaySource(take, speed=5.0)
    angles = []
    reader = Reader(source, source.calibration, on_sample=lambda s, a: angles.append(a))
    with reader:
        wait_until(lambda: len(angles) == 50)
    np.testing.assert_allclose(np.degrees(angles), take.q, atol=1e-9)
    assert reader.bus.joints == tuple(JOINTS)
    assert reader.bus.latest()[0] == pytest.approx(np.radians(take.q[-1]))


def test_seek_and_pause():
    take = Take.from_arrays(["a"], np.arange(100) * 0.01, np.arange(100)[:, None] * 1.0)
    with ReplaySource(take) as source:
        source.pause()
        assert source.paused and source.read(0.03) is None
        source.seek(0.5)
        (still,) = drain(source, 1)
        assert still.values == (50.0,)                     # paused: shows the sample sought once
        assert source.read(0.03) is None and source.position == 0.5
        source.resume()
        nxt = drain(source, 2)
        assert [s.values[0] for s in nxt] == [50.0, 51.0]
        source.seek(0.985)
        assert [s.values[0] for s in drain(source, 1)] == [99.0]
        source.seek(-3)
        assert drain(source, 1)[0].values == (0.0,)


def test_a_take_with_raw_values_replays_them_through_its_calibration(tmp_path):
    cal = Calibration((ChannelCalibration("a", 100, 1, raw_range=(0, 1000), angle_range=(-90, 90)),))
    take = Take.from_arrays(["a"], [0, 0.01], [[0.0], [18.0]], raw=[[100], [200]], calibration=cal)
    source = ReplaySource(take)
    assert source.uses_raw and source.calibration == cal
    with source:
        assert [s.values for s in drain(source, 2)] == [(100,), (200,)]
    assert not ReplaySource(take, values="angles").uses_raw


def test_an_empty_take_cannot_be_played(tmp_path):
    path = tmp_path / "empty.take.jsonl"
    Recorder(path, JOINTS).close()
    with pytest.raises(TakeError, match=f"^{re.escape(str(path))}: has no samples$"):
        ReplaySource(path)


def test_threads_may_steer_a_replay_while_it_plays():
    take = Take.from_arrays(["a"], np.arange(1000) * 0.001, np.arange(1000)[:, None] * 1.0)
    source = ReplaySource(take, loop=True, speed=3.0)
    reader = Reader(source, source.calibration).start()
    stop = threading.Event()

    def steer():
        k = 0
        while not stop.is_set():
            (source.pause, source.resume, lambda: source.seek(0.4))[k % 3]()
            source.speed = 1.0 + k % 4
            k += 1
            time.sleep(0.001)

    steering = threading.Thread(target=steer)
    steering.start()
    try:
        n = source.counters.samples
        wait_until(lambda: source.counters.samples > n + 200)
    finally:
        stop.set()
        steering.join()
        reader.stop()
    assert reader.callback_errors == 0 and reader.last_error == ""
