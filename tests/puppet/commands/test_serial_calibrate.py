"""`puppet calibrate`: driven by scripted input while an armature streams frames, over
loop:// in-process and over a pty through the real command line."""
import math
import subprocess
import sys
import threading
import time

import pytest
import serial

from devices.armature_file import load_armature
from devices.serial_armature import SerialArmature
from devices.serial_protocol import encode_frame
from puppet.cli import main
from puppet.commands._calibrate_steps import calibrate, settle
from shared import RawPty, answer, puppet_prompting, read_until

ARMATURE = """\
name = "bench"
[device]
kind = "serial"
port = "loop://"
[[channel]]
joint = "elbow_l"
units_per_turn = 4096
rest = 1000
[[channel]]
joint = "knee_r"
raw_range = [0, 1023]
angle_range = [-135.0, 135.0]
[[channel]]
joint = "neck"
units_per_turn = 4096
limits = [-30.0, 30.0]
keep_me = "yes"
"""

# The elbow rests just below the seam, jittering across it; the neck never moves.
REST = [(4095, 600, 2048), (4094, 601, 2048), (4095, 600, 2048), (0, 600, 2048), (4095, 599, 2048)]
ELBOW_SWEEP = [4095 + d for d in list(range(0, 301, 20)) + list(range(300, -501, -20)) + [0]]
KNEE_SWEEP = list(range(600, 1001, 25)) + list(range(1000, 99, -25)) + [600]


def sweep_frames():
    n = max(len(ELBOW_SWEEP), len(KNEE_SWEEP))
    pad = lambda xs: xs + [xs[-1]] * (n - len(xs))  # noqa: E731
    return [(e % 4096, k, 2048) for e, k in zip(pad(ELBOW_SWEEP), pad(KNEE_SWEEP))]


class Feeder(threading.Thread):
    """The armature: streams the current pose (a cycle of frames) at about 200 Hz."""

    def __init__(self, write):
        super().__init__(daemon=True)
        self.write = write
        self.lock = threading.Lock()
        self.frames = REST
        self.done = threading.Event()

    def run(self):
        k = 0
        while not self.done.is_set():
            with self.lock:
                self.write(encode_frame(self.frames[k % len(self.frames)]))
            k += 1
            time.sleep(0.005)

    def sweep(self):
        """Every sweep frame is sent before this returns; then the joints hold still."""
        with self.lock:
            for f in sweep_frames():
                self.write(encode_frame(f))
            self.frames = [REST[0]]


def expected_limits(rest_elbow):
    ticks = lambda raw: (raw - rest_elbow + 2048) % 4096 - 2048  # noqa: E731
    deg = lambda t: t * 360 / 4096  # noqa: E731
    lo, hi = deg(ticks(3595)), deg(ticks(299))
    return (math.floor(lo * 10) / 10, math.ceil(hi * 10) / 10)


def test_settle_takes_the_median_on_one_turn():
    assert settle([4095, 0, 1, 4094, 4095], 4096) == 4095
    assert settle([1, 4095, 0, 2, 1], 4096) == 1
    assert settle([600, 601, 599, 600], None) == 600


def test_calibrate_records_rest_and_limits_across_the_seam(tmp_path):
    path = tmp_path / "bench.toml"
    path.write_text(ARMATURE)
    armature = load_armature(path)
    port = serial.serial_for_url("loop://", timeout=0.1)
    feeder = Feeder(port.write)
    feeder.start()
    prompts, said = [], []

    def ask(prompt):
        prompts.append(prompt)
        if prompt.startswith("Move"):
            feeder.sweep()
        return "\n"

    try:
        result = calibrate(armature, SerialArmature(port, channels=armature.joints), ask, said.append)
    finally:
        feeder.done.set()
        feeder.join()
    assert [p.split()[0] for p in prompts] == ["Hold", "Move"]
    elbow, knee, neck = result.calibration.channels
    assert elbow.rest in (4094, 4095, 0)                  # on the seam, as held
    assert knee.rest in (599, 600, 601)
    assert elbow.limits == expected_limits(elbow.rest)     # swept through 4095 -> 299 -> 3595
    assert knee.limits == (math.floor((100 - knee.rest) * 270 / 1023 * 10) / 10,
                           math.ceil((1000 - knee.rest) * 270 / 1023 * 10) / 10)
    assert neck.rest == 2048 and neck.limits == (-30.0, 30.0)   # did not move: kept
    assert any("neck: moved only 0.0°; limits kept" in s for s in said)


@pytest.fixture
def pty_bench(tmp_path):
    path = tmp_path / "bench.toml"
    path.write_text(ARMATURE)
    with RawPty() as pty:
        feeder = Feeder(pty.write)          # every frame: a sweep must arrive whole
        feeder.start()
        yield path, pty.port, feeder
        feeder.done.set()
        feeder.join()


def test_the_command_calibrates_through_a_pty_with_scripted_input(pty_bench):
    path, pts, feeder = pty_bench
    with puppet_prompting("calibrate", path, "--port", pts) as proc:
        read_until(proc, "Hold the rest pose")
        answer(proc)
        read_until(proc, "Move each joint")
        feeder.sweep()
        answer(proc)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert f"wrote {path}" in out
    arm = load_armature(path)
    elbow, knee, neck = arm.calibration.channels
    assert elbow.limits == expected_limits(elbow.rest) and knee.limits is not None
    assert arm.device.port == "loop://"                     # --port does not rewrite the file's port
    assert "keep_me = \"yes\"" in path.read_text()


def test_end_of_input_stops_without_touching_the_file(pty_bench):
    path, pts, _ = pty_bench
    before = path.read_text()
    proc = subprocess.run([sys.executable, "-m", "puppet", "calibrate", str(path), "--port", pts],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == "puppet calibrate: calibration stopped: no more input (the file is unchanged)\n"
    assert path.read_text() == before


def test_user_errors_are_one_line_and_status_2(tmp_path, capsys, monkeypatch):
    bad = tmp_path / "bad.toml"
    bad.write_text("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\n")
    assert main(["calibrate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"puppet calibrate: {bad}: channel[0] (hip): units_per_turn: missing")
    assert err.count("\n") == 1

    good = tmp_path / "bench.toml"
    good.write_text(ARMATURE)
    missing = str(tmp_path / "ttyACM3")
    assert main(["calibrate", str(good), "--port", missing]) == 2
    assert capsys.readouterr().err == f"puppet calibrate: serial port {missing}: cannot open it: " \
                                      "No such file or directory\n"

    monkeypatch.setattr("puppet.commands._calibrate_steps.SAMPLE_WAIT", 0.2)
    assert main(["calibrate", str(good)]) == 2           # loop://: nobody is sending
    assert "no readings from loop:// within 0.2 s" in capsys.readouterr().err
