"""What Windows and macOS rely on, tested here on Linux: the Dynamixel path on ports without
a file descriptor (pyserial URLs: socket://, loop://; Windows' COM ports wait the same way,
in pyserial's read), the simulated chain served over TCP where there are no ptys, and the
code importing and running with fcntl, termios, tty and pty unavailable."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from devices.dynamixel import DynamixelArmature
from devices.dynamixel_port import BlockingPortHandler
from devices.errors import DeviceError
from devices.sim.bus import SimDynamixelBus
from devices.source import Status
from shared import ROOT, as_the_reader, served_apart
from test_dynamixel import IDS, chain, open_armature, whole_sample


class PyserialWaits(BlockingPortHandler):
    use_select = False          # the no-fd path, on a pty that has one


@pytest.mark.parametrize("fast", [True, False])
def test_armature_reads_over_socket_url(fast):
    bus = chain(46 if fast else 38)
    with served_apart(bus, tcp=True) as url, as_the_reader():
        assert url.startswith("socket://127.0.0.1:")
        arm = DynamixelArmature(url, IDS)
        open_armature(arm)
        try:
            assert arm._port.fd is None and arm.mode == ("fast" if fast else "sync")
            bus.set_position(3, -5000)
            bus.set_position(16, 0x00FDFFFF)      # stuffed on the wire
            sample = whole_sample(arm)
            assert sample.values[2] == -5000 and sample.values[15] == 0x00FDFFFF
            assert sample.values[0] == 10
        finally:
            arm.close()


def test_socket_bridge_lost_and_back():
    bus = chain()
    with served_apart(bus, tcp=True) as url, as_the_reader():
        arm = DynamixelArmature(url, IDS)
        open_armature(arm)
        try:
            bus.unplug()
            assert arm.read(0.2) is None and arm.status is Status.RECONNECTING
            assert arm.counters.detail["disconnect"] == 1
            bus.replug()
            bus.set_position(1, 1234)
            assert whole_sample(arm).values[0] == 1234
            assert arm.status is Status.CONNECTED and arm.counters.reconnects == 1
        finally:
            arm.close()


def test_silent_servo_over_socket_is_left_out_not_waited_on_for_ever():
    bus = chain()
    bus.drop_replies(5)
    with served_apart(bus, tcp=True) as url, as_the_reader():
        arm = DynamixelArmature(url, [i for i in IDS if i != 5] + [5])
        with pytest.raises(DeviceError, match=r"servo id 5 does not answer"):
            arm.open()


def test_loop_url_opens_and_says_no_servo_answers():
    """loop:// hands the host its own bytes back: no servo there, said in one line."""
    arm = DynamixelArmature("loop://", [1])
    with pytest.raises(DeviceError, match=r"^Dynamixel port loop:// at 1000000 baud: servo id 1 does not answer"):
        arm.open()


def test_unknown_url_is_one_line():
    with pytest.raises(DeviceError, match=r"^Dynamixel port nosuch://x: cannot open it: "):
        DynamixelArmature("nosuch://x", [1]).open()


def test_pyserial_wait_on_a_pty():
    bus = chain()
    with served_apart(bus) as path, as_the_reader():
        arm = DynamixelArmature(path, IDS, port_class=PyserialWaits)
        open_armature(arm)
        try:
            assert arm._port.fd is None
            bus.set_position(7, 777)
            assert whole_sample(arm).values[6] == 777
        finally:
            arm.close()


NO_POSIX = textwrap.dedent("""
    import serial, dynamixel_sdk        # pyserial picks its own platform backend first
    import os, sys, json, threading, queue
    for name in ("termios", "fcntl", "tty", "pty"):
        sys.modules[name] = None         # import raises ImportError, as on Windows
    del os.openpty
    from puppet.show.sim_armature import has_ptys, serve
    from devices.armature_file import load_armature
    from devices.dynamixel import DynamixelArmature
    import importlib
    import puppet.cli, puppet.show.inputs, puppet.show.live, puppet.draw.window, devices.serial_armature  # noqa: F401
    from puppet.commands import command_modules
    for name in command_modules():
        importlib.import_module("puppet.commands." + name)
    armature = load_armature(sys.argv[1])
    ports, stop = queue.Queue(), threading.Event()
    threading.Thread(target=serve, args=(sys.argv[1], None),
                     kwargs=dict(say=ports.put, wait=stop.wait), daemon=True).start()
    port = ports.get(timeout=20)[5:]
    arm = DynamixelArmature(port, armature.ids, armature.device.baud)
    arm.open()
    values = None
    for _ in range(200):
        sample = arm.read(0.5)
        if sample is not None and None not in sample.values:
            values = sample.values
            break
    arm.close()
    stop.set()
    print(json.dumps(dict(has_ptys=has_ptys(), port=port, values=values,
                          posix=[m for m in ("termios", "fcntl", "tty", "pty")
                                 if sys.modules.get(m) is not None])))
""")


def test_runs_without_fcntl_termios_or_ptys():
    """The simulated armature of `puppet live` chooses TCP and is read over socket://."""
    armature = ROOT / "config" / "armatures" / "sim.toml"
    done = subprocess.run([sys.executable, "-c", NO_POSIX, str(armature)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.splitlines()[-1])
    assert out["has_ptys"] is False and out["port"].startswith("socket://127.0.0.1:")
    assert out["values"] == [2048] * 14           # every servo at rest, as sim.toml says
    assert out["posix"] == []


def test_bus_without_ptys_says_serve_tcp(monkeypatch):
    import devices.sim.bus as simbus
    monkeypatch.setattr(simbus, "termios", None)
    with pytest.raises(RuntimeError, match="serve_tcp"):
        with SimDynamixelBus().serve_pty():
            pass


def test_console_without_the_signs_gets_ascii():
    """A command printing "→" and "°" on a cp1252 or ASCII console (Windows, a C locale)."""
    code = ("from puppet.console import ascii_fallback; ascii_fallback(); "
            "print('arrival → frame, 45° at 12 µs, ≥ 85 %')")
    for encoding, expect in (("cp1252", "arrival -> frame, 45° at 12 µs, >= 85 %"),
                             ("ascii", "arrival -> frame, 45 deg at 12 us, >= 85 %"),
                             ("utf-8", "arrival → frame, 45° at 12 µs, ≥ 85 %")):
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, cwd=ROOT,
                              env={**os.environ, "PYTHONIOENCODING": encoding})
        assert done.returncode == 0, done.stderr
        assert done.stdout.decode(encoding).strip() == expect

