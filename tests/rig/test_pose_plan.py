"""Character.pose (the precomputed PosePlan) against the step-by-step definition of a pose:
Skeleton.place (the chain frame by frame in pointer-jumping rounds, joints.radial_z), the
swap quads placed from their parts' frames, and the flip to image pixels."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puppet.bench.pose import many_joints
from rig.character import Character
from shared import KID, STICK


def reference(ch: Character, angles: dict, swaps=None):
    theta = np.clip([float(angles.get(n, 0.0)) for n in ch.joint_names], ch._lo, ch._hi)
    geo = np.clip(ch._bind + theta, -math.pi, math.pi)
    verts, fr, degenerate = ch.skeleton.place(geo)
    uv = ch.uv
    if ch.swaps.swaps:
        verts = np.concatenate((verts, ch.swaps.place(fr)))
        degenerate = np.insert(degenerate, ch._swap_at, False)
        uv = ch.swaps.uv_for(ch.swaps.choice(swaps))
    verts = verts * (1.0, -1.0)
    return verts, fr[: len(ch.skeleton.parts)], degenerate, theta, uv


@pytest.fixture(scope="module")
def characters():
    kid = Character.load(KID)
    return {"kid": kid, "stick": Character.load(STICK), "one": many_joints(kid.image_path, 1),
            "big": many_joints(kid.image_path, 200, per_limb=20)}


# whole turns, the rest pose, both signs of zero, the limits and past them
angle = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([0.0, -0.0, math.pi, -math.pi, 1e-300, -1e-300]))


def check(ch, angles, swaps=None):
    m = ch.pose(angles, swaps)
    verts, fr, degenerate, theta, uv = reference(ch, angles, swaps)
    assert m.vertices.shape == verts.shape
    assert np.abs(m.vertices - verts).max() <= 1e-9
    assert np.abs(m.frames - fr).max() <= 1e-9
    assert np.array_equal(m.degenerate, degenerate)
    assert np.array_equal(m.joint_angles, theta)
    assert m.uv is uv


@pytest.mark.parametrize("name", ["kid", "stick", "one", "big"])
@settings(max_examples=60)
@given(data=st.data())
def test_pose_is_the_step_by_step_pose(characters, name, data):
    ch = characters[name]
    values = data.draw(st.lists(angle, min_size=len(ch.joint_names), max_size=len(ch.joint_names)))
    check(ch, dict(zip(ch.joint_names, values)))


@settings(max_examples=60)
@given(st.lists(st.integers(0, 5), min_size=2, max_size=2), st.floats(-math.pi, math.pi))
def test_swap_quads_ride_their_parts(characters, shapes, turn):
    kid = characters["kid"]
    swaps = dict(zip(kid.swaps.names, shapes))
    check(kid, {n: turn for n in kid.joint_names}, swaps)


def test_every_joint_bent_all_the_way_both_ways(characters):
    """Cusped halves (the inner edge shrunk to a point) at ±180° on every joint at once."""
    for ch in characters.values():
        for a in (math.pi, -math.pi, 2.5, -2.5):
            check(ch, {n: a for n in ch.joint_names})
        assert ch.pose({n: math.pi for n in ch.joint_names}).degenerate.any()


@pytest.mark.parametrize("name", ["kid", "stick"])
def test_each_radial_joint_swept_through_its_range_alone(characters, name):
    """Every 5° of its drawn angle (its limits allowing), one joint at a time: its two halves cusp at angles of their own
    (a tapered joint's halves differ), and the plan flags each half's segments as the
    step-by-step pose does."""
    ch = characters[name]
    flagged = 0
    for joint, part in zip(ch.joint_names, ch.layout.joint_parts):
        if ch.parts[part].kind != "radial":
            continue
        for a in np.radians(np.arange(-180, 181, 5)):
            angles = {joint: float(a) - ch._bind[ch.joint_names.index(joint)]}     # a, drawn
            check(ch, angles)
            flagged += int(ch.pose(angles).degenerate.any())
    assert flagged > 0


@pytest.mark.parametrize("name", ["kid", "stick"])
def test_a_radial_joints_halves_meet_at_the_same_vertices_to_the_bit(characters, name):
    """Each half of a radial joint has its own row of vertices at the joint's middle: they
    are the same points exactly — no hairline crack between the halves — on the outer side
    always, on the inner side while neither half has cusped (then the inner sides part)."""
    ch = characters[name]
    n = ch.skeleton.segments
    lay = ch.layout
    for part in lay.joint_parts:
        if ch.parts[part].kind != "radial":
            continue
        q = lay.quads[(lay.quad_part == part) & (lay.quad_kind == 1)]      # upper half, then lower
        upper_end, lower_start = q[n - 1][[3, 2]], q[n][[0, 1]]
        for a in np.radians([-170, -95, -60, -20, 0, 20, 60, 95, 170]):
            m = ch.pose({ch.parts[part].name: float(a)})
            same = m.vertices[upper_end] == m.vertices[lower_start]
            cusped = m.degenerate[(lay.quad_part == part)].any()
            assert same.all(axis=1).sum() == (1 if cusped else 2), (ch.parts[part].name, a)


def test_a_pose_keeps_its_arrays(characters):
    """A mesh handed out stays as it was when the character is posed again (the renderer
    and the benches keep meshes)."""
    ch = characters["kid"]
    first = ch.pose({n: 0.7 for n in ch.joint_names})
    kept = first.vertices.copy(), first.frames.copy(), first.degenerate.copy()
    ch.pose({n: -2.9 for n in ch.joint_names})
    assert np.array_equal(first.vertices, kept[0]) and np.array_equal(first.frames, kept[1])
    assert np.array_equal(first.degenerate, kept[2])


@pytest.mark.parametrize("name", ["kid", "big"])
def test_a_nan_angle_spoils_only_what_that_joint_moves(characters, name):
    """A joint whose angle is NaN (a device's value gone bad upstream) leaves NaN where that
    joint's angle matters — its own vertices and the parts below it — and the rest of the
    character where it was."""
    ch = characters[name]
    rng = np.random.default_rng(3)
    base = dict(zip(ch.joint_names, rng.uniform(-1.0, 1.0, len(ch.joint_names)).tolist()))
    rest = ch.pose(base)
    for joint in ch.joint_names[:: max(1, len(ch.joint_names) // 12)]:
        moved = np.abs(ch.pose(base | {joint: base[joint] + 0.3}).vertices - rest.vertices) > 1e-9
        own = np.zeros(len(rest.vertices), bool)
        own[ch.layout.quads[ch.layout.quad_part == ch.parts.index(next(p for p in ch.parts if p.name == joint))]] = True
        spoilt = np.isnan(ch.pose(base | {joint: math.nan}).vertices)
        assert (spoilt | ~moved).all() and not (spoilt & ~moved & ~own[:, None]).any(), joint
        assert np.abs(ch.pose(base | {joint: math.nan}).vertices[~spoilt] - rest.vertices[~spoilt]).max() <= 1e-9
        # the frames as composing them one by one gives them: NaN, every component, below it
        verts, frames, *_ = reference(ch, base | {joint: math.nan})
        np.testing.assert_allclose(ch.pose(base | {joint: math.nan}).frames, frames, atol=1e-9)


@pytest.mark.parametrize("name", ["kid", "big"])
def test_a_pose_does_not_depend_on_the_poses_before_it(characters, name):
    """The plan works in scratch arrays of its own: whatever was posed before (cusps, NaN,
    mirrored joints), the same angles give the same mesh, to the bit."""
    ch = characters[name]
    rng = np.random.default_rng(5)
    angles = dict(zip(ch.joint_names, rng.uniform(-1.5, 1.5, len(ch.joint_names)).tolist()))
    first = ch.pose(angles)
    for before in (math.pi, -math.pi, math.nan, -0.0, 2.0):
        ch.pose({n: before for n in ch.joint_names})
        again = ch.pose(angles)
        assert np.array_equal(again.vertices, first.vertices)
        assert np.array_equal(again.frames, first.frames)
        assert np.array_equal(again.degenerate, first.degenerate)


def test_two_threads_posing_one_character_each_get_the_pose_they_asked_for(characters):
    """A script exporting the kid while a window shows it poses one character from two
    threads: the plan's scratch arrays must not mix the two poses."""
    import sys
    import threading

    ch = characters["kid"]
    rng = np.random.default_rng(9)
    poses = [rng.uniform(-1.5, 1.5, len(ch.joint_names)) for _ in range(4)]
    want = [ch.pose(p).vertices for p in poses]
    wrong: list[int] = []
    done: list[int] = []                      # a pose that raised ends its thread early

    def pose_in_turn(first: int) -> None:
        for k in range(first, first + 1500):
            if not np.array_equal(ch.pose(poses[k % 4]).vertices, want[k % 4]):
                wrong.append(k)
        done.append(first)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)               # the threads change places between numpy calls
    try:
        threads = [threading.Thread(target=pose_in_turn, args=(k,)) for k in (0, 1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    assert wrong == [] and sorted(done) == [0, 1]
