"""The skeleton as rig's own callers build it: parts listed parent first, and the mesh of
quads and triangles its pose is drawn with."""
import math

import numpy as np
import pytest

from rig.character import Character
from rig.pose_plan import PosePlan
from rig.skeleton import PIN, RADIAL, ROD, Part, Skeleton
from rig.transforms import IDENTITY, translation
from shared import STICK


def chain(*parents):
    """A pelvis, a waist (radial) below it, a chest below that, a neck (pin) and a head:
    five parts, each hanging from the part `parents` names (by default the one before)."""
    names = ["pelvis", "waist", "chest", "neck", "head"]
    kinds = [ROD, RADIAL, ROD, PIN, ROD]
    parents = parents or (-1, 0, 1, 2, 3)
    return [Part(n, k, p, 20.0, 20.0, 30.0 if k == ROD else 10.0, translation(0.0, -30.0) if p >= 0 else IDENTITY)
            for n, k, p in zip(names, kinds, parents)]


def test_parts_listed_parent_first_make_a_skeleton():
    sk = Skeleton(chain(), 4)
    assert sk.joints == (1, 3)
    assert sorted(set(sk.quad_part.tolist())) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("parents,part", [
    ((-1, 0, 2, 2, 3), "chest"),         # its own parent
    ((-1, 0, 3, 2, 3), "chest"),         # a part after it
    ((-1, 0, 1, 2, 9), "head"),          # no such part
    ((-1, 0, 1, 2, -2), "head"),         # below the root's -1
    ((-2, 0, 1, 2, 3), "pelvis"),
])
def test_a_part_whose_parent_does_not_come_before_it_is_refused_naming_it(parents, part):
    with pytest.raises(ValueError) as info:
        Skeleton(chain(*parents), 4)
    assert str(info.value) == f"part {part!r}: its parent must come before it"


@pytest.mark.parametrize("segments", [1, 3, 8])
def test_each_quad_is_drawn_as_the_two_triangles_that_cover_it(segments):
    """Quad (a, b, c, d) is drawn as triangles (a, b, c) and (a, c, d), in the quads' order:
    together they cover the quad exactly, once, and share its diagonal a-c."""
    sk = Skeleton(chain(), segments)
    assert sk.triangles.shape == (2 * len(sk.quads), 3)
    tris = sk.triangles.reshape(-1, 2, 3)
    # a radial joint's half is `segments` quads
    assert np.count_nonzero(sk.quad_part == 1) == 2 * segments
    verts, _, _ = sk.place(np.array([0.4, -0.3]))
    for quad, (t1, t2) in zip(sk.quads, tris):
        a, b, c, d = quad
        assert sorted(t1) == sorted([a, b, c]) and sorted(t2) == sorted([a, c, d])
        # the two halves' areas add up to the quad's (no overlap, no gap)
        assert np.isclose(area(verts[t1]) + area(verts[t2]), area(verts[quad]), rtol=1e-9, atol=1e-9)


def area(points):
    """Unsigned area of a simple polygon (shoelace)."""
    x, y = points[:, 0], points[:, 1]
    return abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2


def test_a_radial_joint_alone_is_a_skeleton():
    """Nothing rigid at all: the joint's two halves, each `segments` quads, bend about its
    pivot, posed the same by a pose plan (which works in image pixels, y down)."""
    sk = Skeleton([Part("waist", RADIAL, -1, 20.0, 20.0, 10.0, IDENTITY)], 4)
    verts, frames, cusped = sk.place(np.array([0.5]))
    planned, _, _ = PosePlan(sk).place(np.array([0.5]))
    assert np.allclose(planned, verts * (1.0, -1.0))
    assert verts.shape == (2 * 2 * 5, 2) and len(sk.quads) == 8 and not cusped.any()
    pivot = np.array([0.0, -5.0])                      # half way along the joint
    assert np.allclose(np.linalg.norm(verts - pivot, axis=1).max(), np.hypot(10.0, 5.0))


def test_what_hangs_from_a_joint_hangs_at_its_end_whatever_its_attach():
    """A child of a joint follows the joint's turn from where the joint ends; its `attach`
    is for children of rods only. Here a skeleton whose root is the joint, and one whose
    joint hangs below a rod, each with a chest that says it hangs 30 px further down."""
    for parts, top in (
        ([Part("waist", RADIAL, -1, 20.0, 20.0, 10.0, IDENTITY),
          Part("chest", ROD, 0, 20.0, 20.0, 30.0, translation(0.0, -30.0))], 0.0),
        (chain(), -30.0),
    ):
        sk = Skeleton(parts, 4)
        waist, chest = [p.name for p in sk.parts].index("waist"), [p.name for p in sk.parts].index("chest")
        angles = np.zeros(len(sk.joints))
        angles[sk.joints.index(waist)] = a = 0.7
        r, t = sk.world(angles)
        pivot = complex(0.0, top - 5.0)                 # half way along the 10 px joint
        assert np.isclose(t[chest], pivot + np.exp(1j * a) * -5j)
        assert np.isclose(r[chest], np.exp(1j * a))


def test_only_a_joints_own_segments_become_triangles_past_its_critical_angle():
    """Bent to a whole half turn, a radial joint's inner segments cusp (become triangles);
    rods, pins and the other joints' segments never do."""
    sk = Skeleton(chain(), 4)
    _, _, cusped = sk.place(np.array([math.pi, 0.0]))
    assert cusped.any() and set(sk.quad_part[cusped].tolist()) == {1}
    stick = Character.load(STICK)
    seen = 0
    for k, name in enumerate(stick.joint_names):
        if stick.parts[stick.skeleton.joints[k]].kind != RADIAL:
            continue
        for a in stick.limits[name]:
            m = stick.pose({name: a})
            own = stick.layout.quad_part[m.degenerate]
            assert set(own.tolist()) <= {stick.skeleton.joints[k]}, name
            seen += len(own)
    assert seen > 0


def test_a_skeleton_without_radial_joints_has_no_segment_to_cusp():
    """Pins and rods only (the first joint a pin, whose lower half rides the joint's end),
    posed the same by a pose plan."""
    parts = [p if p.kind != RADIAL else Part(p.name, PIN, p.parent, p.top_width, p.bottom_width, p.length, p.attach)
             for p in chain()]
    sk = Skeleton(parts, 4)
    verts, _, cusped = sk.place(np.array([2.0, -2.0]))
    assert len(cusped) == len(sk.quads) and len(sk.quads[cusped]) == 0
    planned, _, flags = PosePlan(sk).place(np.array([2.0, -2.0]))
    assert np.allclose(planned, verts * (1.0, -1.0)) and len(flags) == len(sk.quads) and len(sk.quads[flags]) == 0
