"""A port in words: what is wrong with a network port's URL, who holds a busy port, and a
port taken for one program alone (Linux's flock, seen in /proc/locks)."""
import os
import sys

import pytest

from devices.dynamixel import DynamixelArmature, scan
from devices.errors import DeviceError
from devices.port_source import PortBusy, hold_port, port_holders, release_port, url_problem
from devices.serial_armature import SerialArmature


@pytest.mark.parametrize("url, problem", [
    ("socket://localhost", "no port (expected socket://HOST:PORT)"),
    ("socket://:80", "no host (expected socket://HOST:PORT)"),
    ("socket://127.0.0.1:99999", "Port out of range 0-65535 (expected socket://HOST:PORT)"),
    ("rfc2217://board:0", "the port must be a number from 1 to 65535 (expected rfc2217://HOST:PORT)"),
    ("socket://[::1:80", "Invalid IPv6 URL (expected socket://HOST:PORT)"),
    ("SOCKET://localhost", "no port (expected SOCKET://HOST:PORT)"),
    ("socket://rfc2217://board:4000", "no port (expected socket://HOST:PORT)"),    # two schemes pasted
    ("socket://127.0.0.1:1?bar", "unknown option 'bar' after '?' (socket:// takes logging)"),
    ("socket://h:1?logging=bogus", "logging='bogus': expected one of debug, info, warning, error"),
    ("socket://h:1?logging", "logging='': expected one of debug, info, warning, error"),
    ("rfc2217://h:1?timeout=x", "timeout='x': expected a number of seconds"),
    ("rfc2217://h:1?poll_modem&speed=9", "unknown option 'speed' after '?' "
                                          "(rfc2217:// takes logging, ign_set_control, poll_modem, timeout)"),
])
def test_a_network_port_without_a_usable_host_and_port_is_said_plainly(url, problem):
    assert url_problem(url) == problem
    with pytest.raises(DeviceError) as err:
        SerialArmature(url).open()
    assert str(err.value) == f"serial port {url}: {problem}"
    with pytest.raises(DeviceError) as err:
        DynamixelArmature(url, [1]).open()
    assert str(err.value) == f"Dynamixel port {url}: {problem}"
    with pytest.raises(DeviceError) as err:
        scan(url, bauds=[57600])
    assert str(err.value) == f"Dynamixel port {url}: {problem}"


@pytest.mark.parametrize("url", ["socket://127.0.0.1:1", "socket://board.local:65535", "rfc2217://h:4000",
                                 "socket://h:1?logging=debug", "rfc2217://h:1?poll_modem&timeout=2.5",
                                 "/dev/ttyUSB0", "loop://", "COM3", "spy://socket://x"])
def test_a_port_that_may_open_is_left_to_the_real_open(url):
    assert url_problem(url) is None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="who holds a lock: Linux's /proc/locks")
def test_a_held_port_names_this_program_and_is_free_again_once_released(tmp_path):
    port = tmp_path / "ttyACM0"
    port.write_bytes(b"")
    assert port_holders(str(port)) == []
    fd = hold_port(str(port))
    assert fd is not None
    try:
        (holder,) = port_holders(str(port))
        assert holder.startswith(f"PID {os.getpid()} (")
        program = os.path.basename(sys.executable)
        assert holder[len(f"PID {os.getpid()} ("):].startswith(program), holder
        assert holder.endswith(")") and len(holder) <= len(f"PID {os.getpid()} ()") + 61
        with pytest.raises(PortBusy, match=rf"^port busy, held by PID {os.getpid()} \({program}"):
            hold_port(str(port))
        assert port_holders(str(port)) == [holder]          # the refused attempt left no lock
    finally:
        release_port(fd)
    assert port_holders(str(port)) == []
    again = hold_port(str(port))
    release_port(again)
    release_port(again)                                     # twice: nothing to do, no error


def test_a_port_that_cannot_be_opened_is_not_held():
    assert hold_port("/dev/ttyNOWHERE9") is None
    assert port_holders("/dev/ttyNOWHERE9") == []


def test_a_refused_network_port_says_so_in_words():
    import socket

    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]                    # closed again: nothing listens there
    url = f"socket://127.0.0.1:{port}"
    with pytest.raises(DeviceError) as err:
        SerialArmature(url).open()                   # pyserial: "Could not open port …: [Errno 111] …"
    assert str(err.value) == f"serial port {url}: cannot open it: Connection refused"


def test_a_port_error_is_its_reason_without_the_errno_or_the_ports_name():
    import serial

    from devices.port_source import port_error

    # as pyserial's posix open raises them: the errno, and a message naming the port again
    assert port_error(serial.SerialException(
        1, "could not open port /dev/ttyS0: [Errno 1] Operation not permitted: '/dev/ttyS0'")) \
        == "Operation not permitted"
    assert port_error(PermissionError(13, "Permission denied")) == "Permission denied"
