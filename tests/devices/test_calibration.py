"""Calibration (raw -> radians and back) and armature files."""
import math
import textwrap
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.armature_file import load_armature, save_armature
from devices.calibration import Calibration, ChannelCalibration, FilterSettings
from devices.dynamixel import DynamixelArmature
from devices.errors import DeviceConfigError
from devices.opener import armature_source
from devices.serial_armature import SerialArmature

STEP = 2 * math.pi / 4096          # one raw step of a 12-bit encoder, in radians


def encoder(joint="elbow_l", rest=2048, direction=1, limits=None):
    return ChannelCalibration(joint=joint, rest=rest, direction=direction, units_per_turn=4096,
                              limits=limits)


def pot(joint="knee_r", rest=512, direction=1, limits=None):
    return ChannelCalibration(joint=joint, rest=rest, direction=direction, raw_range=(0, 1023),
                              angle_range=(-135.0, 135.0), limits=limits)


def test_encoder_angles_are_relative_to_rest_counter_clockwise_positive():
    cal = Calibration((encoder(rest=1000), encoder("neck", rest=1000, direction=-1)))
    t = cal.tracker()
    np.testing.assert_allclose(t.update((1000, 1000)), [0, 0])
    np.testing.assert_allclose(t.update((2024, 2024)), [math.pi / 2, -math.pi / 2])
    assert t.pose((1000 + 512, 1000)) == pytest.approx({"elbow_l": math.pi / 4, "neck": 0.0})


def test_potentiometer_maps_its_raw_range_onto_its_angle_range():
    t = Calibration((pot(rest=0), pot("hip", rest=511.5))).tracker()
    np.testing.assert_allclose(np.degrees(t.update((1023, 1023))), [270.0, 135.0])
    np.testing.assert_allclose(np.degrees(t.update((0, 0))), [0.0, -135.0])
    # potentiometers do not wrap: a big jump is a big move, not a turn
    np.testing.assert_allclose(np.degrees(t.update((1023, 1023))), [270.0, 135.0])


def test_a_potentiometer_mounted_the_other_way_round_turns_the_joint_the_other_way():
    # the same knee bend raises one pot's reading and lowers its mirror image's
    t = Calibration((pot("knee_r", rest=500), pot("knee_l", rest=500, direction=-1))).tracker()
    np.testing.assert_allclose(np.degrees(t.update((600, 400))), [100 * 270 / 1023] * 2)
    np.testing.assert_allclose(np.degrees(t.update((600, 600))), [100 * 270 / 1023, -100 * 270 / 1023])
    np.testing.assert_allclose(np.degrees(t.update((0, 1023))), [-500 * 270 / 1023, -523 * 270 / 1023])


def test_a_mirrored_potentiometer_in_a_file_drives_its_joint_backwards(tmp_path):
    text = SERIAL.replace("rest = 500\n", "rest = 500\ndirection = -1\n")
    knee, _ = load_armature(write(tmp_path, text)).calibration.channels
    assert knee.direction == -1 and knee.raw_range == (0, 1023)
    t = load_armature(write(tmp_path, text, "again.toml")).calibration.tracker()
    assert math.degrees(t.update((500 + 1023 // 3, 2048))[0]) == pytest.approx(-341 * 270 / 1023)
    # and a replay's raw values (to_raw) come back as the mirrored pot would send them
    raw = Calibration((knee,)).to_raw([math.radians(-90.0)])
    assert raw.tolist() == [500 + round(90 * 1023 / 270)]


def test_a_calibration_made_from_a_list_is_the_same_immutable_calibration():
    chans = [encoder(), pot()]
    cal = Calibration(chans)
    chans.append(encoder("neck"))                  # the caller's list changes afterwards: no matter
    assert cal.channels == (encoder(), pot()) and len(cal) == 2
    assert cal == Calibration((encoder(), pot())) and hash(cal) == hash(Calibration((encoder(), pot())))


def test_limits_clamp_but_the_joint_keeps_its_true_position():
    t = Calibration((encoder(limits=(-90.0, 45.0)),)).tracker()
    assert math.degrees(t.update((2048 + 1000,))[0]) == pytest.approx(45.0)
    assert math.degrees(t.update((2048,))[0]) == pytest.approx(0.0)
    assert math.degrees(t.update((2048 - 1500,))[0]) == pytest.approx(-90.0)
    assert math.degrees(t.update((2048 + 256,))[0]) == pytest.approx(22.5)


def test_a_silent_channel_keeps_its_last_angle():
    t = Calibration((encoder(), encoder("neck"))).tracker()
    assert t.update((None, None)).tolist() == [0.0, 0.0]         # nothing yet: rest pose
    first = t.update((3072, 1024))
    np.testing.assert_allclose(t.update((None, 2048)), [first[0], 0.0])
    np.testing.assert_allclose(t.update((3072 + 10, None)), [first[0] + 10 * STEP, 0.0])


def test_first_reading_is_taken_on_the_turn_nearest_rest():
    t = Calibration((encoder(rest=4000),)).tracker()
    assert t.update((100,))[0] == pytest.approx(196 * STEP)      # just past the seam, not -343°


@settings(max_examples=200)
@given(rest=st.integers(0, 4095), direction=st.sampled_from([1, -1]),
       start=st.floats(-math.pi * 0.99, math.pi * 0.99),
       steps=st.lists(st.floats(-0.49 * 2 * math.pi, 0.49 * 2 * math.pi), max_size=40))
def test_a_joint_moving_through_the_seam_has_a_continuous_angle(rest, direction, start, steps):
    """Readings wrap at 4096 -> 0; the angle does not, however many turns the joint makes."""
    cal = Calibration((encoder(rest=rest, direction=direction),))
    t = cal.tracker()
    truth = start
    for step in [0.0] + steps:
        truth += step
        raw = round(rest + direction * truth / STEP) % 4096
        assert abs(t.update((raw,))[0] - truth) <= STEP


@given(st.lists(st.tuples(st.floats(-179, 179), st.floats(-130, 130)), min_size=1, max_size=20))
def test_the_inverse_round_trips_within_one_raw_step(poses):
    """A replay turns recorded angles into raw values; reading them back gives the angles."""
    cal = Calibration((encoder(rest=37, direction=-1), pot(rest=100)))
    whole_take = cal.to_raw(np.radians(poses))         # (samples, channels) at once
    for (enc_deg, pot_deg), row in zip(poses, whole_take):
        angles = np.radians([enc_deg, pot_deg])
        raw = cal.to_raw(angles)
        assert 0 <= raw[0] < 4096 and raw.dtype == np.int64
        assert raw.tolist() == row.tolist()
        back = cal.tracker().update(raw)
        assert abs(back[0] - angles[0]) <= STEP
        assert abs(back[1] - angles[1]) <= math.radians(270 / 1023)


# -- armature files ---------------------------------------------------------------------

GOOD = """\
name = "bench-arm"
comment = "kept"

[device]
kind = "dynamixel"
port = "/dev/ttyUSB0"
baud = 1000000
latency_ms = 1

[[channel]]
joint = "neck"
id = 1
rest = 2048
direction = 1
units_per_turn = 4096
limits = [-60.0, 60.0]
filter = { mincutoff = 1.5, beta = 0.05 }
note = "the bent one"

[[channel]]
joint = "elbow_l"
id = 3
rest = 1000
direction = -1
"""

SERIAL = """\
name = "pots"
[device]
kind = "serial"
port = "loop://"
[[channel]]
joint = "knee_r"
rest = 500
raw_range = [0, 1023]
angle_range = [-135.0, 135.0]
[[channel]]
joint = "hip_r"
units_per_turn = 4096
"""


def write(tmp_path, text, name="arm.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_a_good_file_loads_with_defaults_filled_in(tmp_path):
    arm = load_armature(write(tmp_path, GOOD))
    assert arm.name == "bench-arm"
    assert (arm.device.kind, arm.device.port, arm.device.baud) == ("dynamixel", "/dev/ttyUSB0", 1000000)
    assert arm.joints == ("neck", "elbow_l") and arm.ids == (1, 3)
    neck, elbow = arm.calibration.channels
    assert neck.limits == (-60.0, 60.0)
    assert neck.filter == FilterSettings(mincutoff=1.5, beta=0.05, dcutoff=1.0)
    assert elbow.units_per_turn == 4096 and elbow.direction == -1 and elbow.limits is None
    assert elbow.filter is None


def test_a_serial_file_loads_and_makes_a_serial_armature(tmp_path):
    arm = load_armature(write(tmp_path, SERIAL))
    assert arm.device.baud == 115200
    knee, hip = arm.calibration.channels
    assert knee.raw_range == (0, 1023) and hip.rest == 2048 and hip.id is None
    src = armature_source(arm)
    assert isinstance(src, SerialArmature)
    assert src.channels == ("knee_r", "hip_r") and src.url == "loop://"
    assert armature_source(arm, port="socket://localhost:7").url == "socket://localhost:7"


def test_a_dynamixel_file_makes_a_dynamixel_armature(tmp_path):
    src = armature_source(load_armature(write(tmp_path, GOOD)), port="/dev/ttyUSB7")
    assert isinstance(src, DynamixelArmature)
    assert src.ids == (1, 3) and src.channels == ("neck", "elbow_l") and src.baudrate == 1000000


BAD = [
    ("[device]\nkind = 'dynamixel'\n", "channel: no [[channel]] tables"),
    ("x = 1\n[[channel]]\njoint='a'\nid=1\n", "device: missing [device] table"),
    ("[device]\nkind = 'usb'\n", "device.kind: expected one of 'dynamixel', 'serial', got 'usb'"),
    ("[device]\nkind = 'serial'\nbaud = -5\n", "device.baud: expected a positive whole number, got -5"),
    ("[device]\nkind = 'serial'\nport = 7\n", "device.port: expected a port name or URL, got 7"),
    ("[device]\nkind = 'dynamixel'\n[[channel]]\njoint = 'neck'\n",
     "channel[0] (neck): id: missing"),
    ("[device]\nkind = 'dynamixel'\n[[channel]]\njoint = 'neck'\nid = 300\n",
     "channel[0] (neck): id: expected a Dynamixel id 0..252, got 300"),
    ("[device]\nkind = 'dynamixel'\n[[channel]]\njoint = 'neck'\nid = 1\n[[channel]]\njoint = 'arm'\nid = 1\n",
     "channel[1] (arm): id: 1 is also used by channel[0]"),
    ("[device]\nkind = 'dynamixel'\n[[channel]]\njoint = 'neck'\nid = 1\n[[channel]]\njoint = 'neck'\nid = 2\n",
     "channel[1] (neck): joint: 'neck' is also used by channel[0]"),
    ("[device]\nkind = 'serial'\n[[channel]]\nid = 1\n", "channel[0]: joint: expected the name"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\nrest = 'up'\n",
     "channel[0] (hip): rest: expected a number, got 'up'"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\ndirection = 2\n",
     "channel[0] (hip): direction: expected 1 or -1, got 2"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\ndirection = true\n",
     "channel[0] (hip): direction: expected 1 or -1, got True"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\n",
     "channel[0] (hip): units_per_turn: missing: give units_per_turn"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 0\n",
     "channel[0] (hip): units_per_turn: must be > 0, got 0"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nraw_range = [0, 1023]\n",
     "channel[0] (hip): angle_range: missing (raw_range and angle_range go together)"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nraw_range = [5, 5]\nangle_range = [0, 90]\n",
     "channel[0] (hip): raw_range: the two ends must differ, got [5, 5]"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nraw_range = [0]\nangle_range = [0, 90]\n",
     "channel[0] (hip): raw_range: expected two numbers [a, b], got [0]"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\nraw_range = [0, 1]\n"
     "angle_range = [0, 1]\n", "channel[0] (hip): units_per_turn: give either"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'a'\nunits_per_turn = 4096\n"
     "[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\nlimits = [10, -10]\n",
     "channel[1] (hip): limits: expected [low, high] with low < high, got [10, -10]"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\n"
     "filter = { min_cutoff = 1.0 }\n",
     "channel[0] (hip): filter: unknown key 'min_cutoff' (known: mincutoff, beta, dcutoff)"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = 4096\n"
     "filter = { mincutoff = 0 }\n", "channel[0] (hip): filter.mincutoff: must be > 0, got 0"),
    ("[device]\nkind = 'serial'\n[[channel]]\njoint = 'hip'\nunits_per_turn = nan\n",
     "channel[0] (hip): units_per_turn: expected a number, got nan"),
    ("name = 'x'\n[device\n", "not valid TOML: "),
]


@pytest.mark.parametrize("text, message", BAD)
def test_a_bad_file_names_file_channel_key_and_fault_in_one_line(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(DeviceConfigError) as info:
        load_armature(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ")
    assert message in msg
    assert "\n" not in msg


def test_a_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(DeviceConfigError, match="no such file"):
        load_armature(tmp_path / "nope.toml")


def test_a_file_without_a_port_needs_one_for_a_source(tmp_path):
    arm = load_armature(write(tmp_path, SERIAL.replace('port = "loop://"\n', "")))
    with pytest.raises(DeviceConfigError, match="device.port: not set"):
        armature_source(arm)
    assert armature_source(arm, port="loop://").url == "loop://"


def test_save_writes_the_calibration_and_keeps_everything_else(tmp_path):
    path = write(tmp_path, GOOD)
    arm = load_armature(path)
    cal = arm.calibration.replace_channel(1, rest=1234, limits=(-45.5, 90.0))
    cal = cal.replace_channel(0, limits=None)
    save_armature(type(arm)(arm.name, arm.device, cal, arm.path, arm.document))
    doc = tomllib.loads(path.read_text())
    assert doc["comment"] == "kept" and doc["device"]["latency_ms"] == 1
    assert doc["channel"][0]["note"] == "the bent one"
    assert "limits" not in doc["channel"][0]
    assert doc["channel"][1]["rest"] == 1234 and doc["channel"][1]["limits"] == [-45.5, 90.0]
    assert "limits = [-45.5, 90.0]\n" in path.read_text()      # short arrays stay on one line
    again = load_armature(path)
    assert again.calibration == cal and again.device == arm.device


def test_save_to_a_new_file_carries_the_unknown_keys_along(tmp_path):
    arm = load_armature(write(tmp_path, GOOD))
    copy = save_armature(arm, tmp_path / "copy.toml")
    doc = tomllib.loads(copy.read_text())
    assert doc["comment"] == "kept" and doc["channel"][0]["note"] == "the bent one"
    assert load_armature(copy).calibration == arm.calibration
