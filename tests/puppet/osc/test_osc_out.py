"""`--osc-out` and `--vmc-out` over real UDP to python-osc's own server: every sample of the
reader thread one bundle, the bytes python-osc's builder would make, a receiver that is
absent or never reads never stopping the sender; the VMC quaternions against the planar
angles of the character's own mesh."""
import math
import socket
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.osc_packet import OscPacket
from pythonosc.osc_server import BlockingOSCUDPServer

from devices.reader import Reader
from devices.replay_source import ReplaySource
from puppet.osc.bundle import BundleTemplate
from puppet.osc.out import OscOut, UdpTargets
from puppet.osc.vmc import (
    BONES,
    JOINT_BONES,
    PARENT,
    T_POSE,
    VmcOut,
    moved_parts,
    planar_quaternions,
    rest_offsets,
)
from shared import KID

DEMO = KID.parent / "demo.take.jsonl"


class Receiver:
    """python-osc's blocking UDP server, served by one thread on 127.0.0.1: every message, in order."""

    def __init__(self):
        self.got = []
        self._lock = threading.Lock()
        d = Dispatcher()
        d.set_default_handler(self._keep)
        self.server = BlockingOSCUDPServer(("127.0.0.1", 0), d)
        self.address = self.server.server_address
        self._thread = threading.Thread(target=self.server.serve_forever, args=(0.05,), daemon=True)
        self._thread.start()

    def _keep(self, address, *args):
        with self._lock:
            self.got.append((address, args))

    def messages(self, address):
        with self._lock:
            return [args for a, args in self.got if a == address]

    def wait_for(self, address, n, timeout=5.0):
        deadline = time.monotonic() + timeout
        while len(self.messages(address)) < n and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.messages(address)

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def receiver():
    r = Receiver()
    yield r
    r.close()


def python_osc_bundle(messages):
    b = OscBundleBuilder(IMMEDIATELY)
    for address, args in messages:
        m = OscMessageBuilder(address)
        for code, value in args:
            m.add_arg(value, code)
        b.add_content(m.build())
    return b.build().dgram


names = st.text(st.characters(min_codepoint=97, max_codepoint=122), min_size=1, max_size=20)
floats32 = st.floats(-1e6, 1e6, width=32)


@given(st.lists(st.tuples(names, floats32, st.floats(-1e9, 1e9), names, st.integers(-2**31, 2**31 - 1)),
                min_size=1, max_size=8))
@settings(max_examples=80)
def test_a_filled_template_is_the_bundle_python_osc_builds(rows):
    layout = [("/" + a, [("f", None), ("d", None), ("s", s), ("i", i)]) for a, _, _, s, i in rows]
    template = BundleTemplate(layout)
    got = bytes(template.fill([f for _, f, *_ in rows], [d for _, _, d, *_ in rows]))
    want = python_osc_bundle([("/" + a, [("f", f), ("d", d), ("s", s), ("i", i)])
                              for a, f, d, s, i in rows])
    assert got == want
    assert [m.message.params for m in OscPacket(got).messages] == \
        [[f, d, s, i] for _, f, d, s, i in rows]


def replay_reader(speed=1.0):
    replay = ReplaySource(DEMO, speed=speed)
    return Reader(replay, replay.calibration), replay


def test_every_sample_of_the_reader_is_one_bundle_of_its_joints(receiver):
    reader, replay = replay_reader(speed=4.0)
    out = OscOut(UdpTargets([receiver.address]), reader.joints)
    seen = []
    reader.taps.append(out.tap)
    reader.taps.append(lambda sample, angles: seen.append(np.degrees(angles)))
    with reader:
        deadline = time.monotonic() + 10
        while len(seen) < 100 and time.monotonic() < deadline:
            time.sleep(0.01)
    out.close()
    n = len(seen)
    times = receiver.wait_for("/puppet/t", n)
    assert n >= 100 and len(times) == n and out.counters.sent == n and out.counters.dropped == 0
    for k, joint in enumerate(reader.joints):
        got = [args[0] for args in receiver.messages(f"/puppet/joint/{joint}")]
        np.testing.assert_allclose(got, [q[k] for q in seen], atol=1e-3)     # float32 degrees
    t = [args[0] for args in times]
    assert t[0] == 0.0 and all(b > a for a, b in zip(t, t[1:]))
    take_dt = np.diff(replay.take.t[:n]) / 4.0
    np.testing.assert_allclose(np.diff(t), take_dt, atol=0.05)               # the samples' own times


def test_repeated_targets_each_get_every_bundle(receiver):
    other = Receiver()
    try:
        out = OscOut(UdpTargets([receiver.address, other.address]), ["neck"])
        for k in range(20):
            out.send([float(k)], time.monotonic())
        for r in (receiver, other):
            assert [a[0] for a in r.wait_for("/puppet/joint/neck", 20)] == list(map(float, range(20)))
        assert out.counters.sent == 40
    finally:
        other.close()


def test_a_receiver_that_never_reads_or_is_absent_never_stops_the_sender():
    deaf = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    deaf.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    deaf.bind(("127.0.0.1", 0))
    absent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    absent.bind(("127.0.0.1", 0))
    nobody = absent.getsockname()
    absent.close()                                   # nothing listens there any more
    try:
        out = OscOut(UdpTargets([deaf.getsockname(), nobody]), [f"j{i}" for i in range(30)])
        for k in range(5000):                        # far more than the deaf one's buffer holds
            out.send(np.full(30, float(k)), time.monotonic())
        c = out.counters
        assert c.sent + c.dropped == 10_000
    finally:
        deaf.close()


def test_a_target_the_system_refuses_is_a_counted_drop():
    out = OscOut(UdpTargets([("255.255.255.255", 9)]), ["neck"])   # broadcast, not allowed
    out.send([1.0], time.monotonic())
    assert (out.counters.sent, out.counters.dropped) == (0, 1)
    assert "255.255.255.255:9" in out.counters.last_error


def test_mouse_poses_go_out_under_their_joints_names(receiver):
    out = OscOut(UdpTargets([receiver.address]), ["neck", "waist"])
    out.pose(np.array([0.0, math.radians(30)]), time.monotonic())       # in `joints` order
    assert receiver.wait_for("/puppet/joint/waist", 1)[0][0] == pytest.approx(30, abs=1e-4)
    assert receiver.wait_for("/puppet/joint/neck", 1)[0][0] == 0.0


# -- VMC -------------------------------------------------------------------------------

def rotate(q, v):
    """The vector v turned by the unit quaternion q = (x, y, z, w) (Hamilton product)."""
    u, w = np.asarray(q[:3]), q[3]
    v = np.asarray(v, float)
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def compose(a, b):
    """a then b in the child: a * b."""
    (x1, y1, z1, w1), (x2, y2, z2, w2) = a, b
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


@given(st.floats(-math.pi, math.pi))
def test_a_planar_angle_is_a_unit_rotation_about_unity_z_the_other_way(theta):
    q = planar_quaternions(theta)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    assert q[0] == q[1] == 0.0
    x, y, _ = rotate(q, [1.0, 0.0, 0.0])
    assert math.atan2(y, x) == pytest.approx(-theta, abs=1e-9)   # z forward, left-handed, front view


@given(st.lists(st.floats(-2.5, 2.5), min_size=1, max_size=4))
def test_a_chain_of_bones_turns_by_the_sum_of_its_angles(thetas):
    q = np.array([0.0, 0.0, 0.0, 1.0])
    for theta in thetas:
        q = compose(q, planar_quaternions(theta))
    np.testing.assert_allclose(rotate(q, [1, 0, 0]), rotate(planar_quaternions(sum(thetas)), [1, 0, 0]),
                               atol=1e-9)


def front_view(unity):
    """A Unity vector seen from the front of the avatar -> the picture's angle (y up, radians)."""
    return math.atan2(unity[1], -unity[0])


def unity_of(picture_angle):
    return np.array([-math.cos(picture_angle), math.sin(picture_angle), 0.0])


def avatar_world(local):
    """Each bone's world rotation down the Unity tree from the local ones (identity if unsent)."""
    world = {"Hips": local.get("Hips", np.array([0.0, 0.0, 0.0, 1.0]))}
    for bone in BONES[1:]:
        world[bone] = compose(world[PARENT[bone]], local.get(bone, np.array([0.0, 0.0, 0.0, 1.0])))
    return world


def wrapped(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@given(st.lists(st.floats(-1.2, 1.2), min_size=14, max_size=14))
@settings(max_examples=40)
def test_the_avatar_seen_from_the_front_stands_as_the_puppet_does(kid, thetas):
    """Every in-plane bone of the avatar, its T-pose direction turned by the world rotation of
    the quaternions sent, seen from the front, points where the kid's posed part points."""
    angles = dict(zip(kid.joint_names, thetas))
    offsets = rest_offsets(kid)
    mesh = kid.pose(angles)
    theta = dict(zip(kid.joint_names, mesh.joint_angles))        # the limits applied
    local = {bone: planar_quaternions(theta[j] + offsets.get(bone, 0.0)) for j, bone in JOINT_BONES.items()}
    world = avatar_world(local)
    for joint, part in zip(kid.joint_names, moved_parts(kid)):
        bone = JOINT_BONES[joint]
        if bone not in T_POSE:
            continue
        (x0, y0), (x1, y1) = kid.layout.bones(mesh)[part]
        want = math.atan2(-(y1 - y0), x1 - x0)
        got = front_view(rotate(world[bone], unity_of(T_POSE[bone])))
        assert wrapped(got - want) == pytest.approx(0.0, abs=1e-6), bone


def test_at_rest_the_avatar_stands_in_the_pictures_pose_not_a_t_pose(kid):
    offsets = rest_offsets(kid)
    assert math.degrees(offsets["LeftUpperArm"]) == pytest.approx(-8.56, abs=0.01)    # arms hang a little
    assert math.degrees(offsets["LeftUpperLeg"]) == pytest.approx(14.58, abs=0.01)    # legs apart
    assert abs(math.degrees(offsets["LeftLowerArm"])) < 0.1                          # straight on from it
    assert "LeftFoot" not in offsets                                                 # out of the picture


def test_raising_the_left_arm_raises_the_avatars_left_arm():
    left_arm_rest = np.array([-1.0, 0.0, 0.0])       # the avatar's left is −x (it faces +z)
    assert rotate(planar_quaternions(math.radians(40)), left_arm_rest)[1] > 0.6


def test_vmc_bundles_carry_the_standard_skeleton_as_unity_bones(receiver, kid):
    out = VmcOut(UdpTargets([receiver.address]), kid.joint_names)
    assert dict(out.mapped) == JOINT_BONES                       # all 14 joints of the kid map
    angles = {j: math.radians(5 * (k + 1)) for k, j in enumerate(kid.joint_names)}
    out.pose(np.array([angles[j] for j in kid.joint_names]), time.monotonic())
    bones = receiver.wait_for("/VMC/Ext/Bone/Pos", len(BONES))
    assert [b[0] for b in bones] == list(BONES)
    by_bone = {b[0]: np.array(b[1:], float) for b in bones}
    for joint, bone in JOINT_BONES.items():
        np.testing.assert_allclose(by_bone[bone][3:], planar_quaternions(angles[joint]), atol=1e-6)
        np.testing.assert_array_equal(by_bone[bone][:3], 0.0)
    for bone in ("Hips", "Chest", "Head"):
        np.testing.assert_array_equal(by_bone[bone], [0, 0, 0, 0, 0, 0, 1])
    assert receiver.wait_for("/VMC/Ext/OK", 1) == [(1,)]
    assert receiver.wait_for("/VMC/Ext/T", 1) == [(0.0,)]
    assert receiver.wait_for("/VMC/Ext/Root/Pos", 1) == [("root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)]


def test_vmc_of_a_character_adds_its_rest_offsets(receiver, kid):
    out = VmcOut(UdpTargets([receiver.address]), kid.joint_names, kid)
    out.pose(np.where(np.array(kid.joint_names) == "shoulder_l", 0.3, 0.0), time.monotonic())
    bones = {b[0]: b[1:] for b in receiver.wait_for("/VMC/Ext/Bone/Pos", len(BONES))}
    want = planar_quaternions(0.3 + rest_offsets(kid)["LeftUpperArm"])
    np.testing.assert_allclose(bones["LeftUpperArm"][3:], want, atol=1e-6)


def test_vmc_sends_the_joints_a_character_has_and_rest_for_the_others(receiver):
    out = VmcOut(UdpTargets([receiver.address]), ["tail", "elbow_l"])
    assert out.mapped == (("elbow_l", "LeftLowerArm"),)
    out.send(np.array([1.0, 0.5]), time.monotonic())
    bones = {b[0]: b[1:] for b in receiver.wait_for("/VMC/Ext/Bone/Pos", len(BONES))}
    assert bones["LeftLowerArm"][5] == pytest.approx(-math.sin(0.25), abs=1e-6)
    assert bones["LeftUpperArm"][3:] == (0.0, 0.0, 0.0, 1.0)
