"""What a character file may place where: every point within one picture size of the
picture's edge, every width and length under twice its larger side, tweaks at most ten
times — past that a number is a typo, refused in one line naming the key, before anything
is drawn. The stick figure here stands on a picture 600 px wide and 400 px high (so that a
width is not taken for a height): points from -600 to 1200 across and -600 to 1000 down."""
import shutil

import numpy as np
import pytest
from PIL import Image

from rig.character import Character
from rig.errors import CharacterError
from shared import STICK_DIR

W, H = 600, 400


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The stick figure on a 600x400 picture (the stick's 400x400 one, and blank beside it)."""
    d = tmp_path_factory.mktemp("wide")
    shutil.copy(STICK_DIR / "character.toml", d / "template.toml")
    with Image.open(STICK_DIR / "stick.png") as im:
        wide = Image.new("RGBA", (W, H))
        wide.paste(im.convert("RGBA"), (0, 0))
        wide.save(d / "stick.png")
    return d


def character_file(folder, name, *edits):
    """The stick's file with each (old, new) text replaced once, beside its picture."""
    text = (folder / "template.toml").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    f = folder / f"{name}.toml"
    f.write_text(text)
    return f


ROOT_TOP = "top = [200, 230]"
ROOT_BOTTOM = "bottom = [200, 260]"
ROOT_WIDTH = "width = [60, 64]"
ARM_START = "start = [180, 130]"
ELBOW = 'name = "elbow_l", at = [110, 132], kind = "radial", length = 18, width = [18, 16]'
TIP_L = "tip = { at = [50, 135], width = 18 }"
TIP_R = "tip = { at = [350, 135], width = 18 }"
HEAD_TWEAK = ('segments = 8', 'segments = 8\n[tweak.head]\n{}\n')


def tweak(line):
    return (HEAD_TWEAK[0], HEAD_TWEAK[1].format(line))


@pytest.mark.parametrize("edit,where,what", [
    ((ROOT_TOP, "top = [200, -1e12]"), "[root] top", "[200, -1e+12] is far outside the picture"),
    ((ROOT_BOTTOM, "bottom = [1e12, 260]"), "[root] bottom", "[1e+12, 260] is far outside the picture"),
    ((ARM_START, "start = [180, 5000]"), "limb 'arm_l' start", "[180, 5000] is far outside the picture"),
    ((ELBOW, ELBOW.replace("[110, 132]", "[-700, 132]")), "limb 'arm_l' joint 'elbow_l' at",
     "[-700, 132] is far outside the picture"),
    ((TIP_L, "tip = { at = [50, 1001], width = 18 }"), "limb 'arm_l' tip at",
     "[50, 1001] is far outside the picture"),
    ((TIP_L, "tip = { at = [-601, 135], width = 18 }"), "limb 'arm_l' tip at",
     "[-601, 135] is far outside the picture"),
    ((TIP_L, "tip = { at = [50, -601], width = 18 }"), "limb 'arm_l' tip at",
     "[50, -601] is far outside the picture"),
    ((TIP_R, "tip = { at = [1201, 135], width = 18 }"), "limb 'arm_r' tip at",
     "[1201, 135] is far outside the picture"),
    ((ROOT_WIDTH, "width = [60, 1201]"), "[root] width", "1201 px is more than twice the picture's size"),
    ((ROOT_WIDTH, "width = [1e300, 64]"), "[root] width", "1e+300 px is more than twice the picture's size"),
    ((ELBOW, ELBOW.replace("length = 18", "length = 1300")), "limb 'arm_l' joint 'elbow_l' length",
     "1300 px is more than twice the picture's size"),
    ((ELBOW, ELBOW.replace("[18, 16]", "[18, 1500]")), "limb 'arm_l' joint 'elbow_l' width",
     "1500 px is more than twice the picture's size"),
    ((TIP_L, "tip = { at = [50, 135], width = 1201 }"), "limb 'arm_l' tip width",
     "1201 px is more than twice the picture's size"),
    (tweak("length = 10.5"), "[tweak.head]", "scales the part more than 10 times"),
    (tweak("width = 11"), "[tweak.head]", "scales the part more than 10 times"),
    (tweak("offset = [601, 0]"), "[tweak.head] offset", "moves the part more than the picture's size"),
    (tweak("offset = [-601, 0]"), "[tweak.head] offset", "moves the part more than the picture's size"),
    (tweak("offset = [0, -601]"), "[tweak.head] offset", "moves the part more than the picture's size"),
    (("segments = 8", "segments = 8\npicture = [600, 401]"), "top level picture",
     "[600, 401] is larger than the image"),
    (("segments = 8", "segments = 8\npicture = [601, 400]"), "top level picture",
     "[601, 400] is larger than the image"),
])
def test_a_number_past_what_the_picture_allows_is_refused_naming_its_key(folder, edit, where, what):
    f = character_file(folder, "bad", edit)
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: {where}: {what} (the picture is 600x400)"


@pytest.mark.parametrize("edits", [
    [(TIP_L, "tip = { at = [-600, -600], width = 18 }"), (TIP_R, "tip = { at = [1200, 1000], width = 18 }")],
    [(TIP_L, "tip = { at = [-600, 1000], width = 18 }"), (TIP_R, "tip = { at = [1200, -600], width = 18 }")],
    [(ROOT_WIDTH, "width = [1200, 1200]"), (TIP_L, "tip = { at = [50, 135], width = 1200 }")],
    [tweak("length = 10\nwidth = 10\noffset = [-600, 600]")],
    [tweak("offset = [600, -600]"), ("segments = 8", "segments = 8\npicture = [600, 400]")],
])
def test_numbers_up_to_what_the_picture_allows_load(folder, edits):
    """A point one picture size (600 px) past any edge, a width twice it, a tweak of ten
    times: the limits themselves are allowed."""
    ch = Character.load(character_file(folder, "edge", *edits))
    assert ch.image_size == (600, 400) and len(ch.joint_names) == 14


@pytest.mark.parametrize("value,shown", [
    ('"' + "w" * 58 + '"', "'" + "w" * 58 + "'"),                       # 60 characters: whole
    ('"' + "w" * 59 + '"', "'" + "w" * 49 + "… (61 characters)"),      # 61: cut to 50
])
def test_a_long_wrong_value_is_cut_to_fit_its_one_line_message(folder, value, shown):
    f = character_file(folder, "long", (ROOT_WIDTH, f"width = {value}"))
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: [root] width: must be a number, got {shown}"


@pytest.mark.parametrize("texture,fits", [
    ((-168.5, 0), True), ((-168.75, 0), False),      # the pelvis spans x 168..232, y 230..260
    ((368.5, 0), True), ((368.75, 0), False),
    ((0, -230.5), True), ((0, -230.75), False),
    ((0, 140.5), True), ((0, 140.75), False),
])
def test_a_layer_may_reach_half_a_pixel_past_the_images_edge_and_no_further(folder, texture, fits):
    """A part drawn from a layer (`texture`: where its texels are, from its rest position)
    must find them in the image: half a pixel past an edge is still the edge's texel."""
    x, y = texture
    f = character_file(folder, "layer", (ROOT_WIDTH, f"{ROOT_WIDTH}\ntexture = [{x}, {y}]"))
    if fits:
        ch = Character.load(f)
        pelvis = ch.skeleton.quads[ch.skeleton.quad_part == 0]
        texels = ch.uv[pelvis] * (W, H)
        assert np.allclose(texels, ch.pose().vertices[pelvis] + texture)
    else:
        with pytest.raises(CharacterError) as info:
            Character.load(f)
        assert str(info.value) == (f"{f}: [root] texture: [{x:g}, {y:g}] puts the texels of part 'pelvis' "
                                   f"outside the 600x400 image")


LEG_R = 'name = "leg_r"'
ARM_L = 'rods = ["upper_arm_l"'


@pytest.mark.parametrize("edits,named", [
    # the arm's layer fits (x 441..570); the leg's (x 605..662) does not
    ([(ARM_L, 'texture = [400, 0]\n' + ARM_L), (LEG_R, LEG_R + '\ntexture = [400, 0]')],
     "limb 'leg_r' texture: [400, 0] puts the texels of part 'hip_r'"),
    ([(ROOT_WIDTH, f"{ROOT_WIDTH}\ntexture = [-300, 0]"), (LEG_R, LEG_R + '\ntexture = [400, 0]')],
     "[root] texture: [-300, 0] puts the texels of part 'pelvis'"),
])
def test_of_several_layers_the_first_that_does_not_fit_is_named(folder, edits, named):
    f = character_file(folder, "layers", *edits)
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: {named} outside the 600x400 image"


@pytest.mark.parametrize("length,fits", [(1, True), (7, True), (7.7, False), (10, False)])
def test_a_skeleton_tweaked_far_past_the_picture_is_refused(folder, length, fits):
    """Each number within its bounds, together too much: a tip a picture's size past the
    edge (a hand 670 px long) tweaked to several times its length. The mesh may reach 8
    picture sizes (4800 px) from the corner: a hand 7 times as long ends 4620 px away, 7.7
    times 5090 px."""
    f = character_file(folder, "far", (TIP_L, "tip = { at = [-600, 135], width = 18 }"),
                       ("segments = 8", f"segments = 8\n[tweak.hand_l]\nlength = {length}\n"))
    if fits:
        assert np.abs(Character.load(f).pose().vertices).max() < 4800
        return
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value) == f"{f}: the skeleton it describes does not fit the 600x400 picture"


def test_a_limbs_start_says_which_way_its_first_joint_faces(folder):
    """`start` is where the limb comes from: the first joint's top edge faces it, centred
    half the joint's length from its `at`. The left arm here comes up from below the
    shoulder ([160, 130], 20 px long) instead of from the chest's middle."""
    plain = Character.load(character_file(folder, "plain"))
    below = Character.load(character_file(folder, "below", (ARM_START, "start = [160, 170]")))
    shoulder = [p.name for p in plain.parts].index("shoulder_l")
    assert np.allclose(below.layout.bones(below.pose())[shoulder, 0], (160, 140))
    assert np.allclose(plain.layout.bones(plain.pose())[shoulder, 0], (170, 130))
