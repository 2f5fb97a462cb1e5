"""Characters: the skeleton laid over one picture, posed through the transformational chain."""
import math
import os
import shutil
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.character import Character, _png_size
from rig.character_file import Tweak
from rig.errors import CharacterError
from shared import STICK


@pytest.fixture(scope="module")
def stick():
    return Character.load(STICK)


def part_quads(ch, name):
    """Quads of one part in ladder order (top edge first)."""
    i = [p.name for p in ch.parts].index(name)
    return ch.skeleton.quads[ch.skeleton.quad_part == i]


def first_edge(ch, name):
    q = part_quads(ch, name)[0]
    return q[[0, 1]]


def last_edge(ch, name):
    q = part_quads(ch, name)[-1]
    return q[[3, 2]]


def random_angles(ch, rng_angles):
    return dict(zip(ch.joint_names, rng_angles))


angles_strategy = st.lists(st.floats(-math.pi, math.pi), min_size=14, max_size=14)


def test_loads_with_its_joints(stick):
    assert stick.joint_names == ("waist", "neck", "shoulder_l", "elbow_l", "wrist_l", "shoulder_r", "elbow_r",
                                 "wrist_r", "hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r")
    assert stick.image_size == (400, 400) and stick.name == "stick"
    kinds = {p.name: p.kind for p in stick.parts}
    assert kinds["neck"] == "pin" and kinds["elbow_l"] == "radial" and kinds["forearm_l"] == "rod"
    # each part's parent, the nearest joint above it (by its place in joint_names), its draw order
    info = {p.name: p for p in stick.parts}
    names = [p.name for p in stick.parts]
    assert info["pelvis"].parent == -1 and info["pelvis"].joint == -1
    assert names[info["forearm_l"].parent] == "elbow_l" and stick.joint_names[info["forearm_l"].joint] == "elbow_l"
    assert names[info["shoulder_l"].parent] == "chest" and stick.joint_names[info["shoulder_l"].joint] == "waist"
    assert names[info["hip_r"].parent] == "pelvis" and info["hip_r"].joint == -1
    assert (info["head"].draw, info["chest"].draw, info["hand_l"].draw, info["pelvis"].draw) == (2, 1, 0, 0)


def test_picture_pose_is_the_picture(stick):
    m = stick.pose({})
    assert np.allclose(m.vertices, m.uv * stick.image_size, atol=1e-9)
    # the skeleton sits where the file put it: joint pivots at their `at` points
    assert np.allclose(stick.layout.joint_pivots(m)[list(stick.joint_names).index("elbow_l")], (110, 132))
    assert np.allclose(stick.layout.bones(m)[0], [(200, 230), (200, 260)])
    assert 0.0 <= m.uv.min() and m.uv.max() <= 1.0


@settings(max_examples=60)
@given(angles_strategy)
def test_texture_coordinates_never_change(stick, angles):
    rest = stick.pose({})
    m = stick.pose(random_angles(stick, angles))
    assert m.uv is rest.uv is stick.layout.uv
    assert np.isfinite(m.vertices).all()


@settings(max_examples=60)
@given(angles_strategy)
def test_rods_stay_rigid(stick, angles):
    rest, m = stick.pose({}), stick.pose(random_angles(stick, angles))
    rods = stick.skeleton.quads[stick.skeleton.quad_kind == 0]
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)):
        d0 = np.linalg.norm(rest.vertices[rods[:, a]] - rest.vertices[rods[:, b]], axis=1)
        d1 = np.linalg.norm(m.vertices[rods[:, a]] - m.vertices[rods[:, b]], axis=1)
        assert np.allclose(d0, d1, atol=1e-9)


@settings(max_examples=60)
@given(angles_strategy)
def test_limbs_are_one_continuous_strip(stick, angles):
    """Each part's last edge is the next part's first edge, in place and in texture."""
    m = stick.pose(random_angles(stick, angles))
    pairs = [("waist", "chest"), ("neck", "head"), ("shoulder_l", "upper_arm_l"), ("upper_arm_l", "elbow_l"),
             ("elbow_l", "forearm_l"), ("forearm_l", "wrist_l"), ("wrist_l", "hand_l"), ("hip_r", "thigh_r"),
             ("thigh_r", "knee_r"), ("knee_r", "shin_r"), ("shin_r", "ankle_r"), ("ankle_r", "foot_r")]
    for a, b in pairs:
        ea, eb = last_edge(stick, a), first_edge(stick, b)
        assert np.allclose(m.vertices[ea], m.vertices[eb], atol=1e-9), (a, b)
        assert np.allclose(m.uv[ea], m.uv[eb], atol=1e-12), (a, b)


def test_a_joint_moves_only_what_hangs_beyond_it(stick):
    rest, m = stick.pose({}), stick.pose({"elbow_l": 1.0})
    moved = np.abs(m.vertices - rest.vertices).max(axis=1) > 1e-9
    moved_quads = moved[stick.skeleton.quads].any(axis=1)
    parts_moved = {stick.parts[i].name for i in np.unique(stick.skeleton.quad_part[moved_quads])}
    assert parts_moved == {"elbow_l", "forearm_l", "wrist_l", "hand_l"}
    # the hand turned by the elbow's angle, about the elbow's pivot (counter-clockwise on screen)
    pivot = stick.layout.joint_pivots(rest)[stick.joint_names.index("elbow_l")]
    hand = first_edge(stick, "hand_l")
    v0, v1 = rest.vertices[hand[0]] - pivot, m.vertices[hand[0]] - pivot
    turn = math.atan2(-v1[1], v1[0]) - math.atan2(-v0[1], v0[0])     # y down on screen
    assert math.remainder(turn - 1.0, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_the_torso_carries_several_children(stick):
    rest, m = stick.pose({}), stick.pose({"waist": 0.3})
    def moved(name):
        q = part_quads(stick, name)
        return np.abs(m.vertices[q] - rest.vertices[q]).max() > 1e-6
    assert moved("head") and moved("hand_l") and moved("hand_r") and moved("chest")
    assert not moved("thigh_l") and not moved("foot_r") and not moved("pelvis")


def test_limits_clamp_the_angle(stick):
    lo, hi = stick.limits["waist"]
    assert (lo, hi) == pytest.approx((math.radians(-40), math.radians(40)))
    assert np.array_equal(stick.pose({"waist": 2.0}).vertices, stick.pose({"waist": hi}).vertices)
    assert stick.pose({"waist": -2.0}).joint_angles[0] == pytest.approx(lo)


def test_unknown_joint_names_are_ignored(stick):
    assert np.array_equal(stick.pose({"tail": 1.0}).vertices, stick.pose({}).vertices)


def test_elongate_a_limb(stick):
    longer = stick.with_tweak("forearm_l", length=1.5)
    rest = stick.pose({})
    m = longer.pose({})
    assert m.uv is rest.uv                                   # the texture stretches with the rod
    q = part_quads(stick, "forearm_l")[0]
    def axis_length(v):
        return np.linalg.norm(v[q[[0, 1]]].mean(axis=0) - v[q[[3, 2]]].mean(axis=0))
    assert axis_length(m.vertices) == pytest.approx(1.5 * axis_length(rest.vertices))
    # the hand still hangs on the end of the forearm
    assert np.allclose(m.vertices[last_edge(stick, "forearm_l")], m.vertices[first_edge(stick, "wrist_l")])
    assert stick.pose({}).vertices.tobytes() == rest.vertices.tobytes()     # the original is untouched


def test_cinch_the_waist_keeps_the_strip_closed(stick):
    thin = stick.with_tweak("waist", width=0.6)
    m = thin.pose({"waist": 0.4})
    e = first_edge(stick, "waist")
    w0 = np.linalg.norm(np.subtract(*stick.pose({}).vertices[e]))
    assert np.linalg.norm(np.subtract(*m.vertices[e])) == pytest.approx(0.6 * w0)
    assert np.allclose(m.vertices[last_edge(stick, "waist")], m.vertices[first_edge(stick, "chest")])


def test_enlarge_the_feet(stick):
    big = stick.with_tweak("foot_l", length=1.4, width=1.5)
    m, rest = big.pose({}), stick.pose({})
    e = last_edge(stick, "foot_l")
    assert np.linalg.norm(np.subtract(*m.vertices[e])) == pytest.approx(1.5 * 24)
    assert np.allclose(m.vertices[first_edge(stick, "foot_l")], rest.vertices[first_edge(stick, "foot_l")])


def test_detach_the_head(stick):
    off = stick.with_tweak("head", offset=(0, -20))
    m, rest = off.pose({}), stick.pose({})
    q = part_quads(stick, "head")
    assert np.allclose(m.vertices[q] - rest.vertices[q], (0, -20))
    neck = part_quads(stick, "neck")
    assert np.allclose(m.vertices[neck], rest.vertices[neck])
    # it stays detached, along with everything, when the neck turns
    turned = off.pose({"neck": 0.5})
    gap = turned.vertices[first_edge(stick, "head")] - turned.vertices[last_edge(stick, "neck")]
    assert np.allclose(np.linalg.norm(gap, axis=1), 20)


@pytest.mark.parametrize("part", ["forearm_l", "thigh_r", "hand_r", "shoulder_l", "hip_r"])
def test_a_detached_part_moves_by_its_offset_in_the_picture_whichever_way_it_points(stick, part):
    """The offset is in the picture's pixels, x right and y down, for an arm pointing left
    or a leg slanting down as for the upright head, for a joint turned from the rod it hangs
    from as for a rod; its far end moves with it."""
    off = stick.with_tweak(part, offset=(15, -20))
    m, rest = off.pose({}), stick.pose({})
    q = part_quads(stick, part)
    assert np.allclose(m.vertices[q] - rest.vertices[q], (15, -20))
    tip = stick.layout.bones(rest)[[p.name for p in stick.parts].index(part), 1]
    assert np.allclose(off.layout.bones(m)[[p.name for p in stick.parts].index(part), 1], tip + (15, -20))


@pytest.mark.parametrize("offset", [(1, 0), (0, 1)])
def test_a_part_nudged_by_one_pixel_moves_by_one_pixel(stick, offset):
    off = stick.with_tweak("head", offset=offset)
    e = first_edge(stick, "head")
    assert np.allclose(off.pose({}).vertices[e] - stick.pose({}).vertices[e], offset)


def test_a_tweak_on_one_part_leaves_the_parts_it_does_not_carry_where_they_were(stick):
    """A widened shoulder changes the arm, not the body; a longer foot (the file's last part)
    moves nothing above it; a longer pelvis carries its legs at the same place relative to
    its length."""
    rest = stick.pose({})
    body = np.isin(stick.layout.quad_part, [i for i, p in enumerate(stick.parts)
                                            if p.name in ("pelvis", "waist", "chest", "neck", "head")])
    v_body = np.unique(stick.layout.quads[body])
    wide = stick.with_tweak("shoulder_l", width=1.5).pose({})
    assert np.allclose(wide.vertices[v_body], rest.vertices[v_body])
    foot = stick.with_tweak("foot_r", length=2.0).pose({})
    not_foot = np.unique(stick.layout.quads[stick.layout.quad_part != [p.name for p in stick.parts].index("foot_r")])
    assert np.allclose(foot.vertices[not_foot], rest.vertices[not_foot])
    long_pelvis = stick.with_tweak("pelvis", length=2.0)
    bones, rest_bones = long_pelvis.layout.bones(long_pelvis.pose({})), stick.layout.bones(rest)
    hip = [p.name for p in stick.parts].index("hip_l")
    pelvis_end = rest_bones[0, 1] + (rest_bones[0, 1] - rest_bones[0, 0])      # twice as far down
    assert np.allclose(bones[0, 1], pelvis_end)
    # the hip hangs at the same place relative to the pelvis' size: twice as far down from its top
    assert np.allclose(bones[hip, 0] - bones[0, 0], (rest_bones[hip, 0] - rest_bones[0, 0]) * (1, 2))


def test_a_wider_chest_carries_its_shoulders_further_out(stick):
    """The waist's width tweak widens the chest's lower end: the arms, hung from the chest's
    sides, move out with them."""
    names = [p.name for p in stick.parts]
    pivots = stick.layout.joint_pivots(stick.pose({}))
    wide = stick.with_tweak("waist", width=1.5)
    moved = wide.layout.joint_pivots(wide.pose({}))
    for side in ("shoulder_l", "shoulder_r"):
        k = stick.joint_names.index(side)
        assert abs(moved[k, 0] - 200) > abs(pivots[k, 0] - 200) + 1, side
    assert names.index("chest") < names.index("shoulder_l")


def test_the_texture_coordinates_cannot_be_written(stick):
    """Every pose shares them (and the renderer uploads them once): a write is refused."""
    with pytest.raises(ValueError):
        stick.uv[0, 0] = 0.5
    with pytest.raises(ValueError):
        stick.with_tweak("head", length=1.2).uv[0, 0] = 0.5


def test_an_inner_joints_width_tweak_widens_the_rods_where_they_meet_it(stick):
    """The elbow sizes the upper arm's lower end and the forearm's upper end as well as
    itself: widened, all three widen together and the arm stays one strip."""
    wide = stick.with_tweak("elbow_l", width=1.5)
    parts = {p.name: p for p in wide.skeleton.parts}
    before = {p.name: p for p in stick.skeleton.parts}
    for name, key in (("elbow_l", "top_width"), ("elbow_l", "bottom_width"), ("upper_arm_l", "bottom_width"),
                      ("forearm_l", "top_width")):
        assert getattr(parts[name], key) == pytest.approx(1.5 * getattr(before[name], key)), (name, key)
    assert parts["upper_arm_l"].top_width == before["upper_arm_l"].top_width
    m = wide.pose({})
    assert np.allclose(m.vertices[last_edge(wide, "upper_arm_l")], m.vertices[first_edge(wide, "elbow_l")])


def test_a_wider_root_is_wider_at_both_ends(stick):
    wide = stick.with_tweak("pelvis", width=1.5)
    pelvis, before = wide.skeleton.parts[0], stick.skeleton.parts[0]
    assert (pelvis.top_width, pelvis.bottom_width) == (1.5 * before.top_width, 1.5 * before.bottom_width)


def test_a_root_one_pixel_long_is_a_root(tmp_path):
    """A root may be as short as a pixel (an anchor the limbs hang from)."""
    ch = Character.load(edit(tmp_path, "bottom = [200, 260]", "bottom = [200, 231]"))
    assert np.allclose(ch.layout.bones(ch.pose())[0], [(200, 230), (200, 231)])


def test_a_limb_starting_at_its_first_joint_is_one_without_a_start(tmp_path):
    same = Character.load(edit(tmp_path / "a", "start = [180, 130]", "start = [160, 130]"))
    none = Character.load(edit(tmp_path / "b", "start = [180, 130]\n", ""))
    assert np.array_equal(same.pose({"elbow_l": 0.5}).vertices, none.pose({"elbow_l": 0.5}).vertices)


def test_tweaking_a_part_again_keeps_what_was_tweaked_before(stick):
    twice = stick.with_tweak("head", offset=(0, -20)).with_tweak("head", length=1.5)
    assert twice.tweaks["head"] == Tweak(1.5, 1.0, (0.0, -20.0))
    e = first_edge(stick, "head")
    assert np.allclose(twice.pose({}).vertices[e] - stick.pose({}).vertices[e], (0, -20))


def test_inner_rods_take_their_width_from_their_joints(stick):
    with pytest.raises(CharacterError) as info:
        stick.with_tweak("forearm_l", width=2.0)
    assert str(info.value) == (f"{STICK}: tweak 'forearm_l': width: this rod takes both its widths from its "
                               "joints; tweak the joints instead")
    with pytest.raises(CharacterError, match="no such part"):
        stick.with_tweak("tail", length=2.0)


def test_tweaks_in_the_file(tmp_path):
    d = tmp_path / "c"
    shutil.copytree(STICK.parent, d)
    f = d / "character.toml"
    f.write_text(f.read_text() + '\n[tweak.head]\noffset = [0, -20]\n[tweak.forearm_r]\nlength = 1.5\n')
    ch = Character.load(f)
    assert ch.tweaks["head"].offset == (0.0, -20.0)
    plain = Character.load(STICK)
    q = part_quads(plain, "head")
    assert np.allclose(ch.pose({}).vertices[q] - plain.pose({}).vertices[q], (0, -20))
    assert np.array_equal(ch.uv, plain.uv)


def test_a_limb_drawn_from_its_own_layer(tmp_path):
    """A limb whose `texture` moves it to a region of its own: its uv's point there, every
    other part's are as before, and its mesh is where it was."""
    from PIL import Image

    d = tmp_path / "c"
    shutil.copytree(STICK.parent, d)
    f = d / "character.toml"
    with Image.open(d / "stick.png") as im:            # the picture, and the arm copied beside it
        wide = Image.new("RGBA", (600, 400))
        wide.paste(im.convert("RGBA"), (0, 0))
        wide.paste(im.convert("RGBA").crop((0, 100, 200, 170)), (400, 100))
        wide.save(d / "wide.png")
    text = f.read_text().replace('image = "stick.png"', 'image = "wide.png"\npicture = [400, 400]')
    f.write_text(text.replace('rods = ["upper_arm_l"', 'texture = [400, 0]\nrods = ["upper_arm_l"', 1))
    ch, plain = Character.load(f), Character.load(STICK)
    assert ch.image_size == (600, 400) and ch.picture_size == (400, 400)
    arm = np.isin(ch.skeleton.quad_part, [i for i, p in enumerate(ch.parts) if p.name.endswith("_l")
                                           and not p.name.startswith(("hip", "knee", "ankle", "thigh", "shin", "foot"))])
    v_arm = np.unique(ch.skeleton.quads[arm])
    texels, before = ch.uv * (600, 400), plain.uv * (400, 400)
    assert np.allclose(texels[v_arm], before[v_arm] + (400, 0))
    rest = np.setdiff1d(np.arange(len(texels)), v_arm)
    assert np.allclose(texels[rest], before[rest])
    assert np.allclose(ch.pose({}).vertices, plain.pose({}).vertices)
    assert np.array_equal(ch.with_tweak("forearm_l", length=1.5).uv, ch.uv)


def test_old_characters_load_as_they_did():
    """No texture and no picture: one picture, every part's texels where the part is."""
    ch = Character.load(STICK)
    assert ch.picture_size == ch.image_size == (400, 400)
    assert np.allclose(ch.uv * ch.image_size, ch.pose({}).vertices)


def edit(tmp_path, old, new):
    d = tmp_path / "c"
    shutil.copytree(STICK.parent, d)
    f = d / "character.toml"
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    return f


@pytest.mark.parametrize("old,new,message", [
    ('length = 18, width = [18, 16]', 'length = -3, width = [18, 16]', "limb 'arm_l' joint 'elbow_l' length: must be a positive number"),
    ('kind = "pin", length = 12', 'kind = "hinge", length = 12', "joint 'neck' kind: must be one of radial, pin"),
    ('parent = "chest"\nstart = [180, 130]', 'parent = "elbow_r"\nstart = [180, 130]', "limb 'arm_l': parent 'elbow_r' is not a rod"),
    ('width = [60, 64]', 'width = "wide"', r"\[root\] width: must be a number"),
    ('image = "stick.png"', 'image = "nope.png"', "image: no such file"),
    ('tip = { at = [50, 135], width = 18 }', 'tip = { at = [70, 135], width = 18 }', "joint 'wrist_l': no room for rod 'hand_l'"),
    ('name = "hip_r"', 'name = "hip_l"', "part name 'hip_l' is used twice"),
    ('segments = 8', 'segments = 0', "segments: must be between 1 and 64"),
    ('width = 20 },\n  { name = "elbow_l"', 'width = [200, 2] },\n  { name = "elbow_l"', "shoulder_l.*taper"),
    ('limits = [-40, 40]', 'limits = [40, -40]', "joint 'waist' limits: must be"),
    ('at = [110, 132]', 'at = [160, 130]', "joint 'shoulder_l': at is the same point as joint 'elbow_l'"),
    ('at = [70, 134]', 'at = [50, 135]', "joint 'wrist_l': at is the same point as the tip"),
    ('bottom = [200, 260]', 'bottom = [200, 230]', r"\[root\]: top and bottom are the same point"),
    ('name = "stick"', 'name = ', "not valid TOML"),
    ('rods = ["upper_arm_l"', 'texture = [300, 0]\nrods = ["upper_arm_l"',
     r"limb 'arm_l' texture: \[300, 0\] puts the texels of part 'shoulder_l' outside the 400x400 image"),
    ('rods = ["upper_arm_l"', 'texture = "right"\nrods = ["upper_arm_l"', "limb 'arm_l' texture: must be a pair"),
    ('segments = 8', 'segments = 8\npicture = [500, 400]', r"picture: \[500, 400\] is larger than the image"),
    ('segments = 8', 'segments = 8\npicture = [0, 400]', "picture: must be a pair of positive numbers"),
])
def test_bad_files_say_where_and_what(tmp_path, old, new, message):
    f = edit(tmp_path, old, new)
    with pytest.raises(CharacterError, match=message) as info:
        Character.load(f)
    text = str(info.value)
    assert text.startswith(str(f)) and "\n" not in text


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(CharacterError, match="no such file"):
        Character.load(tmp_path / "none.toml")
    d = tmp_path / "c"
    shutil.copytree(STICK.parent, d)
    (d / "stick.png").write_bytes(b"GIF89a not a png at all")
    with pytest.raises(CharacterError, match="not a PNG"):
        Character.load(d / "character.toml")


def test_a_pose_given_as_an_array_is_the_pose_given_by_name(stick):
    """The live loop hands the character an array in joint_names order (rig.joint_map);
    the same angles by name give the same mesh, limits and all."""
    rng = np.random.default_rng(2)
    lo, hi = np.array([stick.limits[n] for n in stick.joint_names]).T
    for angles in (rng.uniform(-3.5, 3.5, len(stick.joint_names)), hi + 0.3, lo - 0.3):
        by_name, by_array = stick.pose(dict(zip(stick.joint_names, angles.tolist()))), stick.pose(angles)
        assert np.array_equal(by_array.vertices, by_name.vertices)
        assert np.array_equal(by_array.joint_angles, by_name.joint_angles)
        assert np.array_equal(by_array.degenerate, by_name.degenerate)
    assert np.array_equal(stick.pose(hi + 0.3).joint_angles, hi)          # the limits applied
    assert np.array_equal(stick.pose(lo - 0.3).joint_angles, lo)


def test_a_file_without_segments_draws_each_half_of_a_radial_joint_in_eight(tmp_path):
    """The README's default: `segments = 8` where the file says nothing; a file's own number
    is each half's number of quads."""
    for line, n in (("", 8), ("segments = 3", 3)):
        ch = Character.load(edit(tmp_path / line.replace(" ", ""), "segments = 8", line))
        elbow = [p.name for p in ch.parts].index("elbow_l")
        assert np.count_nonzero(ch.layout.quad_part == elbow) == 2 * n


def test_a_character_of_only_its_root_is_a_prop_drawn_as_its_picture(tmp_path):
    """No limbs, so no joints: it loads, and every pose is the picture."""
    f = edit(tmp_path, "[[limb]]", "[[unused]]")
    text = f.read_text()
    f.write_text(text[: text.index("[[unused]]")])
    prop = Character.load(f)
    assert prop.joint_names == () and [p.name for p in prop.parts] == ["pelvis"]
    m = prop.pose({"waist": 1.0})
    assert np.allclose(m.vertices, prop.uv * prop.image_size)
    assert np.allclose(sorted(m.vertices.tolist()), [[168, 260], [170, 230], [230, 230], [232, 260]])


def limbs_before(f, limb):
    """The character file cut short: its root and the limbs listed before `limb`."""
    text = f.read_text()
    f.write_text(text[: text.index(f'[[limb]]\nname = "{limb}"')])
    return f


def test_a_radial_joints_circle_touches_both_sides_of_its_part(tmp_path):
    """The circle the overlay draws about a radial joint's pivot (layout.joint_radius) is
    the one the joint turns in: straight, it touches both long sides of the joint's part,
    the slanted sides of a tapered one too; a pin joint has none. The stick's spine and
    neck, the waist tapered from 60 to 50 px (both straight at rest)."""
    ch = Character.load(limbs_before(edit(tmp_path, "width = 60, limits", "width = [60, 50], limits"), "arm_l"))
    assert ch.joint_names == ("waist", "neck")
    rest = ch.pose({})
    (a, b), (c, d) = rest.vertices[first_edge(ch, "waist")], rest.vertices[last_edge(ch, "waist")]
    pivot, radius = ch.layout.joint_pivots(rest)[0], ch.layout.joint_radius[0]
    for top, bottom in ((a, c), (b, d)):               # one long side, then the other
        side, to_pivot = bottom - top, pivot - top
        distance = abs(side[0] * to_pivot[1] - side[1] * to_pivot[0]) / np.hypot(*side)
        assert distance == pytest.approx(radius, rel=1e-9)
    assert 25 < radius < 27.5 and ch.layout.joint_radius[1] == 0.0


@pytest.mark.parametrize("limits,past", [("[-270, 40]", -1), ("[-40, 270]", 1)])
def test_a_joint_whose_limits_pass_half_a_turn_folds_no_further_than_half_a_turn(tmp_path, limits, past):
    """Limits may reach past ±180° (a joint that may turn either way round); the part then
    folds onto its parent at half a turn and goes no further, on whichever side the limits
    pass it. The spine alone, so that no other joint's limits pass half a turn."""
    ch = Character.load(limbs_before(edit(tmp_path, "limits = [-40, 40]", f"limits = {limits}"), "neck"))
    assert ch.joint_names == ("waist",)

    def at(degrees):
        return ch.pose({"waist": math.radians(past * degrees)}).vertices

    assert np.allclose(at(200), at(260), atol=1e-9)                   # both held at half a turn
    assert np.allclose(at(200), at(180), atol=1e-6)                   # folded down onto the pelvis
    assert not np.allclose(at(170), at(200), atol=1.0)                 # short of it, it still bends
    assert ch.pose({"waist": math.radians(past * 200)}).joint_angles[0] == pytest.approx(math.radians(past * 200))


def png_header(w: int, h: int, tag: bytes = b"IHDR") -> bytes:
    """A PNG's first 33 bytes: its signature and an IHDR chunk of w x h (RGBA, 8 bits)."""
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + tag + struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0) + b"\0" * 4


@pytest.mark.parametrize("w,h", [(1, 1), (16384, 4096), (4096, 16384), (400, 400)])
def test_a_picture_of_any_size_sdl_can_take_is_read_from_its_header(tmp_path, w, h):
    """The picture's size comes from its PNG header, without decoding it: 1 px to 16384
    (the largest texture SDL's renderers take) a side, and up to 64 megapixels."""
    f = tmp_path / "p.png"
    f.write_bytes(png_header(w, h))
    assert _png_size(f) == (w, h)


@pytest.mark.parametrize("w,h", [(0, 1), (1, 0), (16385, 1), (1, 16385), (16384, 4097), (2**31, 1)])
def test_a_picture_too_big_or_empty_for_sdl_is_refused_saying_its_size(tmp_path, w, h):
    f = tmp_path / "p.png"
    f.write_bytes(png_header(w, h))
    with pytest.raises(CharacterError) as info:
        _png_size(f)
    assert str(info.value) == (f"{f}: a picture of {w}x{h} pixels: it must be 1 to 16384 a side "
                               "and at most 64 megapixels")


@pytest.mark.parametrize("data", [png_header(400, 400, b"IHDX"), png_header(400, 400)[:20],
                                  png_header(400, 400)[:23], b"GIF89a" + png_header(400, 400)[6:]])
def test_a_file_that_is_no_png_or_is_cut_in_its_header_is_not_a_png(tmp_path, data):
    f = tmp_path / "p.png"
    f.write_bytes(data)
    with pytest.raises(CharacterError) as info:
        _png_size(f)
    assert str(info.value) == f"{f}: not a PNG image"


def test_a_picture_too_big_to_read_is_refused_naming_it(tmp_path):
    d = tmp_path / "c"
    shutil.copytree(STICK.parent, d)
    with open(d / "stick.png", "r+b") as f:          # sparse: nothing written past the header
        f.truncate(257 << 20)
    with pytest.raises(CharacterError) as info:
        Character.load(d / "character.toml")
    assert str(info.value) == f"{d / 'stick.png'}: 257 MiB, too big for a picture file (at most 256 MiB)"


def test_a_tweak_table_that_is_not_a_table_is_refused_naming_the_file(tmp_path):
    f = edit(tmp_path, 'name = "stick"', 'tweak = 3\nname = "stick"')
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: [tweak]: must be a table"


def test_a_rod_needs_some_length_after_its_joint(tmp_path):
    """The waist (24 px long) at 218 and the chest's tip 12 px above it leave the chest no
    length: refused, naming the rod; half a pixel more and it loads, half a pixel long."""
    none = limbs_before(edit(tmp_path / "a", "tip = { at = [200, 120]", "tip = { at = [200, 206]"), "neck")
    with pytest.raises(CharacterError) as info:
        Character.load(none)
    assert str(info.value) == (f"{none}: limb 'spine' joint 'waist': no room for rod 'chest' after it "
                               "(the next point is 12 px away; the joints need more)")
    half = Character.load(limbs_before(edit(tmp_path / "b", "tip = { at = [200, 120]", "tip = { at = [200, 205.5]"),
                                       "neck"))
    assert half.skeleton.parts[[p.name for p in half.parts].index("chest")].length == pytest.approx(0.5)


BIG = 2 ** 1023         # the first integer _finite refuses: as a float it would be past 8.98e307


def brief(value) -> str:
    text = repr(value)
    return f"{text[:50]}… ({len(text)} characters)"


RODS = "limb 'spine' rods: must be a list of non-empty rod names, at most one a joint (1)"


@pytest.mark.parametrize("old,new,message", [
    ('{ name = "waist", at', '{ at', "limb 'spine' name: missing"),
    ('name = "neck"\nparent', 'parent', "limb #2 name: missing"),
    ('joints = [{ name = "waist"', 'joints = []\nx = [{ name = "waist"',
     "limb 'spine' joints: must be a non-empty list of joint tables"),
    ('joints = [{ name = "waist"', 'joints = "waist"\nx = [{ name = "waist"',
     "limb 'spine' joints: must be a non-empty list of joint tables"),
    ('limits = [-40, 40]', 'limits = [-361, 0]',
     "limb 'spine' joint 'waist' limits: must be [low, high] in degrees, -360 <= low < high <= 360, got [-361, 0]"),
    ('limits = [-40, 40]', 'limits = [0, 361]',
     "limb 'spine' joint 'waist' limits: must be [low, high] in degrees, -360 <= low < high <= 360, got [0, 361]"),
    ('limits = [-40, 40]', 'limits = [10, 10]',
     "limb 'spine' joint 'waist' limits: must be [low, high] in degrees, -360 <= low < high <= 360, got [10, 10]"),
    ('rods = ["chest"]', 'rods = "c"', RODS),
    ('rods = ["chest"]', 'rods = [""]', RODS),
    ('rods = ["chest"]', 'rods = [3]', RODS),
    ('rods = ["chest"]', 'rods = ["chest", "more"]', RODS),
    ('tip = { at = [200, 120], width = 70 }', 'tip = { at = [200, 120], width = 0 }',
     "limb 'spine' tip width: must be a positive number, got 0"),
    (None, '[tweak.head]\nlength = "long"', "[tweak.head] length: must be a number, got 'long'"),
    (None, '[tweak.head]\nlength = 0', "[tweak.head] length: must be a positive number, got 0"),
    (None, '[tweak.head]\nwidth = -1', "[tweak.head] width: must be a positive number, got -1"),    ('name = "stick"', 'name = ""', "top level name: must be a non-empty string, got ''"),
    ('name = "stick"', 'name = 3', "top level name: must be a non-empty string, got 3"),
    ('name = "stick"', 'name = "st\\u0007ick"', "top level name: must not hold control characters, got 'st\\x07ick'"),
    ("at = [200, 218]", "at = [200, 218, 5]", "limb 'spine' joint 'waist' at: must be a pair of numbers [a, b], got [200, 218, 5]"),
    ("at = [200, 218]", 'at = "x"', "limb 'spine' joint 'waist' at: must be a pair of numbers [a, b], got 'x'"),
    ("at = [200, 218]", 'at = [200, "a"]', "limb 'spine' joint 'waist' at: must be a pair of numbers [a, b], got [200, 'a']"),
    ("at = [200, 218]", f"at = [200, {BIG}]",
     f"limb 'spine' joint 'waist' at: must be a pair of numbers [a, b], got {brief([200, BIG])}"),
    ("at = [200, 218]", f"at = [200, {BIG - 1}]",
     "limb 'spine' joint 'waist' at: [200, 8.98847e+307] is far outside the picture (the picture is 400x400)"),
    ("at = [200, 218]", "at = [200, 1e308]",
     "limb 'spine' joint 'waist' at: [200, 1e+308] is far outside the picture (the picture is 400x400)"),
    ("width = [18, 16]", "width = [0, 16]",
     "limb 'arm_l' joint 'elbow_l' width: must be a pair of positive numbers [a, b], got [0, 16]"),
    ("width = 60, limits", "width = 0, limits", "limb 'spine' joint 'waist' width: must be a positive number, got 0"),
    ("draw = 1\n", "draw = 1000001\n", "limb 'spine' draw: must be an integer (at most 1,000,000 in size), got 1000001"),
    ("draw = 1\n", "draw = true\n", "limb 'spine' draw: must be an integer (at most 1,000,000 in size), got True"),
    ("segments = 8", "segments = 65", "top level segments: must be between 1 and 64, got 65"),
])
def test_a_bad_field_is_one_line_naming_the_file_and_where(tmp_path, old, new, message):
    """Each field is checked as it is read, its message compared whole: the file, the table
    (a limb or joint with no name yet named by its number or its limb) and the key, and the
    value, cut short when long. A name a non-empty string without control characters; a
    point a pair of finite numbers — an integer as big as TOML allows is refused as a number
    before it is taken for a place far off the picture; a width positive."""
    if old is None:                                      # a table of its own, at the end
        f = edit(tmp_path, 'name = "stick"', 'name = "stick"')
        f.write_text(f.read_text() + "\n" + new + "\n")
    else:
        f = edit(tmp_path, old, new)
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: {message}"


def test_what_a_file_leaves_out_takes_its_default(tmp_path):
    """A joint without a kind is radial, without limits turns a half turn either way; the
    limits' own bounds, a whole turn each way, load; a tweak without an offset stays put;
    a limb without a draw order is drawn with the first."""
    f = edit(tmp_path, 'kind = "radial", length = 24, width = 60, limits = [-40, 40]',
             'length = 24, width = 60, limits = [-360, 360]')
    f.write_text(f.read_text() + '\n[tweak.head]\nlength = 1.5\n')
    ch = Character.load(f)
    assert ch.skeleton.parts[[p.name for p in ch.parts].index("waist")].kind == "radial"
    assert ch.limits["waist"] == (-2 * math.pi, 2 * math.pi)
    assert ch.limits["neck"] == (-math.pi, math.pi)
    assert ch.tweaks["head"] == Tweak(1.5, 1.0, (0.0, 0.0))
    root_on_top = Character.load(edit(tmp_path / "r", "width = [60, 64]", "width = [60, 64]\ndraw = 3"))
    assert ch.spec.root.draw == 0 and root_on_top.spec.root.draw == 3
    unordered = Character.load(edit(tmp_path / "b", "draw = 1\n", ""))
    assert [limb.draw for limb in unordered.spec.limbs][:2] == [0, 2]        # drawn first


def test_a_folder_given_as_the_character_is_one_line(tmp_path):
    with pytest.raises(CharacterError) as info:
        Character.load(tmp_path)
    assert str(info.value) == f"{tmp_path}: is a folder, not a character file"



@pytest.mark.parametrize("old,new", [("start = [180, 130]", "start = [-10, 130]"),
                                     ("width = [18, 16]", "width = [0.5, 0.5]"),
                                     ("draw = 1\n", "draw = 1000000\n"),
                                     ("segments = 8", "segments = 1"), ("segments = 8", "segments = 64")])
def test_a_start_off_the_picture_and_a_width_under_a_pixel_load(tmp_path, old, new):
    """A limb may leave its parent from a point left of the picture (negative numbers are
    places, only widths must be positive), a joint may be thinner than a pixel, a draw
    order may be as big as a million."""
    assert Character.load(edit(tmp_path, old, new)).joint_names[3] == "elbow_l"


def test_limbs_that_are_not_tables_are_one_line(tmp_path):
    f = limbs_before(edit(tmp_path, "segments = 8", "segments = 8\nlimb = 3"), "spine")
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: top level limb: must be an array of tables ([[limb]])"


def test_a_folder_or_a_pipe_where_the_picture_belongs_says_which(tmp_path):
    d = tmp_path / "c"
    shutil.copytree(STICK.parent, d)
    (d / "stick.png").unlink()
    (d / "stick.png").mkdir()
    with pytest.raises(CharacterError) as info:
        Character.load(d / "character.toml")
    assert str(info.value) == f"{d / 'stick.png'}: is a folder, not a picture file"
    (d / "stick.png").rmdir()
    os.mkfifo(d / "stick.png")
    with pytest.raises(CharacterError) as info:
        Character.load(d / "character.toml")
    assert str(info.value) == (f"{d / 'stick.png'}: not a regular file (a pipe, socket or device); "
                               "give the picture file itself")
