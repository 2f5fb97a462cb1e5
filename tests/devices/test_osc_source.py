"""`--device osc:PORT`: joints from OSC over real UDP on 127.0.0.1, sent by python-osc's own
client; faults counted and survived; read by the reader thread and recorded into takes."""
import math
import socket
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import SimpleUDPClient

from devices.errors import DeviceError
from devices.osc_net import parse_endpoint
from devices.osc_source import OscSource
from devices.reader import Reader
from takes.reader import read_take
from takes.recorder import Recorder

JOINTS = ("waist", "neck", "shoulder_l", "elbow_l")


@pytest.fixture
def source():
    s = OscSource(0, JOINTS)          # port 0: any free port
    s.open()
    yield s
    s.close()


def client(source):
    return SimpleUDPClient("127.0.0.1", source.socket.getsockname()[1])


def bundle(*messages):
    b = OscBundleBuilder(IMMEDIATELY)
    for address, value in messages:
        m = OscMessageBuilder(address)
        m.add_arg(value)
        b.add_content(m.build())
    return b.build()


def degrees(sample):
    return [v / 1000 for v in sample.values]


def test_it_listens_on_loopback_only_unless_told():
    s = OscSource(0, JOINTS)
    s.open()
    try:
        assert s.socket.getsockname()[0] == "127.0.0.1"
    finally:
        s.close()


def test_a_message_moves_its_joint_and_the_others_keep_their_angle(source):
    c = client(source)
    c.send_message("/puppet/joint/elbow_l", 45.5)
    first = source.read(2.0)
    assert degrees(first) == [0, 0, 0, 45.5]
    c.send_message("/puppet/joint/neck", -12)          # an int is degrees too
    second = source.read(2.0)
    assert degrees(second) == [0, -12, 0, 45.5]
    assert (second.seq, source.counters.samples, source.counters.errors) == (1, 2, 0)
    assert first.t <= second.t <= time.monotonic()


def test_a_bundle_is_one_sample(source):
    c = client(source)
    c.send(bundle(("/puppet/joint/waist", 10.0), ("/puppet/joint/shoulder_l", 80.25),
                  ("/puppet/t", 1.5)))
    sample = source.read(2.0)
    assert degrees(sample) == [10, 0, 80.25, 0]
    assert source.read(0.05) is None                  # nothing more came
    assert source.counters.samples == 1


@pytest.mark.parametrize("data, kind", [
    (b"not osc at all", "bad packet"),
    (b"#bundle\x00\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\xff\xff", "empty"),        # a size past the end
    (bytes(65507), "bad packet"),                                          # the largest datagram
    (bundle(("/puppet/joint/tail", 3.0)).dgram, "address"),                      # no such joint
    (bundle(("/somewhere/else", 3.0)).dgram, "address"),
    (bundle(("/puppet/record", "start")).dgram, "address"),                      # no show control attached
    (bundle(("/puppet/joint/neck", "ten")).dgram, "type"),
    (bundle(("/puppet/joint/neck", True)).dgram, "type"),
    (bundle(("/puppet/joint/neck", float("nan"))).dgram, "type"),
    (bundle(("/puppet/joint/neck", 1e30)).dgram, "type"),                   # no pose is that
])
def test_bad_datagrams_are_counted_and_ignored(source, data, kind):
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.sendto(data, source.socket.getsockname())
    sender.close()
    assert source.read(0.3) is None
    assert source.counters.detail == {kind: 1}
    client(source).send_message("/puppet/joint/waist", 5.0)   # and it goes on
    assert degrees(source.read(2.0))[0] == 5.0


def test_a_64_kb_message_to_an_unknown_address_is_counted(source):
    c = client(source)
    c.send_message("/puppet/joint/x" + "x" * 65000, 1.0)
    assert source.read(0.3) is None
    assert source.counters.detail == {"address": 1}


def test_two_arguments_are_a_wrong_type(source):
    client(source).send_message("/puppet/joint/neck", [1.0, 2.0])
    assert source.read(0.3) is None
    assert source.counters.detail == {"type": 1}


def test_a_port_in_use_is_one_line_naming_it():
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    port = taken.getsockname()[1]
    try:
        with pytest.raises(DeviceError) as err:
            OscSource(port, JOINTS).open()
        assert str(err.value) == f"osc:{port}: cannot listen on 127.0.0.1:{port}: in use by another program"
    finally:
        taken.close()


def test_the_reader_thread_turns_it_into_radians_and_a_take_records_it(source, tmp_path):
    reader = Reader(source, source.calibration).start()
    path = tmp_path / "osc.take.jsonl"
    recorder = Recorder.for_reader(path, reader, {"character": "kid"})
    reader.on_sample = recorder.on_sample
    c = client(source)
    sent = [(-30.0, 5.5), (12.25, 170.0), (90.0, -90.0)]
    for shoulder, elbow in sent:
        c.send(bundle(("/puppet/joint/shoulder_l", shoulder), ("/puppet/joint/elbow_l", elbow)))
        deadline = time.monotonic() + 2.0
        while dict(zip(reader.bus.joints, reader.bus.latest()[0]))["elbow_l"] != pytest.approx(math.radians(elbow)):
            assert time.monotonic() < deadline, "the pose never arrived"
            time.sleep(0.002)
    reader.on_sample = None
    recorder.close()
    reader.stop()
    take = read_take(path)
    assert take.joints == JOINTS and take.header["device"]["kind"] == "osc"
    np.testing.assert_allclose(take.q[:, 2:], sent, atol=1e-9)
    assert take.calibration is not None and take.raw is not None    # it replays as it came


@given(st.one_of(st.integers(1, 65535).map(str),
                 st.tuples(st.sampled_from(["localhost", "10.0.0.2", "[::1]", "show.local"]),
                           st.integers(1, 65535)).map(lambda hp: f"{hp[0]}:{hp[1]}")))
@settings(max_examples=60)
def test_endpoints_parse(text):
    host, port = parse_endpoint(text)
    assert 1 <= port <= 65535
    assert host == ("127.0.0.1" if text.isdigit() else text.rpartition(":")[0].strip("[]"))


@pytest.mark.parametrize("text", ["", "0", "65536", "host:", "host:port", ":", "1.2.3.4:-5"])
def test_bad_endpoints_say_why(text):
    with pytest.raises(ValueError):
        parse_endpoint(text)
