"""The commands as a user runs them: `puppet live`, `puppet check`, `puppet ports`, in a
subprocess. User errors are one line on stderr and status 2, never a traceback."""
import os
import subprocess
import sys

import numpy as np
import pygame
import pytest

from shared import KID, SIM, STICK_DIR, one_line_error, puppet


@pytest.mark.parametrize("args", [["--help"], ["calibrate", "--help"], ["live", "--help"]])
def test_help_imports_nothing_heavy(args):
    """--help is instant: no command imports numpy, pygame or a device's library to register."""
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "puppet", *args], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "usage: puppet" in r.stdout, r.stderr
    imported = {line.rsplit("|", 1)[-1].strip().split(".")[0]
                for line in r.stderr.splitlines() if line.startswith("import time:")}
    assert "puppet" in imported                  # the report is there to read
    assert not imported & {"numpy", "pygame", "serial", "dynamixel_sdk", "scipy", "PIL"}


def test_live_headless_runs_the_whole_path_with_the_simulated_armature(tmp_path):
    shot = tmp_path / "live.png"
    r = puppet("live", "--headless", "--frames", 120, "--screenshot", shot)
    assert r.returncode == 0, r.stderr
    assert "120 frames" in r.stdout and "latency" in r.stdout      # samples reached the screen
    image = pygame.image.load(str(shot))
    assert image.get_size() == (1280, 720)
    background = image.get_at((1279, 719))
    drawn = sum(image.get_at((x, y)) != background for x in range(0, 1280, 8) for y in range(0, 720, 8))
    assert drawn > 0.08 * (160 * 90)                               # the kid is there
    # and moving: half a second later in the demo take the kid stands otherwise
    later = tmp_path / "later.png"
    r = puppet("live", "--headless", "--frames", 150, "--screenshot", later)
    assert r.returncode == 0, r.stderr
    a, b = (pygame.surfarray.array3d(pygame.image.load(str(p))).swapaxes(0, 1).astype(int)
            for p in (shot, later))
    changed = np.any(a != b, axis=-1)
    changed[:200, :480] = False                                    # the HUD: rates and counts
    assert changed.sum() > 2000


def test_without_any_display_live_says_so_and_runs_headless(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER")}
    r = puppet("live", "--device", "mouse", "--frames", 30, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith("puppet live: no display")
    assert (tmp_path / "puppet-live.png").is_file()


@pytest.mark.parametrize("args, words", [
    (["--size", "12x"], ["--size", "WIDTHxHEIGHT", "'12x'"]),
    (["--size", "99999x720"], ["--size"]),
    (["--fps", "0"], ["--fps"]),
    (["--device", "usb"], ["--device", "'usb'"]),
    (["--mapping", "cubic"], ["--mapping"]),
    (["--character", "/nowhere/character.toml"], ["/nowhere/character.toml", "no such file"]),
    (["--device", "replay:/nowhere.take.jsonl"], ["/nowhere.take.jsonl"]),
    (["--device", "dynamixel:/dev/ttyNOWHERE"], ["/dev/ttyNOWHERE"]),
    (["--device", "serial:/dev/ttyNOWHERE"], ["--armature"]),
    (["--armature", "/nowhere.toml", "--device", "dynamixel:/dev/ttyUSB7"], ["/nowhere.toml"]),
    (["--screenshot", "/nowhere/shot.png"], ["--screenshot", "/nowhere"]),
    (["--record", "/nowhere/show.take.jsonl", "--device", "mouse"], ["/nowhere"]),
])
def test_live_refuses_bad_arguments_files_and_ports_in_one_line(args, words):
    one_line_error(puppet("live", "--headless", "--frames", 3, *args), *words)


def test_an_absent_serial_port_is_one_line(tmp_path):
    armature = tmp_path / "pots.toml"
    armature.write_text('[device]\nkind = "serial"\n\n[[channel]]\njoint = "elbow_l"\n'
                        'raw_range = [0, 1023]\nangle_range = [-135.0, 135.0]\n')
    line = one_line_error(puppet("live", "--headless", "--frames", 3, "--device",
                                 "serial:/dev/ttyNOWHERE", "--armature", armature))
    assert "/dev/ttyNOWHERE" in line


def test_a_broken_character_file_is_one_line(tmp_path):
    bad = tmp_path / "character.toml"
    bad.write_text(KID.read_text().replace('kind = "radial", length = 50', 'kind = "hinge", length = 50'))
    (tmp_path / "kid.png").write_bytes((KID.parent / "kid.png").read_bytes())
    one_line_error(puppet("live", "--headless", "--frames", 3, "--character", bad), str(bad))


def test_live_records_a_take_headless(tmp_path):
    take = tmp_path / "show.take.jsonl"
    r = puppet("live", "--headless", "--frames", 60, "--device", "mouse", "--record", take)
    assert r.returncode == 0, r.stderr
    assert f"wrote {take}" in r.stdout
    assert puppet("check", take).returncode == 0


def test_check_tells_characters_armatures_and_takes_apart():
    r = puppet("check", KID, SIM, KID.parent / "demo.take.jsonl")
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert "character 'kid'" in lines[0] and "14 joints" in lines[0]
    assert "armature 'sim'" in lines[1] and "14 channels" in lines[1]
    assert "take: 14 joints" in lines[2]


def test_check_warns_of_a_part_past_the_picture(tmp_path):
    import shutil

    stick = STICK_DIR
    shutil.copytree(stick, tmp_path / "stick")
    f = tmp_path / "stick" / "character.toml"
    f.write_text(f.read_text().replace("tip = { at = [200, 50], width = 50 }", "tip = { at = [200, -20], width = 50 }"))
    r = puppet("check", f)
    assert r.returncode == 0 and ": ok:" in r.stdout
    assert "warning: head reaches past the picture's edge" in r.stdout
    assert "warning" not in puppet("check", stick / "character.toml").stdout


def test_check_names_each_bad_file_on_its_own_line(tmp_path):
    broken = tmp_path / "broken.toml"
    broken.write_text("name = \n")
    other = tmp_path / "other.toml"
    other.write_text('title = "not puppet"\n')
    r = puppet("check", KID, broken, other, tmp_path / "missing.toml")
    assert r.returncode == 2 and "Traceback" not in r.stdout + r.stderr
    assert len(r.stdout.splitlines()) == 1 and ": ok:" in r.stdout
    lines = r.stderr.splitlines()          # the errors, as every command prints them
    assert len(lines) == 3
    assert lines[0].startswith(f"puppet check: {broken}") and "TOML" in lines[0]
    assert lines[1].startswith(f"puppet check: {other}") and "neither" in lines[1]
    assert lines[2].startswith(f"puppet check: {tmp_path / 'missing.toml'}")


def test_ports_lists_the_serial_ports():
    from serial.tools import list_ports

    r = puppet("ports")
    assert r.returncode == 0 and r.stderr == ""
    ports = sorted(list_ports.comports(), key=lambda p: p.device)   # what pyserial finds here
    lines = r.stdout.splitlines()
    if not ports:
        assert lines == ["no serial ports found (is the adapter plugged in? on Linux, is it in dmesg?)"]
        return
    assert lines[0].split()[0] == "port"             # a table: its head, then a line a port
    assert len(lines) == 1 + len(ports)
    for line, port in zip(lines[1:], ports):         # in the order of their names
        assert line.split()[0] == port.device
        if port.description not in ("", "n/a"):
            assert port.description in line           # "USB <-> Serial Converter", "Arduino Uno"


def test_ctrl_c_stops_live_and_the_simulated_armature_with_it():
    import signal
    import time

    p = subprocess.Popen([sys.executable, "-m", "puppet", "live", "--headless", "--frames", "1000000"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 30
        children = []
        while not children and time.monotonic() < deadline:
            time.sleep(0.2)
            children = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True,
                                      text=True).stdout.split()
        assert children, "the simulated armature did not start"
        time.sleep(1.0)                              # let the show get going
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130 and "Traceback" not in err
    deadline = time.monotonic() + 10
    while any(os.path.exists(f"/proc/{c}") for c in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(os.path.exists(f"/proc/{c}") for c in children)
