"""The firmware under test: firmware/puppet_armature built for an Arduino Uno with Debian's
arduino-mk, run on a simulated ATmega328P (simavr) whose sensors a small harness makes up
(firmware/sim/uno_sim.c: potentiometer wipers on A0..A5, or AS5600 encoders behind a
TCA9548A on I2C). What the sketch sends must parse as serial armature protocol v1 with not
one line dropped, and the values the harness sets must come back through SerialArmature.

.ci/run installs the toolchain; elsewhere these tests skip when it is absent."""
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from devices.serial_armature import SerialArmature
from devices.serial_protocol import LineParser
from devices.source import Status
from shared import ROOT

SKETCH = ROOT / "firmware" / "puppet_armature"
HARNESS = ROOT / "firmware" / "sim" / "uno_sim.c"
ARDUINO_MK = Path("/usr/share/arduino/Arduino.mk")
SIMAVR_H = Path("/usr/include/simavr/sim_avr.h")
MODES = {"pot": ("SENSOR_POT", 6), "as5600": ("SENSOR_AS5600", 8)}


def pot_raw(millivolts):
    """What analogRead gives for a wiper voltage on a 5 V Uno (simavr: V × 1023 / AVCC)."""
    return millivolts * 1023 // 5000


@pytest.fixture(scope="module")
def toolchain():
    missing = [name for name in ("make", "avr-gcc", "cc") if shutil.which(name) is None]
    missing += [str(p) for p in (ARDUINO_MK, SIMAVR_H) if not p.exists()]
    if missing:
        if os.environ.get("CI"):
            pytest.fail(f"the firmware toolchain is missing in CI: {', '.join(missing)} (.ci/run installs it)")
        pytest.skip(f"needs arduino-mk, gcc-avr, avr-libc, libsimavr-dev: missing {', '.join(missing)}")


@pytest.fixture(scope="module")
def firmware(toolchain, tmp_path_factory):
    """mode -> the sketch's ELF built for an Uno, and the harness that runs it."""
    out = tmp_path_factory.mktemp("firmware")
    elves = {}
    for mode, (sensor, _) in MODES.items():
        objdir = out / mode
        build = subprocess.run(["make", "-s", "-C", str(SKETCH), f"OBJDIR={objdir}", f"SENSOR={sensor}"],
                               capture_output=True, text=True, timeout=600)
        assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
        (elves[mode],) = objdir.glob("*.elf")
    sim = out / "uno_sim"
    cc = subprocess.run(["cc", "-O2", "-Wall", "-Werror", str(HARNESS), "-o", str(sim),
                         f"-I{SIMAVR_H.parent}", "-lsimavr"], capture_output=True, text=True, timeout=300)
    assert cc.returncode == 0, cc.stderr
    return elves, sim


def simulate(firmware, mode, seconds, *phases):
    elves, sim = firmware
    run = subprocess.run([str(sim), str(elves[mode]), str(seconds), *phases],
                         capture_output=True, timeout=300)
    assert run.returncode == 0, run.stderr.decode()
    return run.stdout


@pytest.mark.parametrize("mode", MODES)
def test_the_firmware_speaks_protocol_v1_without_a_dropped_line(firmware, mode):
    sensor, channels = MODES[mode]
    values = [0, 1000, 2500, 4000, 5000, 123] if mode == "pot" else [0, 4095, 2048, 7, 1234]
    stream = simulate(firmware, mode, 1.5, "0:" + ",".join(map(str, values)))
    parser = LineParser(channels)
    frames = parser.feed(stream)
    assert parser.dropped == {} and parser.skipped == 0
    assert stream.endswith(b"\r\n") and all(line.endswith(b"\r") for line in stream.split(b"\n")[:-1])
    assert stream.startswith(f"#puppet_armature v1 sensor={mode} channels={channels} rate=100\r\n".encode())
    assert 145 <= len(frames) <= 151                       # 100 a second, after the boot
    if mode == "pot":
        want = tuple(pot_raw(v) for v in values)
    else:                                                  # encoders 5..7 do not answer
        want = tuple(values) + (0,) * (channels - len(values))
        assert b"#channel 4: magnet ok\r\n#channel 5: no AS5600 answers\r\n" in stream
        assert stream.count(b"#channel 7: sensor not answering\r\n") == 1   # after 1 s, once a second
    assert set(frames) == {want}


@pytest.mark.parametrize("mode", MODES)
def test_the_values_the_sensors_read_come_back_through_serial_armature(firmware, mode, tmp_path):
    elves, sim = firmware
    _, channels = MODES[mode]
    if mode == "pot":                                      # a knee bends, an elbow straightens
        first, then = [2500, 1000, 0, 0, 0, 5000], [3000, 4500, 0, 0, 0, 5000]
        want = [tuple(pot_raw(v) for v in first), tuple(pot_raw(v) for v in then)]
    else:                                                  # an encoder crosses its seam
        first, then = [4090, 100, 2048, 1, 2, 3, 4, 5], [3, 200, 2048, 1, 2, 3, 4, 5]
        want = [tuple(first), tuple(then)]
    master, slave = os.openpty()
    port = os.ttyname(slave)
    arm = SerialArmature(port, channels=channels)
    arm.open()                                             # raw mode before the first byte
    proc = subprocess.Popen([str(sim), str(elves[mode]), "1.0", "0:" + ",".join(map(str, first)),
                             "0.5:" + ",".join(map(str, then))], stdout=master, stderr=subprocess.PIPE)
    try:                                                   # the cable stays in (master open)
        samples, deadline = [], time.monotonic() + 120
        while proc.poll() is None:
            assert time.monotonic() < deadline, "the simulation did not finish"
            if (s := arm.read(0.2)) is not None:
                samples.append(s)
        samples += iter(lambda: arm.read(0.5), None)       # what is still on the way
        assert arm.status is Status.CONNECTED
    finally:
        arm.close()
        os.close(slave)
        os.close(master)
        proc.wait(timeout=60)
    assert proc.returncode == 0, proc.stderr.read().decode()
    values = [s.values for s in samples]
    switch = values.index(want[1])
    assert values[:switch] == [want[0]] * switch and values[switch:] == [want[1]] * (len(values) - switch)
    assert 40 <= switch <= 52 and 95 <= len(values) <= 101     # the change at 0.5 s of 1 s
    assert [s.seq for s in samples] == list(range(len(samples)))
    assert arm.counters.errors == 0 and arm.parser.dropped == {} and arm.parser.skipped == 0
