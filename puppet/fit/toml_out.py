"""Writing a fitted character: character.toml (tomli_w) beside a PNG copy of its picture,
and reading such a folder back to continue the edit."""
from __future__ import annotations

import os
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from puppet.errors import UserError
from puppet.fit.model import Figure
from rig.character import Character

HEADER = """\
# Fitted with `puppet fit` from one picture; reopen it with `puppet fit {folder}` to go on.
# Coordinates are pixels of {image}, y down. Angle 0 of every joint is the picture's pose.
"""


def character_file(path) -> Path | None:
    """The character.toml a path names (the file itself or the folder holding it), if any."""
    path = Path(path)
    if path.is_dir() and (path / "character.toml").is_file():
        return path / "character.toml"
    if path.suffix == ".toml":
        return path
    return None


def read_figure(toml_path) -> tuple[Figure, Character]:
    """A saved character, to continue its edit (checked by loading it as the rig does)."""
    character = Character.load(toml_path)
    data = tomllib.loads(Path(toml_path).read_text(encoding="utf-8"))
    return Figure.from_data(data), character


def save_image(rgba: np.ndarray, folder: Path, stem: str) -> str:
    """The picture as an RGBA PNG in `folder` (keyed background already transparent)."""
    from PIL import Image

    name = f"{stem}.png"
    Image.fromarray(rgba, "RGBA").save(folder / name)
    return name


def literal(v) -> str:
    """A TOML value on one line: tomli_w for scalars and strings, short arrays and inline
    tables joined here (tomli_w gives every array item a line of its own)."""
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {literal(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list):
        return "[" + ", ".join(literal(x) for x in v) + "]"
    return tomli_w.dumps({"v": v})[len("v = "):-1]


def _key(k: str) -> str:
    return tomli_w.dumps({k: 0}).rsplit(" = ", 1)[0]


def _table(data: dict) -> str:
    return "".join(f"{_key(k)} = {literal(v)}\n" for k, v in data.items())


def document(data: dict) -> str:
    """The character file's text, laid out like the hand-made ones: a limb's joints one a line."""
    known = ("name", "image", "picture", "segments", "root", "limb", "swap")
    out = [_table({k: data[k] for k in known[:4] if k in data}), "\n[root]\n" + _table(data["root"])]
    for limb in data.get("limb", []):
        rest = {k: v for k, v in limb.items() if k != "joints"}
        joints = "".join(f"  {literal(j)},\n" for j in limb["joints"])
        head = {k: rest.pop(k) for k in ("name", "parent", "draw") if k in rest}
        out.append("\n[[limb]]\n" + _table(head) + f"joints = [\n{joints}]\n" + _table(rest))
    extra = {k: v for k, v in data.items() if k not in known}
    if extra:
        out.append("\n" + tomli_w.dumps(extra))
    for swap in data.get("swap", []):          # hand-made swap sets, kept as they were written
        out.append("\n[[swap]]\n" + _table(swap))
    return "".join(out)


def layered_data(fig: Figure, image: str, offsets: dict, picture) -> dict:
    """The character file's data with layers: `image` holds the picture at its top-left and
    the limbs' own regions beside it; each limb in `offsets` draws from its region; the
    picture the fit measures (fig.image) is named under [fit] to reopen the edit."""
    data = fig.to_data()
    data["image"] = image
    data["picture"] = [int(picture[0]), int(picture[1])]
    for limb in data["limb"]:
        if limb["name"] in offsets:
            limb["texture"] = [int(v) for v in offsets[limb["name"]]]
    data["fit"] = {"picture": fig.image}
    return data


def write_figure(fig: Figure, folder, image_size, layered: tuple[dict, tuple[int, int]] | None = None) -> Path:
    """Write `folder`/character.toml, after checking it builds; returns its path. `layered`:
    (the file's data from layered_data, the layered image's size)."""
    from rig.character_file import parse_character

    folder = Path(folder)
    path = folder / "character.toml"
    fig.character(folder, image_size)          # CharacterError rather than a file that cannot load
    data = fig.to_data()
    if layered is not None:
        data, size = layered
        Character(parse_character(data, path), size)
    text = HEADER.format(folder=_shown(folder), image=fig.image) + document(data)
    tmp = path.with_suffix(".toml.tmp")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)                  # never a half-written file
    except OSError as exc:
        raise UserError(f"{path}: cannot write: {exc}") from None
    return path


def _shown(folder: Path) -> str:
    try:
        return str(folder.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(folder)
