"""Armature channels that choose swap drawings: a button or a potentiometer on a serial
armature (values on the line, read through pyserial from a pty), a Dynamixel servo used
as a jaw; the file's [[channel]] swap = "SET", shapes = { name = [low, high] | value }."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from devices.armature_file import load_armature, save_armature
from devices.errors import DeviceConfigError
from devices.reader import Reader
from devices.serial_protocol import encode_frame
from devices.swap_channels import SwapBoard, SwapChannel, SwapChannels
from shared import KID, ROOT, wait_until

BOARD = """name = "pots"
[device]
kind = "serial"
port = "{port}"
baud = 115200

[[channel]]
joint = "neck"
raw_range = [0, 1023]
angle_range = [-135.0, 135.0]

[[channel]]           # a trigger under the performer's finger: the mouth
swap = "mouth"
shapes = { closed = [0, 299], round = [300, 599], open = [600, 1023] }

[[channel]]
joint = "elbow_l"
raw_range = [0, 1023]
angle_range = [-135.0, 135.0]

[[channel]]           # a button: the eyes
swap = "eyes"
shapes = { open = 0, closed = 1 }
"""


def board_file(tmp_path, port="/dev/null", text=BOARD) -> Path:
    path = tmp_path / "pots.toml"
    path.write_text(text.replace("{port}", port))
    return path


class Board:
    """A microcontroller on a pty sending `frame` (which the test changes) at ~200 Hz."""

    def __init__(self, frame):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.port = os.ttyname(self.slave)
        self.frame = list(frame)
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self.done.is_set():
            try:
                os.write(self.master, encode_frame(self.frame))
            except BlockingIOError:
                pass
            time.sleep(0.005)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.done.set()
        self.thread.join()
        os.close(self.master)
        os.close(self.slave)


def test_the_file_places_swap_channels_among_the_joints(tmp_path):
    a = load_armature(board_file(tmp_path))
    assert a.joints == ("neck", "elbow_l")                   # the calibration's channels
    assert a.channel_names == ("neck", "swap:mouth", "elbow_l", "swap:eyes")
    mouth, eyes = a.swaps
    assert (mouth.position, eyes.position) == (1, 3)
    assert mouth.shape_of(450) == "round" and eyes.shape_of(1) == "closed"
    assert eyes.shape_of(7) is None                          # in no range: the shape stays


@pytest.mark.parametrize("channel, words", [
    ('swap = "mouth"\nshapes = { closed = [0, 500], open = [400, 1023] }', ["shapes.open", "overlaps", "'closed'"]),
    ('swap = "mouth"', ["shapes", "expected a table"]),
    ('swap = "mouth"\njoint = "neck"\nshapes = { a = 1 }', ["joint", "not both"]),
    ('swap = "mouth"\nshapes = { a = [9, 3] }', ["shapes.a", "low <= high"]),
    ('swap = "mouth"\nshapes = { a = "x" }', ["shapes.a", "expected a number"]),
    ('swap = 3\nshapes = { a = 1 }', ["swap", "swap set"]),
    ('swap = "mouth"\nshapes = { a = 1 }\nrest = 5', ["rest", "not a key of a swap channel"]),
])
def test_a_bad_swap_channel_is_one_line_naming_the_file_and_key(tmp_path, channel, words):
    text = BOARD.split("[[channel]]           # a trigger")[0] + "[[channel]]\n" + channel + "\n"
    path = board_file(tmp_path, text=text)
    with pytest.raises(DeviceConfigError) as e:
        load_armature(path)
    message = str(e.value)
    assert message.startswith(str(path)) and "channel[1]" in message and "\n" not in message
    for w in words:
        assert w in message, message
    r = subprocess.run([sys.executable, "-m", "puppet", "check", str(path)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_dynamixel_swap_channel_needs_its_servo_id(tmp_path):
    text = (ROOT / "config/armatures/sim.toml").read_text() + '\n[[channel]]\nswap = "mouth"\nshapes = { closed = 0 }\n'
    path = tmp_path / "jaw.toml"
    path.write_text(text)
    with pytest.raises(DeviceConfigError, match=r"swap mouth\): id: expected a Dynamixel id"):
        load_armature(path)


def test_check_names_a_swap_set_or_shape_the_character_lacks(tmp_path):
    def check(text):
        path = board_file(tmp_path, text=text)
        return subprocess.run([sys.executable, "-m", "puppet", "check", str(KID), str(path)],
                              capture_output=True, text=True, timeout=120)
    good = check(BOARD)
    assert good.returncode == 0, good.stdout + good.stderr
    assert "every channel drives a joint or a swap set ('mouth', 'eyes')" in good.stdout
    no_set = check(BOARD.replace('swap = "eyes"', 'swap = "ears"'))
    assert no_set.returncode == 2 and "no swap set 'ears'" in no_set.stdout
    assert "its sets: 'mouth', 'eyes'" in no_set.stdout
    no_shape = check(BOARD.replace("round = [300", "smile = [300"))
    assert no_shape.returncode == 2 and "has no shape 'smile'" in no_shape.stdout


def test_calibrating_and_saving_keeps_the_swap_channels_where_they_are(tmp_path):
    path = board_file(tmp_path)
    a = load_armature(path)
    changed = type(a)(a.name, a.device, a.calibration.replace_channel(1, rest=700), a.path,
                      a.document, a.swaps)
    save_armature(changed)
    text = path.read_text()
    assert "# a button: the eyes" in text and "# a trigger under the performer's finger" in text
    again = load_armature(path)
    assert again.channel_names == a.channel_names and again.swaps == a.swaps
    assert again.calibration.channels[1].rest == 700


def test_a_button_and_a_trigger_on_the_line_choose_the_drawings(tmp_path):
    with Board([512, 100, 512, 0]) as board:
        a = load_armature(board_file(tmp_path, board.port))
        from devices.opener import armature_source
        reader = Reader(armature_source(a), a.calibration, swap_channels=a.swap_channels).start()
        seen = []
        reader.taps.append(lambda sample, angles: seen.append(sample.values))
        try:
            wait_until(lambda: reader.swaps.state == {"mouth": "closed", "eyes": "open"})
            board.frame = [1023, 700, 0, 1]               # trigger pulled, button pressed
            wait_until(lambda: reader.swaps.state == {"mouth": "open", "eyes": "closed"})
            board.frame = [1023, 450, 0, 0]
            wait_until(lambda: reader.swaps.state == {"mouth": "round", "eyes": "open"})
            pose = dict(zip(reader.bus.joints, reader.bus.latest()[0]))
            assert pose["neck"] == pytest.approx(np.radians(135.0), abs=1e-3)   # joints untouched
            assert pose["elbow_l"] == pytest.approx(np.radians(-135.0), abs=1e-3)
            assert seen and all(len(v) == 2 for v in seen)  # the taps see the joints' values
            assert reader.swaps.device_sets == {"mouth", "eyes"}
        finally:
            reader.stop()


ranges = st.lists(st.integers(0, 4000), min_size=2, max_size=12, unique=True).map(sorted)


@given(ranges, st.integers(-10, 4100))
def test_a_value_chooses_the_range_it_is_in_and_nothing_between(edges, value):
    pairs = [(edges[k], edges[k + 1] - 1) for k in range(0, len(edges) - 1, 2) if edges[k] <= edges[k + 1] - 1]
    ch = SwapChannel("s", tuple((f"s{k}", float(lo), float(hi)) for k, (lo, hi) in enumerate(pairs)), 0)
    inside = [f"s{k}" for k, (lo, hi) in enumerate(pairs) if lo <= value <= hi]
    assert ch.shape_of(value) == (inside[0] if inside else None)
    board = SwapBoard()
    board.set("s", "before")
    SwapChannels([ch], 1).read((value,), board)
    assert board.state["s"] == (inside[0] if inside else "before")   # a dead band holds
    for k, (lo, hi) in enumerate(pairs):
        assert ch.shape_of(ch.value_of(f"s{k}")) == f"s{k}"


def mouths_seen(source, kinds: int, limit: float = 15.0) -> list[str]:
    """The mouth's shapes on the source's swap board, in order, until `kinds` of them came."""
    seen: list[str] = []
    deadline = time.monotonic() + limit
    while len(set(seen)) < kinds and time.monotonic() < deadline:
        mouth = source.swaps.state.get("mouth")
        if mouth and (not seen or seen[-1] != mouth):
            seen.append(mouth)
        time.sleep(0.005)
    return seen


def test_a_simulated_serial_board_sends_the_demo_takes_mouth_on_its_trigger(tmp_path):
    """`--device sim` with a serial armature file: the board streams the demo take, its swap
    lines as the values of the file's swap channels, in their places on the line."""
    from puppet.show.inputs import open_sim

    source = open_sim(KID, str(board_file(tmp_path, "/dev/null")))
    try:
        seen = mouths_seen(source, 3)
        assert len(set(seen)) >= 3, seen                      # the demo talks through the trigger
        assert source.swaps.state.get("eyes") == "open"       # the button: its first shape
        assert "2 channels and 2 for the mouth, eyes" in source.name
    finally:
        source.close()


def test_the_default_simulated_armature_talks_through_its_jaw_servo():
    """`puppet live` with no options: sim.toml's 15th servo, turned as the demo take's mouth
    says, read through the real dynamixel-sdk, chooses the kid's mouth."""
    from puppet.show.inputs import open_sim

    source = open_sim(KID)
    try:
        seen = mouths_seen(source, 4)
        assert set(seen) == {"closed", "open", "wide", "round"}, seen
        assert source.swaps.device_sets == {"mouth"}
        assert "14 simulated Dynamixel servos and 1 for the mouth" in source.name
    finally:
        source.close()
