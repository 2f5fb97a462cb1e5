"""A take and the character it drives: which character file, and the take's angles in the
character's joint order (joints the take lacks stay at rest, with one warning naming them:
check_joints, which `puppet live` gives a device's channels too). Shared by `puppet play`,
`puppet render` and `puppet export-bvh`."""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable

import numpy as np

from puppet.errors import UserError
from puppet.paths import CONFIG, DEFAULT_CHARACTER

Warn = Callable[[str], None]


def stderr_warner(command: str) -> Warn:
    def warn(text: str) -> None:
        print(f"puppet {command}: warning: {text}", file=sys.stderr)
    return warn


def load_take(path, warn: Warn, lazy: bool = False):
    """The take (takes.format.Take), its tolerated problems passed to `warn`; a take with
    no samples is a UserError. `lazy`: a long take file as a takes.reader.TakeFile,
    read as it is used (see takes.feed.open_take)."""
    from takes.feed import open_take
    from takes.reader import TakeFile, read_take

    take = open_take(path) if lazy else read_take(path)
    for text in take.warnings:
        warn(text)
    if take.empty if isinstance(take, TakeFile) else take.frames == 0:
        raise UserError(f"{path}: the take has no samples")
    return take


def character_file(take, explicit: str | None, warn: Warn) -> Path:
    """--character FILE when given; else the character the take names (beside the take,
    as the demo take sits in its character's folder, or in config/characters/NAME);
    else the default character."""
    if explicit:
        return Path(explicit)
    name = take.character
    if name is None or not _plain_name(name):
        return DEFAULT_CHARACTER
    candidates = [CONFIG / "characters" / name / "character.toml",
                  Path("config") / "characters" / name / "character.toml"]
    if take.path is not None and take.path.parent.name == name:
        candidates.insert(0, take.path.parent / "character.toml")
    for path in candidates:
        if path.is_file():
            return path
    warn(f"the take was made for the character {name!r}, which is not in "
         f"{CONFIG / 'characters'}; drawing {DEFAULT_CHARACTER.parent.name} instead "
         f"(give --character FILE)")
    return DEFAULT_CHARACTER


def _plain_name(name: str) -> bool:
    """A character's name as a folder name: not a path, nothing the file system refuses."""
    return "/" not in name and "\\" not in name and "\0" not in name and name not in (".", "..") \
        and len(name) <= 255


def character_angles(take, character, warn: Warn) -> np.ndarray:
    """The take's angles (degrees, (N, J)) in the character's joint order. One warning
    for the joints that do not match: the character's joints the take lacks stay at rest;
    the take's joints the character lacks are left out."""
    check_joints(take.joints, character, warn)
    q, _ = take.columns(character.joint_names)
    return q


def _names(names) -> str:
    return ", ".join(names)


def load_for_character(take_path, character_path: str | None, warn: Warn):
    """(take, character, angles in the character's joint order, degrees)."""
    from rig.character import Character

    take = load_take(take_path, warn)
    character = Character.load(character_file(take, character_path, warn))
    return take, character, character_angles(take, character, warn)


def check_joints(joints, character, warn: Warn, what: str = "the take",
                 idle: str | None = "at rest") -> None:
    """The one warning when the joints `what` gives (a take's, a device's channels) are not
    the character's: its joints the character lacks are left out; the character's
    joints it lacks are named with what they do (`idle`), unless `idle` is None."""
    missing = [] if idle is None else [j for j in character.joint_names if j not in joints]
    extra = [j for j in joints if j not in character.joint_names]
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"{_names(missing)} not in {what}: {idle}")
        if extra:
            parts.append(f"{_names(extra)} not in {character.name}: left out")
        warn(f"{what}'s joints do not match {character.name}'s: " + "; ".join(parts))
