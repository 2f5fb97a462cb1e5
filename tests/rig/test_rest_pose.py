"""A character at rest is the picture: every joint turns about the point its file names, and
every limb ends at its tip, whatever way the limbs are drawn — straight or bent, the body
upright or leaning."""
import shutil

import numpy as np
import pytest

from rig.character import Character
from shared import DATA, KID


def leaning_stick(tmp_path):
    """The stick figure drawn leaning, its left arm bent at the elbow and the wrist."""
    shutil.copytree(DATA / "stick", tmp_path / "stick")
    path = tmp_path / "stick" / "character.toml"
    text = path.read_text()
    for old, new in (("bottom = [200, 260]", "bottom = [190, 262]"),
                     ('"elbow_l", at = [110, 132]', '"elbow_l", at = [130, 172]'),
                     ('"wrist_l", at = [70, 134]', '"wrist_l", at = [92, 150]'),
                     ("tip = { at = [50, 135]", "tip = { at = [80, 128]")):
        assert old in text
        text = text.replace(old, new)
    path.write_text(text)
    return path


@pytest.fixture(params=["stick", "leaning", "kid"])
def character(request, tmp_path):
    path = {"stick": DATA / "stick" / "character.toml", "kid": KID}.get(request.param)
    return Character.load(path or leaning_stick(tmp_path))


def test_at_rest_each_joint_turns_about_its_point_and_each_limb_ends_at_its_tip(character):
    spec, mesh = character.spec, character.pose({})
    names = [p.name for p in character.parts]
    for limb in spec.limbs:
        for joint in limb.joints:
            pivot = character.layout.joint_pivots(mesh)[character.joint_names.index(joint.name)]
            assert np.allclose(pivot, joint.at, atol=1e-9), (limb.name, joint.name)
        last_rod = limb.rods[len(limb.joints) - 1] if len(limb.rods) >= len(limb.joints) \
            else f"{limb.joints[-1].name}.rod"
        assert np.allclose(character.layout.bones(mesh)[names.index(last_rod)][1], limb.tip.at, atol=1e-9), limb.name
    root = names.index(spec.root.name)
    assert np.allclose(character.layout.bones(mesh)[root], [spec.root.top, spec.root.bottom], atol=1e-9)
    # and the picture's pose is the picture: every vertex where its texture coordinate says
    assert np.allclose(mesh.vertices, mesh.uv * character.image_size, atol=1e-9)
