"""Show control over real UDP, sent and answered through python-osc's own client: the live
and play windows headless, record, marker, pause and a switch of character; names from the
network never leave config/characters; bad packets counted; the commands' options."""
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pygame
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pythonosc.osc_message import OscMessage
from pythonosc.udp_client import SimpleUDPClient

from devices.reader import Reader
from devices.replay_source import ReplaySource
from puppet.draw.window import open_screen
from puppet.errors import UserError
from puppet.osc.control import CHARACTERS, ShowControl, resolve_character
from puppet.show.inputs import MouseInput
from puppet.show.live import LiveOptions, LiveShow
from puppet.show.play import PlayInput, PlayShow
from rig.character import Character
from shared import KID, one_line_error, puppet
from takes.reader import read_take

SCREEN_SIZE = (640, 360)            # the screen fixture's (conftest.py)

DEMO = KID.parent / "demo.take.jsonl"


@pytest.fixture
def characters(tmp_path):
    """A characters folder with the kid and a second character, `twin`."""
    root = tmp_path / "characters"
    shutil.copytree(KID.parent, root / "kid")
    shutil.copytree(KID.parent, root / "twin")
    toml = root / "twin" / "character.toml"
    toml.write_text(toml.read_text().replace('name = "kid"', 'name = "twin"', 1))
    return root


@pytest.fixture
def live(screen, characters, tmp_path, monkeypatch):
    """A headless LiveShow with show control on a free port; (show, control, client)."""
    monkeypatch.chdir(tmp_path)                      # takes/ goes here
    control = ShowControl(characters)
    listener = control.listen("127.0.0.1", 0)
    show = LiveShow(screen, Character.load(KID), MouseInput(), LiveOptions(hooks=(control,)))
    client = SimpleUDPClient("127.0.0.1", listener.sock.getsockname()[1])
    client._sock.settimeout(5.0)
    yield show, control, client
    show.close()
    control.close()
    pygame.event.clear()


def ask(show, client, address, *args):
    """Send a command, let the show run frames until it is answered: the answer's args."""
    client.send_message(address, list(args))
    deadline = time.monotonic() + 5.0
    client._sock.settimeout(0.02)
    while time.monotonic() < deadline:
        show.step()
        try:
            data, _ = client._sock.recvfrom(65536)
        except socket.timeout:
            continue
        msg = OscMessage(data)
        assert msg.address == "/puppet/state"
        return msg.params
    raise AssertionError(f"{address}: no answer")


def test_record_start_marker_stop_makes_a_take_with_the_cue(live, tmp_path):
    show, control, client = live
    recording, paused, character, take, what = ask(show, client, "/puppet/record", "start")
    assert (recording, paused, character) == (1, 0, "kid")
    assert take.endswith("take-0001.take.jsonl") and what == f"recording {take}"
    for _ in range(5):
        show.step()
    assert ask(show, client, "/puppet/marker", "act two")[4].startswith("act two at")
    assert ask(show, client, "/puppet/record", "start")[0] == 1       # already: stays on
    recording, _, _, take_after, what = ask(show, client, "/puppet/record", "stop")
    assert (recording, take_after) == (0, "") and what.startswith(f"wrote {take}")
    saved = read_take(tmp_path / take)
    assert [m.label for m in saved.markers] == ["act two"] and saved.frames >= 5
    assert control.done == 4 and control.counters.errors == 0


def test_pause_toggles_and_sets(live):
    show, _, client = live
    assert ask(show, client, "/puppet/pause")[1] == 1 and show.paused
    assert ask(show, client, "/puppet/pause", 1)[1] == 1 and show.paused
    assert ask(show, client, "/puppet/pause", 0)[1] == 0 and not show.paused


def test_state_answers_without_changing_anything(live):
    show, control, client = live
    assert ask(show, client, "/puppet/state") == [0, 0, "kid", "", "state"]


def test_switching_character_keeps_the_show_running(live):
    show, _, client = live
    before = show.drawer
    assert ask(show, client, "/puppet/character", "twin")[2:] == ["twin", "", "character twin"]
    assert show.character.name == "twin" and show.drawer is not before
    assert ask(show, client, "/puppet/character", "kid/character.toml")[2] == "kid"
    for _ in range(3):
        show.step()


@pytest.mark.parametrize("name", ["../../etc/passwd", "/etc/passwd", "kid/../../kid",
                                  "nobody", "kid/kid.png", "", "."])
def test_a_name_that_leads_out_of_the_characters_or_nowhere_is_refused(live, name):
    show, _, client = live
    _, _, character, _, what = ask(show, client, "/puppet/character", name)
    assert character == "kid" and what.startswith("cannot switch:")


def test_a_link_out_of_the_characters_folder_is_refused(characters, tmp_path):
    outside = tmp_path / "outside"
    shutil.copytree(KID.parent, outside)
    (characters / "sneaky").symlink_to(outside, target_is_directory=True)
    with pytest.raises(UserError, match="not inside"):
        resolve_character("sneaky", characters)
    assert resolve_character("twin", characters) == (characters / "twin" / "character.toml").resolve()


@given(st.text(max_size=40))
@settings(max_examples=200)
def test_any_name_resolves_inside_the_folder_or_not_at_all(name):
    try:
        path = resolve_character(name)
    except UserError:
        return
    assert path.is_relative_to(CHARACTERS.resolve()) and path.name == "character.toml"


def test_bad_packets_unknown_addresses_and_wrong_types_are_counted_and_ignored(live):
    show, control, client = live
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for data in (b"garbage", bytes(65507)):
        raw.sendto(data, (client._address, client._port))
    raw.close()
    client.send_message("/puppet/launch", "rockets")
    client.send_message("/puppet/record", "maybe")
    client.send_message("/puppet/marker", 3.5)
    client.send_message("/puppet/character", [])
    deadline = time.monotonic() + 5.0
    while control.counters.errors < 6 and time.monotonic() < deadline:
        show.step()
    assert control.counters.detail == {"bad packet": 2, "address": 1, "type": 3}
    assert ask(show, client, "/puppet/state")[:3] == [0, 0, "kid"]        # still listening


def test_play_pauses_the_take_itself(screen, characters):
    replay = ReplaySource(DEMO, loop=True)
    source = PlayInput(Reader(replay, replay.calibration).start(), replay)
    control = ShowControl(characters)
    listener = control.listen("127.0.0.1", 0)
    show = PlayShow(screen, Character.load(KID), source, LiveOptions(hooks=(control,)))
    client = SimpleUDPClient("127.0.0.1", listener.sock.getsockname()[1])
    try:
        assert ask(show, client, "/puppet/pause")[1] == 1 and replay.paused
        assert ask(show, client, "/puppet/pause")[1] == 0 and not replay.paused
    finally:
        show.close()
        control.close()
        source.close()


def test_the_background_is_the_colour_asked_for(screen):
    show = LiveShow(screen, Character.load(KID), MouseInput(), LiveOptions(background=(0, 255, 0)))
    try:
        show.show_hud = False
        show.step()
        corner = pygame.surfarray.array3d(screen.renderer.to_surface())[0, -1]
        np.testing.assert_array_equal(corner, [0, 255, 0])
    finally:
        show.close()


# -- the commands ------------------------------------------------------------------------

@pytest.fixture
def taken_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    yield s.getsockname()[1]
    s.close()


@pytest.mark.parametrize("command", [["live", "--device", "mouse"], ["play", DEMO]])
def test_a_control_port_in_use_is_one_line_and_status_2(command, taken_port):
    one_line_error(puppet(*command, "--headless", "--frames", 3, "--control", taken_port),
                   f"127.0.0.1:{taken_port}", "in use")


def test_an_osc_device_port_in_use_is_one_line_and_status_2(taken_port):
    one_line_error(puppet("live", "--headless", "--frames", 3, "--device", f"osc:{taken_port}"),
                   f"osc:{taken_port}", "in use")


@pytest.mark.parametrize("args, words", [
    (["--osc-out", "9000"], ["--osc-out", "HOST:PORT"]),
    (["--osc-out", "localhost:99999"], ["--osc-out", "99999"]),
    (["--vmc-out", "localhost:x"], ["--vmc-out"]),
    (["--control", "host:"], ["--control"]),
    (["--device", "osc:"], ["--device"]),
    (["--device", "osc:70000"], ["--device", "70000"]),
    (["--background", "green"], ["--background", "green"]),
    (["--osc-out", "no.such.host.invalid:9000"], ["--osc-out", "no.such.host.invalid"]),
])
def test_bad_show_options_are_one_line(args, words):
    one_line_error(puppet("live", "--headless", "--frames", 3, "--device", "mouse", *args), *words)


def test_live_driven_by_osc_sends_osc_out_on_keyed_green(tmp_path):
    """The whole chain in the command: OSC in on one port, OSC out to a python-osc server,
    show control on the device's own port, a green key colour behind the puppet."""
    from pythonosc.dispatcher import Dispatcher
    from pythonosc.osc_server import BlockingOSCUDPServer

    got = []
    d = Dispatcher()
    d.map("/puppet/joint/elbow_l", lambda address, value: got.append(value))
    server = BlockingOSCUDPServer(("127.0.0.1", 0), d)
    server.timeout = 0.05
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    shot = tmp_path / "green.png"
    proc = subprocess.Popen([sys.executable, "-m", "puppet", "live", "--headless", "--frames", "400",
                             "--device", f"osc:{port}", "--background", "#00ff00",
                             "--osc-out", f"127.0.0.1:{server.server_address[1]}",
                             "--screenshot", str(shot)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=tmp_path)
    client = SimpleUDPClient("127.0.0.1", port)
    client._sock.settimeout(0.05)
    answer = None
    try:
        deadline = time.monotonic() + 60
        while (len(got) < 5 or answer is None) and time.monotonic() < deadline:
            client.send_message("/puppet/joint/elbow_l", 33.0)
            if answer is None:
                client.send_message("/puppet/state", [])
                try:
                    answer = OscMessage(client._sock.recvfrom(65536)[0]).params
                except (socket.timeout, ConnectionRefusedError):
                    pass
            server.handle_request()
            assert proc.poll() is None, proc.stderr.read()
    finally:
        out, err = proc.communicate(timeout=120)
        server.server_close()
    assert proc.returncode == 0, err
    assert got[-1] == pytest.approx(33.0) and answer[:3] == [0, 0, "kid"]
    image = pygame.image.load(str(shot))
    assert tuple(image.get_at((1279, 719)))[:3] == (0, 255, 0)


def test_osc_out_of_the_mouse_sends_the_joints_of_the_character_switched_to(live, characters):
    from puppet.osc.links import PoseLink
    from puppet.osc.out import OscOut, UdpTargets

    toml = characters / "twin" / "character.toml"
    toml.write_text(toml.read_text().replace('"elbow_l"', '"cubit_l"'))
    show, _, client = live
    out = OscOut(UdpTargets([("127.0.0.1", 9)]), show.character.joint_names)
    link = PoseLink(out, show.drive, "127.0.0.1:9", show.character)
    show.hooks += (link,)
    ask(show, client, "/puppet/character", "twin")
    show.step()
    assert "cubit_l" in link.out.joints and "elbow_l" not in link.out.joints
    assert link.out.counters is out.counters                       # the same targets, counted on


def test_vmc_out_follows_a_switch_of_character(live):
    from puppet.osc.links import PoseLink
    from puppet.osc.out import UdpTargets
    from puppet.osc.vmc import VmcOut

    show, _, client = live
    out = VmcOut(UdpTargets([("127.0.0.1", 9)]), show.character.joint_names, show.character)
    link = PoseLink(out, show.drive, "127.0.0.1:9", show.character)
    show.hooks += (link,)
    ask(show, client, "/puppet/character", "twin")
    show.step()
    assert link.out.character is show.character and show.character.name == "twin"
    assert out.counters.sent > 0                       # the mouse's pose, once a frame
    from puppet.show.hud import hud_lines
    lines = hud_lines(show)
    assert f"vmc out 127.0.0.1:9: {out.counters.sent} sent, 0 dropped" in lines
    assert any(line.startswith("control on 127.0.0.1:") for line in lines)


def test_a_borderless_window_has_no_border():
    s = open_screen((320, 200), headless=True, borderless=True)
    try:
        assert s.window.borderless
    finally:
        s.close()


def test_play_keys_the_background_too(tmp_path):
    shot = tmp_path / "play.png"
    r = puppet("play", DEMO, "--headless", "--frames", 5, "--background", "#FF00ff",
               "--borderless", "--screenshot", shot)
    assert r.returncode == 0, r.stderr
    assert tuple(pygame.image.load(str(shot)).get_at((1279, 719)))[:3] == (255, 0, 255)


def test_control_on_the_osc_devices_own_port_is_that_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    r = puppet("live", "--headless", "--frames", 3, "--device", f"osc:{port}", "--control", port)
    assert r.returncode == 0, r.stderr
