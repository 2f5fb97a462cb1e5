"""The simulated serial armature (devices.sim.serial_board): a take streamed as protocol v1 on a pty
or, where a system has no ptys (Windows), on 127.0.0.1 TCP, read back by the real
SerialArmature through pyserial; and `puppet live --device sim` with a serial armature file."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import serial

from devices.armature_file import load_armature
from devices.reader import Reader
from devices.serial_armature import SerialArmature
from devices.sim.serial_board import serve_take
from devices.sim.take_raw import raw_stream
from shared import ROOT, wait_until
from takes.format import Take
from takes.reader import read_take

ARDUINO = ROOT / "config" / "armatures" / "arduino.toml"
DEMO = ROOT / "config" / "characters" / "kid" / "demo.take.jsonl"
ARMATURE = load_armature(ARDUINO)
STEP = 270 / 1023                    # one potentiometer step, degrees


@pytest.fixture(scope="module")
def swing():
    """Two seconds of the six channels swinging, each its own way, within the pots' range."""
    t = np.arange(200) * 0.01
    q = 100 * np.sin(2 * np.pi * np.outer(t, [0.5, 0.7, 0.9, 1.1, 1.3, 1.7]) + np.arange(6))
    return Take.from_arrays(ARMATURE.joints, t, np.clip(q, -30, 30) * [4, 4, 4, 4, 1, 1])


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_the_board_streams_the_take(swing, transport):
    """Every frame arrives, in order, as the raw values the calibration gives the take's angles."""
    values = []
    with serve_take(swing, speed=4.0, calibration=ARMATURE.calibration, transport=transport,
                    start=False) as board:
        assert board.path.startswith("socket://127.0.0.1:") == (transport == "tcp")
        source = SerialArmature(board.path, channels=ARMATURE.joints)
        with Reader(source, ARMATURE.calibration, on_sample=lambda s, a: values.append(s.values)):
            board.start()
            wait_until(lambda: len(values) >= swing.frames)
        assert board.done.is_set() and board.frames == swing.frames
    assert source.counters.errors == 0
    expected, _, _ = raw_stream(swing, ARMATURE.calibration)
    np.testing.assert_array_equal(values, expected)
    assert np.ptp(expected, axis=0).min() > 100       # every channel swung


def test_over_tcp_a_host_that_reconnects_gets_the_stream_again(swing):
    """A cable out and back: the board kept streaming, the new connection reads on from there."""
    with serve_take(swing, calibration=ARMATURE.calibration, loop=True, transport="tcp") as board:
        first = _lines(board.path, 20)
        second = _lines(board.path, 20)
        assert board.frames > 40
    for lines in (first, second):
        values = [[int(v) for v in line.split(b"*")[0].split(b",")] for line in lines[1:]]
        assert all(len(v) == 6 and all(0 <= x <= 1023 for x in v) for v in values)
    assert first[1:] != second[1:]                   # the take went on meanwhile


def _lines(url: str, n: int) -> list[bytes]:
    port = serial.serial_for_url(url, timeout=2.0)
    try:
        return [port.readline() for _ in range(n)]
    finally:
        port.close()


def test_an_unknown_transport_is_refused(swing):
    with pytest.raises(ValueError, match="transport 'usb'"):
        with serve_take(swing, transport="usb"):
            pass


def test_live_simulates_a_serial_armature_file(tmp_path):
    """`puppet live --device sim --armature arduino.toml`: a board streaming the demo take,
    read as a real one is; what it records is the demo's motion on those six joints."""
    take = tmp_path / "board.take.jsonl"
    done = subprocess.run(
        [sys.executable, "-m", "puppet", "live", "--headless", "--frames", "150", "--device", "sim",
         "--armature", str(ARDUINO), "--record", str(take)],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
        env={**os.environ, "SDL_VIDEODRIVER": "dummy"})
    assert done.returncode == 0, done.stderr
    assert "a simulated serial board, 6 channels" in done.stdout + done.stderr
    got, demo = read_take(take), read_take(DEMO)
    assert got.joints == ARMATURE.joints and got.frames > 20
    q, _ = demo.columns(ARMATURE.joints)
    lo, hi = q.min(axis=0) - 2 * STEP, q.max(axis=0) + 2 * STEP
    assert np.all((got.q >= lo) & (got.q <= hi))     # the demo's angles, nothing made up
    assert np.ptp(got.q, axis=0).max() > 5           # and the arms moved


NO_PTYS = textwrap.dedent("""
    import serial
    import os, sys, json, threading, queue
    for name in ("termios", "fcntl", "tty", "pty"):
        sys.modules[name] = None         # import raises ImportError, as on Windows
    del os.openpty
    from puppet.show.sim_armature import serve
    from devices.armature_file import load_armature
    from devices.serial_armature import SerialArmature
    armature = load_armature(sys.argv[1])
    ports, stop = queue.Queue(), threading.Event()
    threading.Thread(target=serve, args=(sys.argv[1], None),
                     kwargs=dict(say=ports.put, wait=stop.wait), daemon=True).start()
    port = ports.get(timeout=20)[5:]
    board = SerialArmature(port, channels=armature.joints)
    board.open()
    values = None
    for _ in range(200):
        sample = board.read(0.5)
        if sample is not None:
            values = sample.values
            break
    board.close()
    stop.set()
    print(json.dumps(dict(port=port, values=values)))
""")


def test_the_board_is_served_over_tcp_without_ptys():
    """Windows: no termios, no pty: the simulated board is on 127.0.0.1, read over socket://."""
    done = subprocess.run([sys.executable, "-c", NO_PTYS, str(ARDUINO)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.splitlines()[-1])
    assert out["port"].startswith("socket://127.0.0.1:")
    assert out["values"] == [512] * 6                # every channel at rest, as the file says
