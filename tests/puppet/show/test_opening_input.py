"""puppet live opens its device in a thread while it makes the window (puppet.inputs.OpeningInput):
the device it opens is the one asked for, a bad file or port is still one line, and a device
given up on (the window failed, Ctrl-C) is closed, not left reading."""
from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from puppet.errors import user_error_types
from puppet.paths import DEFAULT_CHARACTER, demo_take_of
from puppet.show.inputs import DeviceSpec, OpeningInput, ReaderInput, parse_device

DEMO = demo_take_of(DEFAULT_CHARACTER)


def readers() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "puppet-reader"]


def test_the_device_opened_beside_the_window_is_the_one_asked_for():
    source = OpeningInput(parse_device(f"replay:{DEMO}"), DEFAULT_CHARACTER).result()
    try:
        assert isinstance(source, ReaderInput) and source.name.startswith("replay")
        deadline = time.monotonic() + 10
        while source.bus.latest()[2] == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert source.bus.latest()[2] > 0                 # it reads the take
    finally:
        source.close()


def test_a_broken_armature_file_is_one_line_before_anything_opens(tmp_path):
    bad = tmp_path / "arm.toml"
    bad.write_text("[device\n")
    with pytest.raises(user_error_types()) as err:
        OpeningInput(None, DEFAULT_CHARACTER, str(bad))
    assert str(bad) in str(err.value) and "\n" not in str(err.value)


def test_an_absent_port_is_raised_where_the_device_is_taken(tmp_path):
    opening = OpeningInput(DeviceSpec("dynamixel", str(tmp_path / "ttyUSB9")), DEFAULT_CHARACTER)
    with pytest.raises(user_error_types()) as err:
        opening.result()
    assert "ttyUSB9" in str(err.value)


def test_a_device_given_up_on_is_closed_once_it_has_opened():
    before = len(readers())
    opening = OpeningInput(parse_device(f"replay:{Path(DEMO)}"), DEFAULT_CHARACTER)
    opening.abandon()                                     # at once: it may not be open yet
    deadline = time.monotonic() + 10
    while (not opening._done.is_set() or len(readers()) > before) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert opening._done.is_set() and len(readers()) == before
