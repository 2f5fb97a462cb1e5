"""`puppet fit` keeps a character's hand-made swap sets: reopened and saved, and when the
skeleton is laid over the picture again (A in the editor)."""
from __future__ import annotations

import copy
import shutil
from pathlib import Path

from puppet.fit.session import keep_extra, open_session
from rig.character import Character
from shared import KID_DIR


def kid_copy(tmp_path) -> Path:
    folder = tmp_path / "kid"
    folder.mkdir()
    for name in ("character.toml", "kid.png"):
        shutil.copy(KID_DIR / name, folder / name)
    return folder


def test_a_reopened_character_saved_again_keeps_its_swap_sets(tmp_path):
    session = open_session(kid_copy(tmp_path))
    try:
        path = session.save()
    finally:
        session.close()
    text = path.read_text()
    assert "[[swap]]" in text and "at = [296, 128, 48, 28]" in text     # laid out as by hand
    assert Character.load(path).spec.swaps == Character.load(KID_DIR / "character.toml").spec.swaps


def test_laying_the_skeleton_again_keeps_the_swap_sets(tmp_path):
    session = open_session(kid_copy(tmp_path), out=tmp_path / "again")
    try:
        old = copy.deepcopy(session.figure)
        assert session.propose() == [n for n in session.propose() if "dropped" not in n]
        path = session.save()
    finally:
        session.close()
    assert Character.load(path).spec.swaps == Character.load(KID_DIR / "character.toml").spec.swaps
    old.extra["swap"].append({"name": "tail", "part": "tail", "at": [0, 0, 4, 4], "shapes": {"a": [0, 0]}})
    new = copy.deepcopy(old)
    new.extra = {}
    assert keep_extra(old, new) == ["swap set 'tail' dropped: no part 'tail' now"]
    assert [t["name"] for t in new.extra["swap"]] == ["mouth", "eyes"]
