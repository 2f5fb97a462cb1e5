"""Swap states over OSC: `--osc-out` bundles carry `/puppet/swap/<set> <shape>` as of each
sample (parsed by python-osc from real UDP datagrams), and `--device osc:PORT` takes the
same addresses in."""
from __future__ import annotations

import socket
import time

import numpy as np
import pytest
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.osc_packet import OscPacket
from pythonosc.udp_client import SimpleUDPClient

from devices.osc_source import OscSource
from devices.reader import Reader
from devices.replay_source import ReplaySource
from devices.swap_channels import SwapBoard
from puppet.osc.out import OscOut, UdpTargets
from rig.character import Character
from shared import KID
from takes.format import Take
from takes.swap_track import SwapTrack


@pytest.fixture
def listener():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def datagrams(sock, n):
    out = []
    while len(out) < n:
        try:
            data, _ = sock.recvfrom(65536)
        except socket.timeout:
            break
        out.append({m.message.address: list(m.message.params) for m in OscPacket(data).messages})
    return out


def test_each_bundle_carries_every_swap_set_as_of_its_sample(listener):
    kid = Character.load(KID)
    t = np.arange(0, 0.5, 0.005)                       # 200 samples/s
    take = Take.from_arrays(["neck"], t, np.zeros((len(t), 1)),
                            swaps=[(0.0, "mouth", "closed"), (0.1, "mouth", "open"),
                                   (0.25, "eyes", "closed"), (0.3, "mouth", "round")])
    replay = ReplaySource(take)
    reader = Reader(replay, replay.calibration)
    targets = UdpTargets([listener.getsockname()])
    out = OscOut(targets, reader.joints, swaps=reader.swaps, swap_specs=kid.swaps.swaps)
    reader.taps.append(out.tap)
    with reader:
        got = datagrams(listener, len(t))
    targets.close()
    assert len(got) == len(t)                          # one bundle a sample: device rate
    track = SwapTrack(take.swaps)
    for bundle in got:
        (at,) = bundle["/puppet/t"]
        state = track.at(round(at, 6))
        assert bundle["/puppet/swap/mouth"] == [state["mouth"]]
        assert bundle["/puppet/swap/eyes"] == [state.get("eyes", "open")]   # its default before
        assert set(bundle) == {"/puppet/joint/neck", "/puppet/t", "/puppet/swap/mouth", "/puppet/swap/eyes"}
    mouths = [b["/puppet/swap/mouth"][0] for b in got]
    assert mouths.index("open") == 20 and mouths.index("round") == 60   # at the sample, exactly


def test_the_render_loops_pose_carries_the_boards_state_too(listener):
    kid = Character.load(KID)
    board = SwapBoard()
    targets = UdpTargets([listener.getsockname()])
    out = OscOut(targets, kid.joint_names, swaps=board, swap_specs=kid.swaps.swaps)
    rest = np.zeros(len(kid.joint_names))
    out.pose(rest, 1.0)
    board.set("mouth", "wide")                          # the voice, from its own thread
    out.pose(rest, 1.1)
    first, second = datagrams(listener, 2)
    targets.close()
    assert first["/puppet/swap/mouth"] == ["closed"] and second["/puppet/swap/mouth"] == ["wide"]
    assert second["/puppet/joint/neck"] == [0.0] and second["/puppet/t"] == [pytest.approx(0.1)]


def test_a_character_without_swap_sets_sends_the_bundle_as_before(listener):
    targets = UdpTargets([listener.getsockname()])
    out = OscOut(targets, ["neck"], swaps=SwapBoard())
    out.pose(np.array([0.5]), 2.0)
    (bundle,) = datagrams(listener, 1)
    targets.close()
    assert set(bundle) == {"/puppet/joint/neck", "/puppet/t"}


def _bundle(*messages):
    b = OscBundleBuilder(IMMEDIATELY)
    for address, *values in messages:
        m = OscMessageBuilder(address)
        for v in values:
            m.add_arg(v)
        b.add_content(m.build())
    return b.build()


def test_swap_addresses_in_choose_drawings_and_bad_ones_are_counted():
    kid = Character.load(KID)
    sets = {s.name: s.names for s in kid.swaps.swaps}
    source = OscSource(0, kid.joint_names, swap_sets=sets)
    reader = Reader(source, source.calibration).start()
    client = SimpleUDPClient("127.0.0.1", source.socket.getsockname()[1])

    def until(pred):
        deadline = time.monotonic() + 5
        while not pred() and time.monotonic() < deadline:
            time.sleep(0.01)
        return pred()

    try:
        client.send_message("/puppet/swap/mouth", "open")
        assert until(lambda: reader.swaps.state.get("mouth") == "open")
        client.send_message("/puppet/swap/mouth", 3)                 # an index: "round"
        assert until(lambda: reader.swaps.state.get("mouth") == "round")
        client.send(_bundle(("/puppet/joint/neck", 10.0), ("/puppet/swap/eyes", "closed")))
        assert until(lambda: reader.swaps.state.get("eyes") == "closed")
        assert dict(zip(reader.bus.joints, reader.bus.latest()[0]))["neck"] == pytest.approx(np.radians(10.0))
        assert reader.swaps.device_sets == {"mouth", "eyes"}       # the blinks leave them alone
        for address, value in (("/puppet/swap/ears", "up"), ("/puppet/swap/mouth", "smile"),
                               ("/puppet/swap/mouth", 9), ("/puppet/swap/mouth", 1.5)):
            client.send_message(address, value)
        assert until(lambda: source.counters.detail.get("type", 0) == 3
                     and source.counters.detail.get("address", 0) == 1)
        assert reader.swaps.state == {"mouth": "round", "eyes": "closed"}
    finally:
        reader.stop()
