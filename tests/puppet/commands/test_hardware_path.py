"""The hardware path as a first-time user walks it, against the simulated Dynamixel bus or
a serial board on a pty: the armature file's device and port are the default, the run names
its device, what the firmware says is shown, a wrong line length is named in words."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from devices.serial_protocol import encode_frame
from devices.sim.bus import SimDynamixelBus
from shared import KID, SIM, RawPty, answer, at_realtime, one_line_error, puppet, puppet_prompting, read_until


def armature_on(tmp_path, port: str | None, name="mine") -> Path:
    """A copy of sim.toml, as the README says to make one, with device.port set."""
    text = SIM.read_text()
    if port is not None:
        text = text.replace('# port = "/dev/serial/by-id/', f'port = "{port}"\n# was: "/dev/serial/by-id/')
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace('name = "sim"', f'name = "{name}"'))
    return path


def kid_bus() -> SimDynamixelBus:
    bus = SimDynamixelBus()
    for i in range(1, 16):                # 14 joints and the jaw
        bus.add_servo(i, firmware=46, position=2048, return_delay=0)
    return bus


# -- 2. the armature file's device is the default -----------------------------------

@pytest.mark.parametrize("device", [None, "dynamixel"])
def test_live_reads_the_port_the_armature_file_names(tmp_path, device):
    with at_realtime(kid_bus().serve_pty()) as port:
        path = armature_on(tmp_path, port)
        args = ["live", "--headless", "--frames", 40, "--armature", path]
        r = puppet(*args, *(["--device", device] if device else []))
    assert r.returncode == 0, r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith(f"puppet live: dynamixel {port} (mine.toml): 40 frames headless"), last
    assert "simulated" not in last and " 0 samples/s" not in last


def test_a_file_without_a_port_says_where_to_set_it():
    line = one_line_error(puppet("live", "--headless", "--frames", 3, "--armature", SIM), "device.port")
    assert "puppet ports" in line and "--device sim" in line


def test_dynamixel_without_a_port_or_a_file_asks_which_port():
    one_line_error(puppet("live", "--headless", "--frames", 3, "--device", "dynamixel"),
                   "--device dynamixel", "which port")


def test_the_sim_armature_file_is_a_template_with_a_port_line():
    text = SIM.read_text()
    assert '# port = "/dev/serial/by-id/' in text       # commented: sim needs none
    assert "its own name" in text
    r = puppet("live", "--headless", "--frames", 20)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith("puppet live: sim: 14 simulated Dynamixel servos")


# -- 3, 4. a serial board on a pty: what its firmware says, and lines of the wrong length ----

POTS = """\
name = "pots"
[device]
kind = "serial"
port = "{port}"
[[channel]]
joint = "elbow_l"
raw_range = [0, 1023]
angle_range = [-135.0, 135.0]
[[channel]]
joint = "knee_r"
raw_range = [0, 1023]
angle_range = [-135.0, 135.0]
[[channel]]
joint = "neck"
units_per_turn = 4096
"""


class Board(threading.Thread):
    """A microcontroller on a pty: `values` a line at ~100 Hz, its "#" lines among them."""

    def __init__(self, values: int, info=("puppet_armature v1 sensor=as5600 channels=3",
                                          "channel 1: no magnet detected")):
        super().__init__(daemon=True)
        self.pty = RawPty()
        self.port = self.pty.port
        self.values, self.info = values, info
        self.done = threading.Event()

    def run(self):
        k = 0
        while not self.done.is_set():     # lines nobody reads yet are lost, as a board's are
            # the sketch repeats its status now and then: here every ~0.2 s, so that a
            # second of live sees it however late a loaded machine opens the port
            if k % 20 == 0:
                for line in self.info:
                    self.pty.offer(b"#" + line.encode() + b"\r\n")
            self.pty.offer(encode_frame([500 + (k + i) % 7 for i in range(self.values)]))
            k += 1
            time.sleep(0.01)

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.done.set()
        self.join()
        self.pty.close()


def pots_file(tmp_path, port) -> Path:
    path = tmp_path / "pots.toml"
    path.write_text(POTS.format(port=port))
    return path


def test_live_shows_the_firmware_lines_on_the_terminal(tmp_path):
    with Board(3) as board:
        r = puppet("live", "--headless", "--frames", 60, "--armature", pots_file(tmp_path, board.port))
    assert r.returncode == 0, r.stderr
    assert f"puppet live: serial {board.port} (pots.toml): firmware: channel 1: no magnet detected" \
        in r.stderr.splitlines()
    assert "firmware: puppet_armature v1 sensor=as5600 channels=3" in r.stderr


def _live_hud(tmp_path, values, until):
    """A headless LiveShow on the board; its HUD lines once `until(lines)` holds."""
    from devices.armature_file import load_armature
    from puppet.draw.window import open_screen
    from puppet.paths import DEFAULT_CHARACTER
    from puppet.show.hud import hud_lines
    from puppet.show.inputs import open_input
    from puppet.show.live import LiveOptions, LiveShow
    from rig.character import Character

    with Board(values) as board:
        path = pots_file(tmp_path, board.port)
        assert load_armature(path).device.port == board.port
        source = open_input(None, DEFAULT_CHARACTER, str(path))
        screen = open_screen((640, 360), headless=True)
        show = LiveShow(screen, Character.load(DEFAULT_CHARACTER), source, LiveOptions(fps=60))
        try:
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline:
                show.step()
                lines = hud_lines(show)
                if until(lines):
                    return lines
                time.sleep(0.02)
            raise AssertionError(lines)
        finally:
            show.close()
            source.close()
            screen.close()


def test_the_hud_shows_what_the_firmware_said(tmp_path):
    lines = _live_hud(tmp_path, 3, lambda ls: any("no magnet" in line for line in ls))
    assert "> firmware: channel 1: no magnet detected" in lines


def test_the_hud_names_a_wrong_line_length_in_words(tmp_path):
    lines = _live_hud(tmp_path, 2, lambda ls: any("a line" in line for line in ls))
    assert "last: the board sends 2 values a line; the file has 3 channels" in lines


def test_live_says_the_board_sends_too_few_values(tmp_path):
    with Board(2) as board:
        r = puppet("live", "--headless", "--frames", 90, "--armature", pots_file(tmp_path, board.port))
    assert r.returncode == 0, r.stderr
    assert f"puppet live: serial {board.port} (pots.toml): the board sends 2 values a line; " \
           "the file has 3 channels" in r.stderr.splitlines()


def test_calibrate_says_the_board_sends_too_many_values(tmp_path):
    with Board(4) as board:
        r = puppet("calibrate", pots_file(tmp_path, board.port), stdin=subprocess.DEVNULL)
    line = one_line_error(r, "the board sends 4 values a line; the file has 3 channels")
    assert line.startswith("puppet calibrate: no readings from ")


# -- 5. check compares an armature's channels with a character's joints ---------------


def test_check_names_a_channel_whose_joint_the_character_lacks(tmp_path):
    typo = tmp_path / "typo.toml"
    typo.write_text(SIM.read_text().replace('joint = "elbow_l"', 'joint = "elbo_l"'))
    r = puppet("check", KID, typo)
    assert r.returncode == 2, r.stdout
    lines = r.stdout.splitlines()
    assert ": ok: character 'kid'" in lines[0] and ": ok: armature 'sim'" in lines[1]
    assert lines[2] == (f"{typo} with {KID}: the character has no joint 'elbo_l' "
                        "(did you mean 'elbow_l'?): that channel would do nothing")


def test_check_of_a_matching_pair_is_ok():
    r = puppet("check", KID, SIM)
    assert r.returncode == 0, r.stdout
    assert r.stdout.splitlines()[-1] == (f"{SIM} with {KID}: ok: every channel drives a joint "
                                         f"or a swap set ('mouth')")


# -- 6. scan: rates as its help writes them, progress, the Return Delay Time -----------

def slow_bus() -> SimDynamixelBus:
    bus = SimDynamixelBus()
    bus.add_servo(1, firmware=46, return_delay=0)
    bus.add_servo(2, firmware=46, return_delay=250)       # the factory setting
    return bus


def test_scan_takes_1M_shows_progress_and_lists_the_return_delay():
    with at_realtime(slow_bus().serve_pty()) as port:
        r = puppet("scan", port, "--baud", "57600", "--baud", "1M", stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == ["puppet scan: 57600 baud … 0 servos", "puppet scan: 1M baud … 2 servos"]
    out = r.stdout.splitlines()
    assert out[0].split()[-2:] == ["return", "delay"]
    assert out[1].split()[-4:] == ["1000000", "0", "(0", "µs)"]
    assert out[2].split()[-4:] == ["1000000", "250", "(500", "µs)"]
    assert "servo 2: Return Delay Time is not 0" in r.stdout
    assert f"to set it to 0: puppet scan {port} --zero-return-delay" in r.stdout


@pytest.mark.parametrize("rate", ["1m", "fast", "0", "1.5"])
def test_scan_refuses_a_rate_it_cannot_read(rate):
    if rate == "1m":                                      # the same as 1M
        with at_realtime(SimDynamixelBus().serve_pty()) as port:
            assert puppet("scan", port, "--baud", rate).returncode == 1
        return
    one_line_error(puppet("scan", "/dev/null", "--baud", rate), "--baud", repr(rate))


def test_scan_sets_the_return_delay_to_0_when_the_user_says_yes():
    bus = slow_bus()
    with at_realtime(bus.serve_pty()) as port:
        master, slave = os.openpty()               # the user's terminal
        try:
            proc = subprocess.Popen([sys.executable, "-m", "puppet", "scan", port, "--baud", "1M"],
                                    stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            os.write(master, b"y\n")
            out, err = proc.communicate(timeout=60)
        finally:
            os.close(master)
            os.close(slave)
    assert proc.returncode == 0, err
    assert "set it to 0 now? [y/N]" in out and "Return Delay Time is now 0 on servo 2" in out
    assert bus.servo(2).table[9] == 0 and bus.servo(1).table[9] == 0


def test_live_says_how_to_fix_a_return_delay(tmp_path):
    bus = kid_bus()
    bus.servo(3).set("return_delay_time", 250)
    with at_realtime(bus.serve_pty()) as port:
        r = puppet("live", "--headless", "--frames", 5, "--armature", armature_on(tmp_path, port))
    assert r.returncode == 0, r.stderr
    assert (f"servo id 3: Return Delay Time is 250 (500 µs); 0 reads fastest: "
            f"`puppet scan {port} --zero-return-delay` sets it") in r.stderr


# -- 7. a port is one program's: the second is told who has it ----------------------

def test_a_second_puppet_on_the_same_port_is_told_who_holds_it(tmp_path):
    from devices.port_source import port_holders
    from puppet.show.sim_armature import SimArmatureProcess

    # the chain in a process of its own, so that it answers on time however busy this one is
    sim = SimArmatureProcess(SIM)
    port = sim.port
    try:
        path = armature_on(tmp_path, port)
        first = subprocess.Popen([sys.executable, "-m", "puppet", "live", "--headless", "--frames",
                                  "100000", "--armature", str(path)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 60
            while not port_holders(port) and time.monotonic() < deadline and first.poll() is None:
                time.sleep(0.1)
            assert port_holders(port), first.stderr.read() if first.poll() is not None else "no lock"
            second = puppet("live", "--headless", "--frames", 5, "--armature", path)
        finally:
            first.terminate()
            first.wait(timeout=30)
    finally:
        sim.stop()
    line = one_line_error(second, f"Dynamixel port {port}: cannot open it: port busy, held by PID {first.pid}")
    assert "puppet live" in line


def test_a_serial_port_is_opened_for_one_reader_only():
    from devices.errors import DeviceError
    from devices.serial_armature import SerialArmature

    with Board(3) as board:
        first = SerialArmature(board.port, channels=3)
        first.open()
        try:
            with pytest.raises(DeviceError, match=f"port busy, held by PID {os.getpid()} "):
                SerialArmature(board.port, channels=3).open()
        finally:
            first.close()
        again = SerialArmature(board.port, channels=3)
        again.open()                               # released on close
        again.close()


# -- 8. ports: a header and the stable names ------------------------------------------

def test_ports_lists_each_port_with_its_by_id_name_under_a_header(tmp_path):
    from serial.tools.list_ports_common import ListPortInfo

    from puppet.commands.ports import rows, stable_names

    master, slave = os.openpty()
    try:
        pts = os.ttyname(slave)
        folder = tmp_path / "by-id"
        folder.mkdir()
        link = folder / "usb-Arduino__www.arduino.cc__0043_95730333-if00"
        link.symlink_to(pts)
        lines = rows([ListPortInfo(pts), ListPortInfo("/dev/ttyS0")], stable_names(str(folder)))
    finally:
        os.close(master)
        os.close(slave)
    assert lines[0].split()[:4] == ["port", "stable", "name", "(/dev/serial/by-id)"]
    mine = next(line for line in lines if line.startswith(pts))
    assert mine.split()[1] == str(link)
    assert next(line for line in lines if line.startswith("/dev/ttyS0")).split()[1] == "-"


def test_puppet_ports_starts_with_its_header():
    r = puppet("ports")
    assert r.returncode == 0
    first = r.stdout.splitlines()[0]
    assert first.startswith("port ") or first.startswith("no serial ports found")


# -- 8. calibrate shows which way each joint turned, offers to flip it, keeps the comments ----

def test_calibrate_shows_each_joints_way_during_the_sweep_and_flips_on_consent(tmp_path):
    from devices.armature_file import load_armature

    bus = kid_bus()
    with at_realtime(bus.serve_pty()) as port:
        path = armature_on(tmp_path, port)
        before = load_armature(path).calibration.channels
        with puppet_prompting("calibrate", path) as proc:
            read_until(proc, "Hold the rest pose")
            answer(proc)
            read_until(proc, "counter-clockwise first")
            # elbow_r (id 4) is mounted mirrored (direction -1): turned the same way as
            # elbow_l (id 7), it shows clockwise
            for ticks in (2048 + 150, 2048 + 300, 2048 - 200, 2048):
                bus.set_position(4, ticks)
                bus.set_position(7, ticks)
                time.sleep(0.3)
            during = read_until(proc, "elbow_r: turned clockwise (-) on screen")
            if not any("elbow_l: turned" in line for line in during):
                during += read_until(proc, "elbow_l: turned")      # the same sample, next line
            answer(proc)                      # the sweep ends after what it showed
            read_until(proc, "elbow_r turned clockwise on screen when turned counter-clockwise "
                              "first: flip its direction? [y/N]")
            answer(proc, "y\n")
            out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert any("elbow_l: turned counter-clockwise (+) on screen" in line for line in during)
    # swept to -26.4° and 17.6° as mounted; flipped, it turns as elbow_l does
    assert "elbow_r: direction = 1, limits = [-17.6, 26.4] degrees" in out
    after = {c.joint: c for c in load_armature(path).calibration.channels}
    assert after["elbow_r"].direction == 1 and after["elbow_r"].limits == (-17.6, 26.4)
    assert after["elbow_l"].direction == 1 and after["elbow_l"].limits == (-17.6, 26.4)
    assert after["waist"].limits == before[0].limits          # did not move: kept
    text = path.read_text()
    for comment in ("# The simulated armature behind `puppet live`", "# was: \"/dev/serial/by-id/",
                    "# your copy: its own name", "the character's right side are mounted mirrored"):
        assert comment in text                                # the file's comments are kept


def test_saving_changes_only_the_values_and_keeps_every_comment(tmp_path):
    from devices.armature_file import load_armature, save_armature

    path = tmp_path / "arm.toml"
    path.write_text('# my armature, built 2026\nname = "arm"   # the name\n\n[device]\nkind = "serial"\n'
                    'port = "loop://"\n\n# the left elbow\n[[channel]]\njoint = "elbow_l"\n'
                    'units_per_turn = 4096\nrest = 1000      # measured by hand\n'
                    'limits = [-10.0, 10.0]   # degrees\n')
    arm = load_armature(path)
    cal = arm.calibration.replace_channel(0, rest=1234, limits=(-90.0, 45.5))
    save_armature(type(arm)(arm.name, arm.device, cal, path, arm.document))
    text = path.read_text()
    assert text.startswith('# my armature, built 2026\nname = "arm"   # the name\n')
    assert "# the left elbow\n[[channel]]\n" in text
    assert "rest = 1234      # measured by hand\n" in text
    assert "limits = [-90.0, 45.5]   # degrees\n" in text
    again = load_armature(path).calibration.channels[0]
    assert again.rest == 1234 and again.limits == (-90.0, 45.5) and again.direction == 1
