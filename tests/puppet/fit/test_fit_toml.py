"""Writing a fitted character: character.toml that the rig reads back as it was edited,
values that survive the trip whatever their text, and what else the file held kept."""
import shutil
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puppet.fit.model import Figure
from puppet.fit.propose import propose
from puppet.fit.silhouette import Silhouette
from puppet.fit.toml_out import _key, character_file, document, literal, read_figure, write_figure
from rig.character import Character
from rig.errors import CharacterError
from shared import KID_DIR


@pytest.fixture(scope="module")
def kid_fig():
    return propose(Silhouette.from_image(KID_DIR / "kid.png"), "kidfit", "kid.png")[0]


@pytest.fixture
def folder(tmp_path):
    out = tmp_path / "kidfit"
    out.mkdir()
    shutil.copyfile(KID_DIR / "kid.png", out / "kid.png")
    return out


def test_the_written_file_loads_as_the_figure_it_was_written_from(kid_fig, folder):
    path = write_figure(kid_fig, folder, (640, 720))
    assert path == folder / "character.toml"
    loaded = Character.load(path)
    built = kid_fig.character(folder, (640, 720))
    assert loaded.joint_names == built.joint_names
    assert [p.name for p in loaded.parts] == [p.name for p in built.parts]
    angles = {n: 0.4 for n in loaded.joint_names}
    assert np.allclose(loaded.pose(angles).vertices, built.pose(angles).vertices)


def test_reading_a_saved_folder_gives_back_the_same_figure(kid_fig, folder):
    write_figure(kid_fig, folder, (640, 720))
    for source in (folder, folder / "character.toml"):
        fig, character = read_figure(character_file(source))
        assert fig.to_data() == kid_fig.to_data()      # to_data rounds to a tenth of a pixel
        assert character.image_path == folder / "kid.png"


def test_the_file_reads_like_the_hand_made_one(kid_fig, folder):
    text = write_figure(kid_fig, folder, (640, 720)).read_text()
    assert text.startswith("# Fitted with `puppet fit`")
    assert '  { name = "elbow_l", at = [' in text                  # a joint a line
    assert 'rods = ["upper_arm_l", "forearm_l", "hand_l"]' in text
    assert "[[limb.joints]]" not in text


def test_tweaks_and_other_tables_are_kept_through_an_edit(kid_fig, folder):
    data = kid_fig.to_data()
    data["tweak"] = {"forearm_l": {"length": 1.3}, "head": {"offset": [0, -20]}}
    fig = Figure.from_data(data)
    write_figure(fig, folder, (640, 720))
    again, character = read_figure(folder / "character.toml")
    assert again.extra["tweak"] == data["tweak"]
    assert character.tweaks["forearm_l"].length == 1.3


def test_a_hand_made_character_reads_and_writes_back_unchanged(tmp_path):
    """The kid's own file (and a limb with a `start`) survive reopening and saving."""
    data = tomllib.loads((KID_DIR / "character.toml").read_text())
    data["limb"][2]["start"] = [300, 250]
    fig = Figure.from_data(data)
    assert tomllib.loads(document(fig.to_data())) == data
    shutil.copyfile(KID_DIR / "kid.png", tmp_path / "kid.png")
    again = Character.load(write_figure(fig, tmp_path, (640, 720)))
    assert again.joint_names == Character.load(KID_DIR / "character.toml").joint_names


@pytest.mark.parametrize("gap, complaint", [(0.0, "elbow_r and wrist_r are at the same point"),
                                            (8.0, "no room for rod 'forearm_r'")])
def test_a_figure_that_cannot_be_built_is_not_written(kid_fig, folder, gap, complaint):
    fig = kid_fig.copy()
    arm = next(lb for lb in fig.limbs if lb.name == "arm_r")
    wrist = np.array(arm.joints[2].at)
    arm.joints[1].at = list(wrist + (gap, 0.0))          # onto the wrist, or all but
    with pytest.raises(CharacterError, match=complaint):
        write_figure(fig, folder, (640, 720))
    assert not (folder / "character.toml").exists()


texts = st.text(st.characters(blacklist_categories=("Cs",)), max_size=30)
values = st.recursive(
    st.one_of(texts, st.integers(-10**9, 10**9), st.floats(allow_nan=False, allow_infinity=False),
              st.booleans()),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(texts, inner, max_size=3),
    max_leaves=8)


@settings(max_examples=150)
@given(st.dictionaries(texts.filter(bool), values, min_size=1, max_size=4))
def test_any_value_written_reads_back_the_same(table):
    text = "".join(f"{_key(k)} = {literal(v)}\n" for k, v in table.items())
    assert tomllib.loads(text) == table


def test_a_document_with_odd_names_reads_back(kid_fig):
    data = kid_fig.to_data()
    data["name"] = 'the "kid"\nline two'
    data["limb"][0]["joints"][0]["name"] = "waist ünïcode = [x]"
    assert tomllib.loads(document(data)) == data
