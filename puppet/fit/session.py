"""One fitting session: the picture (background keyed out), its silhouette, the figure being
fitted and where it will be saved. Opened from a picture (a new character, skeleton
proposed) or from a saved character folder or its character.toml (the edit goes on)."""
from __future__ import annotations

import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from puppet.errors import UserError
from puppet.fit import propose as proposing
from puppet.fit.background import cut_out
from puppet.fit.model import Figure
from puppet.fit.silhouette import Silhouette, load_rgba
from puppet.fit.toml_out import character_file, layered_data, read_figure, save_image, write_figure
from rig.errors import CharacterError

CHARACTERS = Path("config") / "characters"
MARGIN = 2               # px of transparent margin kept beyond the mesh where one is added


@dataclass
class Session:
    figure: Figure
    rgba: np.ndarray                 # the picture as it will be saved
    silhouette: Silhouette | None    # None when a reopened picture shows no figure
    out: Path                        # the character's folder
    image_dir: Path                  # a folder holding figure.image now (for previews)
    notes: list[str] = field(default_factory=list)
    _tmp: tempfile.TemporaryDirectory | None = None
    offset: tuple[int, int] = (0, 0)  # where the picture given sits in the saved (padded) one
    picture: Path | None = None      # the picture the session was opened from
    layers: object = None            # puppet.fit.layers.Layers, as last saved
    _preview: tempfile.TemporaryDirectory | None = None

    @property
    def image_size(self) -> tuple[int, int]:
        return (self.rgba.shape[1], self.rgba.shape[0])

    def build(self, fig: Figure | None = None):
        """The rig's Character for `fig` (default: the session's figure)."""
        return (fig or self.figure).character(self.image_dir, self.image_size)

    def save(self, fig: Figure | None = None) -> Path:
        """Write the character's folder: the picture (if not there yet) and character.toml."""
        fig = fig or self.figure
        fig.name = self.out.name or fig.name
        target = self.out / fig.image
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            if not target.is_file() or target.resolve() != (self.image_dir / fig.image).resolve():
                shutil.copyfile(self.image_dir / fig.image, target)
        except OSError as exc:
            raise UserError(f"{self.out}: cannot write the character there: {exc.strerror or exc}") from None
        path = write_figure(fig, self.out, self.image_size, self._layers(fig))
        self.image_dir = self.out
        return path

    def layered(self, fig: Figure | None = None):
        """The Character `fig` will be once saved, layers and all (for the editor's pose mode),
        its layered image in a folder of the session's own."""
        from puppet.fit import layers
        from rig.character import Character
        from rig.character_file import parse_character

        fig = fig or self.figure
        made = layers.build(fig, self.rgba)
        if self._preview is None:
            self._preview = tempfile.TemporaryDirectory(prefix="puppet-fit-layers-")
        folder = Path(self._preview.name)
        name = save_image(made.rgba, folder, "layers")
        data = layered_data(fig, name, made.offsets, made.picture)
        return Character(parse_character(data, folder / "character.toml"), made.rgba.shape[1::-1])

    def _layers(self, fig: Figure):
        """Write the layered image beside the picture (puppet.fit.layers); the file's data."""
        from puppet.fit import layers

        made = self.layers = layers.build(fig, self.rgba)
        name = f"{Path(fig.image).stem}_layers.png"
        if self.picture is not None and (self.out / name).resolve() == self.picture.resolve():
            name = f"{Path(fig.image).stem}_layers_fit.png"    # never over the user's own picture
        try:
            save_image(made.rgba, self.out, Path(name).stem)
        except OSError as exc:
            raise UserError(f"{self.out}: cannot write the character there: {exc.strerror or exc}") from None
        size = (made.rgba.shape[1], made.rgba.shape[0])
        return layered_data(fig, name, made.offsets, made.picture), size

    def propose(self, strict: bool = False) -> list[str]:
        """Lay the standard skeleton over the figure again, widths measured."""
        sil = self.need_silhouette()
        old = self.figure
        self.figure, notes = proposing.propose(sil, old.name, old.image, strict)
        return notes + keep_extra(old, self.figure)

    def need_silhouette(self) -> Silhouette:
        if self.silhouette is None:
            raise UserError(f"{self.figure.image}: no figure found in the picture to measure")
        return self.silhouette

    def close(self) -> None:
        for tmp in (self._tmp, self._preview):
            if tmp is not None:
                tmp.cleanup()
        self._tmp = self._preview = None


def keep_extra(old: Figure, new: Figure) -> list[str]:
    """What the file held beside the skeleton (rod tweaks, swap sets drawn by hand) carried
    onto a newly laid skeleton; a swap set on a part the new one lacks is dropped, in a note."""
    parts = {p.name for p in new.character(Path("."), (1 << 14, 1 << 14)).parts}
    notes = []
    for key, value in old.extra.items():
        if key == "swap" and isinstance(value, list):
            kept = [t for t in value if isinstance(t, dict) and t.get("part") in parts]
            notes += [f"swap set {t.get('name')!r} dropped: no part {t.get('part')!r} now"
                      for t in value if t not in kept]
            value = kept
        if key != "swap" or value:
            new.extra.setdefault(key, value)
    return notes


def character_name(stem: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_-]+", "_", stem).strip("_").lower()
    return name or "character"


def open_session(path, out=None, key=None, strict: bool = False) -> Session:
    """From a picture or a saved character. `strict`: a figure whose skeleton cannot be
    placed from it is an error (for --auto), rather than a skeleton stretched over its box."""
    path = Path(path)
    toml = character_file(path)
    if toml is not None:
        return _reopen(toml, out)
    rgba, has_alpha = load_rgba(path)
    rgba, keyed = cut_out(rgba, has_alpha, key)     # a keyed background: transparent when saved
    sil = Silhouette.from_cutout(rgba, path)
    out = Path(out) if out else CHARACTERS / character_name(path.stem)
    image = f"{character_name(path.stem)}.png"
    fig, notes = proposing.propose(sil, out.name, image, strict)
    rgba, offset = pad(rgba, fig)
    if offset != (0, 0):
        sil = Silhouette.from_cutout(rgba, path)
    if (keyed or offset != (0, 0)) and (out / image).resolve() == path.resolve():
        fig.image = image = f"{character_name(path.stem)}_fit.png"   # never over the user's own picture
    tmp = tempfile.TemporaryDirectory(prefix="puppet-fit-")
    save_image(rgba, Path(tmp.name), Path(image).stem)
    return Session(fig, rgba, sil, out, Path(tmp.name), notes, tmp, offset, path)


def pad(rgba: np.ndarray, fig: Figure) -> tuple[np.ndarray, tuple[int, int]]:
    """The picture with a transparent margin added where the proposed mesh (a little wider
    than the figure) reaches past its edge, the figure moved to match; and where the old
    picture's (0, 0) now is. A mesh past the edge would show the edge's pixels stretched."""
    h, w = rgba.shape[:2]
    try:
        verts = fig.character(Path("."), (w, h)).pose().vertices
    except CharacterError:
        return rgba, (0, 0)
    lo = np.ceil(np.maximum(-verts.min(axis=0), 0)).astype(int)
    hi = np.ceil(np.maximum(verts.max(axis=0) - (w, h), 0)).astype(int)
    if not (lo.any() or hi.any()):
        return rgba, (0, 0)
    lo, hi = lo + MARGIN * lo.astype(bool), hi + MARGIN * hi.astype(bool)
    fig.shift(int(lo[0]), int(lo[1]))
    return np.pad(rgba, ((lo[1], hi[1]), (lo[0], hi[0]), (0, 0))), (int(lo[0]), int(lo[1]))


def _reopen(toml: Path, out) -> Session:
    """A saved character: the picture it was fitted on (its [fit] picture, when the saved
    image is layered: the layers are made again on saving)."""
    fig, character = read_figure(toml)
    picture = character.image_path
    named = fig.extra.pop("fit", {})
    if isinstance(named, dict) and isinstance(named.get("picture"), str):
        picture = toml.parent / named["picture"]
        fig.extra.pop("picture", None)
    rgba, _ = load_rgba(picture)
    try:
        sil = Silhouette.from_rgba(rgba, True, None, picture)
    except UserError:
        sil = None
    fig.image = picture.name      # saved folders hold their own copy, by name
    return Session(fig, rgba, sil, Path(out) if out else toml.parent, picture.parent)
