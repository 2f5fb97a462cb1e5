"""devices.opener: one URL-like spec picks the source that opens it; the spellings users type
keep their meaning, and anything else is one message."""
import pytest
from hypothesis import given
from hypothesis import strategies as st

from devices.armature_file import load_armature
from devices.opener import (
    SOURCE_MODULES,
    USAGE,
    DeviceSpec,
    Setup,
    armature_source,
    open_source,
    parse_spec,
    source_class,
)
from devices.replay_source import ReplaySource
from devices.serial_armature import SerialArmature
from puppet.paths import DEFAULT_CHARACTER, SIM_ARMATURE, demo_take_of


@pytest.mark.parametrize("text, kind, target", [
    ("sim", "sim", None), ("sim:", "sim", None), ("mouse", "mouse", None),
    ("dynamixel", "dynamixel", None), ("dynamixel:/dev/ttyUSB0", "dynamixel", "/dev/ttyUSB0"),
    ("dynamixel:COM3", "dynamixel", "COM3"),
    ("serial", "serial", None), ("serial:socket://10.0.0.5:7000", "serial", "socket://10.0.0.5:7000"),
    ("serial:loop://", "serial", "loop://"),
    ("replay:takes/take-0001.take.jsonl", "replay", "takes/take-0001.take.jsonl"),
    ("osc:9000", "osc", "9000"), ("osc:192.168.1.20:9000", "osc", "192.168.1.20:9000"),
])
def test_the_spellings_users_type_name_their_device(text, kind, target):
    spec = parse_spec(text)
    assert spec == DeviceSpec(kind, target)
    assert parse_spec(str(spec)) == spec


@pytest.mark.parametrize("text", ["", "usb", "replay", "replay:", "osc", "dynamixel:", "serial:",
                                  "Dynamixel:/dev/ttyUSB0", "mouse:left", "sim:fast"])
def test_what_names_no_device_says_what_would(text):
    with pytest.raises(ValueError) as err:
        parse_spec(text)
    assert str(err.value) == USAGE


def test_a_bad_osc_endpoint_says_what_is_wrong_with_it():
    with pytest.raises(ValueError, match="expected a port 1 to 65535"):
        parse_spec("osc:99999")


@given(st.text(max_size=40))
def test_any_text_is_a_spec_that_reads_back_or_a_value_error(text):
    try:
        spec = parse_spec(text)
    except ValueError:
        return
    assert parse_spec(str(spec)) == spec


@pytest.mark.parametrize("kind", sorted(SOURCE_MODULES))
def test_each_kind_is_opened_by_the_source_class_that_declares_it(kind):
    cls = source_class(kind)
    assert cls.kind == kind and cls.__module__ == SOURCE_MODULES[kind]


def test_a_replay_spec_opens_the_take_looping():
    take = demo_take_of(DEFAULT_CHARACTER)
    source = open_source(parse_spec(f"replay:{take}"))
    assert isinstance(source, ReplaySource) and source.loop
    assert source.device_info() == {"kind": "replay", "take": str(take)}
    assert source.label == "replay demo"
    assert not open_source(parse_spec(f"replay:{take}"), Setup(loop=False)).loop


def test_an_armature_opens_its_own_kind_on_the_port_asked_or_its_file_s(tmp_path):
    armature = load_armature(SIM_ARMATURE)
    source = armature_source(armature, "socket://127.0.0.1:9")
    assert source.kind == "dynamixel" and source.address == "socket://127.0.0.1:9"
    assert source.channels == armature.channel_names
    assert source.device_info() == {"kind": "dynamixel", "port": "socket://127.0.0.1:9"}
    board = tmp_path / "board.toml"
    board.write_text('name = "b"\n[device]\nkind = "serial"\nport = "loop://"\nbaud = 57600\n'
                     '[[channel]]\njoint = "neck"\nraw_range = [0, 1023]\nangle_range = [-90.0, 90.0]\n')
    source = armature_source(load_armature(board))
    assert isinstance(source, SerialArmature) and source.label == "serial loop://"
    assert source.channels == ("neck",) and source.baudrate == 57600     # the file's, not defaults
